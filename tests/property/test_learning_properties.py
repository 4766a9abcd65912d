"""Properties of sectors, Q-learning, schedules and the learner that a wrong implementation fails."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import briq
from briq import Schedule, epsilon_greedy, q_update, sector8

angles = st.floats(-1e6, 1e6, allow_nan=False)
qtables = st.lists(st.floats(-10, 10), min_size=6 * 4, max_size=6 * 4).map(
    lambda v: np.array(v).reshape(6, 4)
)
idx_s = st.integers(0, 5)
idx_a = st.integers(0, 3)
rates = st.floats(0, 1)


@given(a=angles, k=st.integers(-5, 5))
def test_sector8_is_periodic_and_total(a, k):
    s = sector8(a)
    assert 1 <= s <= 8
    assert sector8(a + 360.0 * k) == s or math.isclose((a % 45.0), 22.5, abs_tol=1e-6)


@given(a=st.floats(0, 359.999))
def test_sector8_contains_its_angle(a):
    s = sector8(a)
    centre = 45.0 * (s - 1)
    diff = (a - centre + 180.0) % 360.0 - 180.0
    assert -22.5 < diff <= 22.5 + 1e-9


@given(q=qtables, s=idx_s, a=idx_a, r=st.floats(-1, 1), s2=idx_s, g=rates, term=st.booleans())
def test_alpha_zero_leaves_q_unchanged(q, s, a, r, s2, g, term):
    np.testing.assert_array_equal(q_update(q, s, a, r, s2, alpha=0.0, gamma=g, terminal=term), q)


@given(q=qtables, s=idx_s, a=idx_a, r=st.floats(-1, 1), s2=idx_s, g=rates)
def test_alpha_one_terminal_sets_the_reward(q, s, a, r, s2, g):
    assert q_update(q, s, a, r, s2, alpha=1.0, gamma=g, terminal=True)[s, a] == r


@given(q=qtables, s=idx_s, a=idx_a, r=st.floats(-1, 1), s2=idx_s, al=rates, g=rates)
def test_q_update_touches_only_s_a_and_follows_eq_2_5(q, s, a, r, s2, al, g):
    before = q.copy()
    new = q_update(q, s, a, r, s2, alpha=al, gamma=g)
    np.testing.assert_array_equal(q, before)  # pure
    mask = np.ones_like(q, dtype=bool)
    mask[s, a] = False
    np.testing.assert_array_equal(new[mask], q[mask])
    assert math.isclose(new[s, a], (1 - al) * q[s, a] + al * (r + g * q[s2].max()), abs_tol=1e-12)


@given(
    start=st.floats(0.01, 1),
    frac=st.floats(0, 1),
    delta=st.floats(1e-4, 0.1),
    ep=st.integers(0, 5000),
)
def test_schedule_never_below_floor_and_reaches_it_on_time(start, frac, delta, ep):
    floor = start * frac
    s = Schedule(start, delta, floor)
    assert s.value_at(ep) >= floor
    n = math.ceil((start - floor) / delta - 1e-9)
    assert s.value_at(n) == floor
    if n >= 1:
        assert s.value_at(n - 1) > floor or math.isclose(
            start - (n - 1) * delta, floor, abs_tol=1e-12
        )
    assert s.value_at(ep + 1) <= s.value_at(ep)


@given(
    row=st.lists(st.integers(-3, 3).map(float), min_size=1, max_size=8),
    seed=st.integers(0, 2**32 - 1),
)
def test_epsilon_zero_returns_a_maximal_action(row, seed):
    a, explored = epsilon_greedy(np.array(row), 0.0, np.random.default_rng(seed))
    assert row[a] == max(row) and explored is False


@given(n=st.integers(1, 8), seed=st.integers(0, 2**32 - 1), data=st.data())
def test_epsilon_one_hits_every_allowed_action(n, seed, data):
    allowed = data.draw(st.lists(st.integers(0, 7), min_size=1, max_size=n, unique=True))
    rng = np.random.default_rng(seed)
    seen = {epsilon_greedy(np.arange(8.0), 1.0, rng, allowed)[0] for _ in range(60 * len(allowed))}
    assert seen == set(allowed)  # P(miss one) <= 8 (7/8)^480, about 1e-27


@given(seed=st.integers(0, 2**32 - 1))
def test_ties_are_broken_uniformly(seed):
    rng = np.random.default_rng(seed)
    counts = np.bincount(
        [epsilon_greedy(np.zeros(4), 0.0, rng)[0] for _ in range(4000)], minlength=4
    )
    # each count ~ Binomial(4000, 1/4): mean 1000, sd 27.4; 6 sd is a one-in-1e9 miss
    assert (np.abs(counts - 1000) < 6 * 27.4).all()


@given(seed=st.integers(0, 2**32 - 1), steps=st.integers(1, 30))
def test_the_same_seed_gives_the_same_decisions(seed, steps):
    from tests.worlds import follow_world_episode

    cfg = briq.LearnerConfig(briq.Ch4Task(max_iterations=steps))
    runs = []
    for _ in range(2):
        learner = briq.init_learner(cfg)
        _, outcome, iters, decisions = follow_world_episode(
            cfg, learner, np.random.default_rng(seed)
        )
        runs.append((outcome, iters, decisions))
    assert runs[0] == runs[1]
