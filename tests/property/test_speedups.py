"""The compiled step (briq._speedups) against its Python reference, bit for bit.

Every field of the new learner and of the decision must have the same type and the
same bits (``-0.0`` is not ``0.0`` here), and the random generator must be left in
the same state; where the kernel declines (it returns None) ``briq.step`` must
behave exactly as the reference, errors included.
"""

from __future__ import annotations

import math
import os
import struct
import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import briq
from briq import learner as L
from briq.fuzzy.inference import compile_rulebase
from tests.strategies import rulebases

needs_kernel = pytest.mark.skipif(not L.HAS_KERNEL, reason="briq._speedups was not built")


def test_the_kernel_is_built_where_ci_runs_and_used_by_step():
    """CI installs with a C compiler: a silent fallback there would hide every test below."""
    if not os.environ.get("CI") and not L.HAS_KERNEL:
        pytest.skip("briq._speedups was not built here (no C compiler?)")
    assert L.HAS_KERNEL, "briq._speedups did not build; see pip's output for the compiler error"
    cfg = briq.LearnerConfig()
    assert isinstance(L._kernel(cfg), L._speedups.Kernel)  # the shipped config gets one
    obs = briq.Observation(0.0, (1690.0, 1406.25, 180.0), (2000.0, 1600.0))
    learner = briq.init_learner(cfg)
    assert (
        L.step(learner, obs, np.random.default_rng(1))[0]
        == L._kernel(cfg).step(learner, obs, np.random.default_rng(1))[0]
    )


def same(a, b, where="") -> None:
    """Equal types and bits, recursively."""
    assert type(a) is type(b), f"{where}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, float):
        assert struct.pack("<d", a) == struct.pack("<d", b), f"{where}: {a!r} != {b!r}"
    elif isinstance(a, tuple):
        assert len(a) == len(b), where
        fields = getattr(a, "_fields", None) or range(len(a))
        for k, x, y in zip(fields, a, b, strict=True):
            same(x, y, f"{where}.{k}")
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


ARENAS = {n: briq.load_arena(n) for n in ("maze_ch4", "open_ch3")}
SHIPPED = {n: briq.load_rulebase(n) for n in ("reward_ch4", "reward_ch5")}

qvals = st.sampled_from([0.0, -0.0, 0.5, -0.5, 1.0, 0.25]) | st.floats(-5, 5, allow_nan=False)


# 0.9 − 0.02 × 15 = 0.6000000000000001: within Schedule's 1e-12 of the floor 0.6, so
# it is the floor; 0.9 − 0.03 × 30 = 1.1e-16 is 0.
NEAR_FLOOR = briq.Schedules(
    briq.Schedule(0.9, 0.02, 0.6), briq.Schedule(0.9, 0.02, 0.6), briq.Schedule(0.9, 0.03, 0.0)
)


@st.composite
def configs(draw):
    arena = ARENAS[draw(st.sampled_from(sorted(ARENAS)))]
    mode = draw(st.sampled_from(["fuzzy", "simple"]))
    rb = draw(st.sampled_from(list(SHIPPED.values())) | rulebases(max_inputs=2, dont_care=False))
    if len(rb.inputs) != 2:
        rb = SHIPPED["reward_ch4"]
    sched = draw(st.sampled_from([*briq.PRESETS.values(), NEAR_FLOOR]))
    return briq.LearnerConfig(
        arena=arena,
        reward_mode=mode,
        rulebase=rb,
        schedules=sched,
        max_iterations=draw(st.sampled_from([1, 3, 100])),
        max_seconds=draw(st.none() | st.sampled_from([5.0, 60.0])),
        standoff_mm=draw(st.sampled_from([50.0, 30.0, 12.5])),
        simple_threshold=draw(st.sampled_from([25.0, 0.0, 2.0])),
    )


@st.composite
def points(draw, arena):
    w, h = arena.size_mm
    nx, ny = arena.grid
    kind = draw(st.sampled_from(["any", "grid", "subgoal", "edge"]))
    if kind == "grid":  # on a cell boundary
        return draw(st.integers(0, nx)) * w / nx, draw(st.integers(0, ny)) * h / ny
    if kind == "subgoal":
        _, x, y = draw(st.sampled_from(arena.subgoals))
        return x, y
    if kind == "edge":
        return draw(st.sampled_from([0.0, w])), draw(st.floats(0, h))
    return draw(st.floats(0, w)), draw(st.floats(0, h))


headings = st.floats(-720, 720, allow_nan=False) | st.integers(-16, 16).map(lambda k: 22.5 * k)


@st.composite
def poses(draw, arena, t):
    bx, by = draw(points(arena))
    rx, ry = draw(points(arena))
    return briq.Snapshot(t, (bx, by, draw(headings)), (rx, ry))


@st.composite
def situations(draw):
    cfg = draw(configs())
    arena = cfg.arena
    pool = draw(st.lists(qvals, min_size=1, max_size=4))  # few values: ties are common
    pick = np.random.default_rng(draw(st.integers(0, 2**16)))
    q = tuple(tuple(pool[k] for k in pick.integers(0, len(pool), 8)) for _ in range(64))
    t0 = draw(st.floats(0, 1e4))
    pending = None
    if draw(st.booleans()):
        _, gx, gy = draw(st.sampled_from(arena.subgoals))
        pending = L.Pending(
            draw(poses(arena, t0)), draw(st.integers(0, 63)), draw(st.integers(0, 7)), (gx, gy)
        )
    learner = L.Learner(
        cfg,
        q,
        episode=draw(st.sampled_from([0, 15, 30, 40]) | st.integers(0, 300)),  # floors: 15, 30, 40
        iteration=draw(st.integers(0, 120)),
        area=draw(st.sampled_from(arena.areas())),
        episode_start_t=draw(st.none() | st.just(t0)),
        pending=pending,
        successes=draw(st.integers(0, 5)),
        failures=draw(st.integers(0, 5)),
        aborted=draw(st.integers(0, 5)),
        total_iterations=draw(st.integers(0, 10**6)),
    )
    t = t0 + draw(st.sampled_from([0.0, 1.0, 9.5]) | st.floats(0, 100))
    now = draw(poses(arena, t))
    spray = None
    if draw(st.booleans()):
        spray = draw(poses(arena, draw(st.floats(t0, t))))
    obs = briq.Observation(t, now.insect, now.robot, spray)
    return learner, obs, draw(st.integers(0, 2**32))


@needs_kernel
@settings(max_examples=200, deadline=None)
@given(situations())
def test_kernel_step_is_the_reference_bit_for_bit(sit):
    learner, obs, seed = sit
    kernel = L._kernel(learner.config)
    assert kernel is not None
    rng_c, rng_r = np.random.default_rng(seed), np.random.default_rng(seed)
    out_c = kernel.step(learner, obs, rng_c)
    assert out_c is not None, "the kernel declined a valid observation"
    out_r = L.step_reference(learner, obs, rng_r)
    same(out_c, out_r, "step")
    assert rng_c.bit_generator.state == rng_r.bit_generator.state


@needs_kernel
@settings(max_examples=60, deadline=None)
@given(situations(), st.integers(0, 2**32))
def test_a_whole_episode_is_the_reference(sit, seed):
    """Chained steps: the kernel's own output fed back in, against the reference's."""
    learner, obs, _ = sit
    rng_c, rng_r = np.random.default_rng(seed), np.random.default_rng(seed)
    lc = lr = learner._replace(pending=None, iteration=0, episode_start_t=None)
    move = np.random.default_rng(seed + 1)
    w, h = learner.config.arena.size_mm
    x, y, hd = obs.insect
    for k in range(30):
        o = briq.Observation(obs.t + 9.0 * k, (x, y, hd), obs.robot, None)
        lc, dc = L.step(lc, o, rng_c)
        lr, dr = L.step_reference(lr, o, rng_r)
        same((lc, dc), (lr, dr), f"step {k}")
        if dc.outcome is not None:
            lc, lr = briq.end_episode(lc, dc.outcome), briq.end_episode(lr, dr.outcome)
        x = min(max(x + float(move.normal(0, 40)), 0.0), w)
        y = min(max(y + float(move.normal(0, 40)), 0.0), h)
        hd = float(move.uniform(-180, 540))
    assert rng_c.bit_generator.state == rng_r.bit_generator.state


def _outcome(fn, *args):
    try:
        return ("ok", fn(*args))
    except Exception as exc:  # the comparison is the point: type and message
        return ("raised", type(exc), str(exc))


bad_values = st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 1e9, 3, True, "1"])


@needs_kernel
@settings(max_examples=150, deadline=None)
@given(situations(), st.integers(0, 6), bad_values, st.booleans())
def test_where_the_kernel_declines_step_is_the_reference(sit, field, bad, backwards):
    """Bad fields, time going backwards, an ended episode: the same error (or result)."""
    learner, obs, seed = sit
    ins, rob, t = list(obs.insect), list(obs.robot), obs.t
    if field < 3:
        ins[field] = bad
    elif field < 5:
        rob[field - 3] = bad
    elif field == 5:
        t = bad
    else:
        learner = learner._replace(outcome="failure")
    if backwards and learner.pending is not None:
        t = learner.pending.at.t - 1.0
    o = briq.Observation(t, tuple(ins), tuple(rob), obs.spray_start)
    got = _outcome(L.step, learner, o, np.random.default_rng(seed))
    want = _outcome(L.step_reference, learner, o, np.random.default_rng(seed))
    if got[0] == "ok" and want[0] == "ok":
        same(got[1], want[1], "step")
    else:
        assert got == want


@needs_kernel
@settings(max_examples=300, deadline=None)
@given(rulebases(max_inputs=2, dont_care=False), st.floats(-50, 50), st.floats(-50, 50))
def test_kernel_reward_is_the_scalar_centroid(rb, dd, de):
    if len(rb.inputs) != 2:
        rb = SHIPPED["reward_ch4"]
    cfg = briq.LearnerConfig(rulebase=rb)
    kernel = L._kernel(cfg)
    crb = compile_rulebase(rb)
    assert kernel is not None
    want = crb.scalar_centroid(crb.scalar_levels((dd, de))[1])[0]
    same(kernel.reward(dd, de), want, "reward")


@needs_kernel
def test_kernel_reward_by_hand_on_the_thesis_table():
    """fuzzy_reward's worked value (reaction.py doctest): Δd = 30, Δe = −40 → −0.5878…"""
    kernel = L._kernel(briq.LearnerConfig())
    assert round(kernel.reward(30.0, -40.0), 12) == -0.587804878049


def test_configs_the_kernel_does_not_take_run_the_reference():
    """A rule base with a don't-care term (no full 2-D table) has no kernel data."""
    rb = SHIPPED["reward_ch4"]
    r0 = rb.rules[0]
    dc = rb.__class__(
        rb.name,
        rb.inputs,
        rb.output,
        (r0.__class__((None, r0.antecedent[1]), r0.consequent), *rb.rules[1:]),
        rb.default,
    )
    cfg = briq.LearnerConfig(rulebase=dc)
    assert L.kernel_data(cfg) is None
    assert L._kernel(cfg) is None
    lr, d = L.step(
        briq.init_learner(cfg),
        briq.Observation(0.0, (1690.0, 1406.25, 180.0), (2000.0, 1600.0)),
        np.random.default_rng(1),
    )
    assert d.action is not None and lr.iteration == 1


@needs_kernel
def test_the_kernel_draws_under_the_generators_lock():
    """As Generator.random does: a step waits while another holder has the lock, and
    leaves it free afterwards."""
    learner = briq.init_learner(briq.LearnerConfig())
    obs = briq.Observation(0.0, (1690.0, 1406.25, 180.0), (2000.0, 1600.0))
    rng = np.random.default_rng(5)
    lock = rng.bit_generator.lock
    out = []
    lock.acquire()
    th = threading.Thread(target=lambda: out.append(L.step(learner, obs, rng)))
    th.start()
    th.join(0.2)
    assert th.is_alive() and not out  # waiting for the lock
    lock.release()
    th.join(10)
    assert out and out[0][1].action is not None
    assert lock.acquire(blocking=False)  # released again
    lock.release()
    same(out[0], L.step_reference(learner, obs, np.random.default_rng(5)), "step")


@needs_kernel
def test_the_kernel_declines_odd_arguments_instead_of_guessing():
    """Objects that are not what the reference expects get None (the reference then
    raises its own error); a kernel is built once and checks what it is built from."""
    from briq import _speedups

    cfg = briq.LearnerConfig()
    kernel = L._kernel(cfg)
    learner = briq.init_learner(cfg)
    obs = briq.Observation(0.0, (1690.0, 1406.25, 180.0), (2000.0, 1600.0))
    rng = np.random.default_rng(1)
    assert kernel.step(learner, obs, object()) is None  # no bit_generator
    assert kernel.step(learner, object(), rng) is None
    assert kernel.step(object(), obs, rng) is None
    assert kernel.step(learner._replace(q=learner.q[:10]), obs, rng) is None
    other = briq.LearnerConfig(standoff_mm=30.0)
    assert kernel.step(learner._replace(config=other), obs, rng) is None  # not its config
    assert rng.bit_generator.state == np.random.default_rng(1).bit_generator.state  # no draw
    with pytest.raises(RuntimeError, match="initialised once"):
        kernel.__init__(*L.kernel_data(cfg))
    bad = list(L.kernel_data(cfg))
    bad[1] = (int, int, int, int)
    with pytest.raises(TypeError, match="tuple subclasses"):
        _speedups.Kernel(*bad)
    blank = _speedups.Kernel.__new__(_speedups.Kernel)
    assert blank.step(learner, obs, rng) is None
