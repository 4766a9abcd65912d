"""Chapter 5's team: properties a wrong mask, update or sharing cannot pass."""

import math
from dataclasses import replace

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import briq
from briq import Ch5Task, Observation, TeamConfig, end_team_episode, init_team, team_step

ARENA = briq.load_arena("arena_ch5")
W, H = ARENA.size_mm
START = ARENA.insect_start
R1, R2 = ARENA.robot_starts[0][:2], ARENA.robot_starts[1][:2]

seeds = st.integers(0, 2**32 - 1)
unit = st.floats(0.0, 1.0)


@given(seeds, unit, st.integers(1, 4), st.sampled_from([0.0, 74.0, 150.0]))
def test_robots_never_take_the_same_or_a_too_near_action_point(seed, eps, n, sep):
    task = replace(Ch5Task(), separation_mm=sep)
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 3, 64, 24))
    q.setflags(write=False)
    sch = briq.Schedules(briq.Schedule.constant(0.85), briq.Schedule.constant(0.95),
                         briq.Schedule.constant(eps))  # fmt: skip
    cfg = TeamConfig(task=task, schedules=sch, n_robots=n)
    team = replace(init_team(cfg), q=q, rewards=tuple(((), (), ()) for _ in range(n)))
    robots = [(300.0 + 300 * k, 300.0) for k in range(n)]
    obs = Observation(0.0, START, robots[0], None, None, tuple(robots[1:]))
    _, d = team_step(cfg, team, obs, rng)
    assert len(set(d.actions)) == n
    for i in range(n):
        for j in range(i + 1, n):
            assert math.dist(d.targets[i], d.targets[j]) >= sep - 1e-9


@given(seeds)
def test_greedy_robots_take_their_best_free_point_in_the_drawn_order(seed):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(2, 3, 64, 24))
    q.setflags(write=False)
    sch = briq.Schedules(briq.Schedule.constant(0.85), briq.Schedule.constant(0.95),
                         briq.Schedule.constant(0.0))  # fmt: skip
    cfg = TeamConfig(schedules=sch)
    team = replace(init_team(cfg), q=q)
    _, d = team_step(cfg, team, Observation(0.0, START, R1, None, None, (R2,)), rng)
    first, second = d.order
    assert d.actions[first] == int(np.argmax(q[first, 0, d.state]))
    free = cfg.task.allowed_actions(cfg.task.perceive(1, START), (d.actions[first],))
    assert d.actions[second] == max(free, key=lambda a: q[second, 0, d.state, a])


@given(
    seeds, st.lists(st.floats(-1.0, 1.0), max_size=6), st.lists(st.floats(-1.0, 1.0), max_size=6)
)
def test_after_sharing_every_table_lies_between_the_robots_tables(seed, r0, r1):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(2, 3, 64, 24))
    q.setflags(write=False)
    cfg = TeamConfig()
    team = replace(init_team(cfg), q=q, rewards=((tuple(r0), (), ()), (tuple(r1), (), ())),
                   episode_start_t=0.0)  # fmt: skip
    out = end_team_episode(cfg, team, "failure")
    lo, hi = q.min(axis=0), q.max(axis=0)
    assert np.all(out.q >= lo - 1e-12) and np.all(out.q <= hi + 1e-12)
    np.testing.assert_array_equal(out.q[0], out.q[1])
    # Fields with no reward for either robot: equal scores, so the plain mean.
    np.testing.assert_allclose(out.q[0, 1:], q[:, 1:].mean(axis=0), rtol=1e-12, atol=1e-15)


@given(seeds, st.lists(st.floats(0.3, 1.0), min_size=1, max_size=6),
       st.lists(st.floats(-1.0, 0.0), min_size=1, max_size=6))  # fmt: skip
def test_the_better_robots_table_weighs_more_in_the_shared_one(seed, good, bad):
    # A plain mean would pass the convexity test above: this one it cannot.
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(2, 3, 64, 24))
    q.setflags(write=False)
    cfg = TeamConfig()
    team = replace(init_team(cfg), q=q, rewards=((tuple(good), (), ()), (tuple(bad), (), ())),
                   episode_start_t=0.0)  # fmt: skip
    out = end_team_episode(cfg, team, "failure")
    s = out.scores
    assert s[0][0] > s[1][0]
    w0 = s[0][0] / (s[0][0] + s[1][0])
    np.testing.assert_allclose(
        out.q[0, 0], w0 * q[0, 0] + (1 - w0) * q[1, 0], rtol=1e-9, atol=1e-12
    )
    assert np.all(np.abs(out.q[0, 0] - q[0, 0]) <= np.abs(out.q[0, 0] - q[1, 0]) + 1e-12)
