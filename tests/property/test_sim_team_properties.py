"""Properties of several robots around one insect (chapter 5) that a wrong loop cannot pass."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

import briq
from briq import sim
from briq.geometry.segments import point_segment_distance, segments_cross
from briq.tasks.reaction import action_point

P = sim.SimParams()
P2 = replace(P, n_robots=2)
MAZE = briq.load_arena("maze_ch4")
TWO = replace(MAZE, other_robot_starts=((1650.0, 1650.0, 180.0),))
WALLS = sim.interior_walls(MAZE)
R = P.robot.radius_mm
CONTACT = sim.contact_mm(P)
STILL = replace(P2, insect=replace(P.insect, rest_to_walk_per_s=0.0, response_rate_per_s=0.0))
_x = st.floats(40.0, 2160.0)
_y = st.floats(40.0, 1760.0)
_target = st.tuples(st.floats(-500.0, 2700.0), st.floats(-500.0, 2300.0))


def _free(x: float, y: float, clearance: float) -> bool:
    return all(point_segment_distance(x, y, w) >= clearance for w in WALLS)


def _check_apart(robots, insect) -> None:
    """No two robots nearer than two radii, none touching the insect, a wall or the edge."""
    x0, y0, x1, y1 = sim.robot_bounds(MAZE, P.robot)
    for i, a in enumerate(robots):
        assert x0 <= a[0] <= x1 and y0 <= a[1] <= y1
        assert _free(a[0], a[1], R * (1 - 1e-9))
        assert math.hypot(a[0] - insect[0], a[1] - insect[1]) >= CONTACT
        for b in robots[:i]:
            assert math.hypot(a[0] - b[0], a[1] - b[1]) >= 2 * R


@given(
    seed=st.integers(0, 2**32 - 1),
    robots=st.tuples(st.tuples(_x, _y), st.tuples(_x, _y)),
    insect=st.tuples(_x, _y, st.floats(0.0, 359.9)),
    targets=st.tuples(_target, _target),
)
def test_two_robots_never_overlap_each_other_the_insect_or_a_wall_at_any_step(
    seed, robots, insect, targets
):
    """Every step of two drives (then retreats), each robot the other's obstacle, keeps the rules."""
    ins = sim.Insect(*insect, mode=sim.MODES.index("walk"))
    assume(all(_free(x, y, R) for x, y in robots) and _free(ins.x, ins.y, 1.0))
    assume(all(math.hypot(x - ins.x, y - ins.y) >= CONTACT for x, y in robots))
    (ax, ay), (bx, by) = robots
    assume(math.hypot(ax - bx, ay - by) >= 2 * R)
    rng = np.random.default_rng(seed)
    bots = [sim.Robot(ax, ay, 0.0), sim.Robot(bx, by, 0.0)]
    for k in range(150):
        for i in (0, 1):
            other = ((bots[1 - i].x, bots[1 - i].y),)
            old = bots[i]
            if k < 100:
                goal = sim.reachable_target(ins, targets[i], MAZE, P, WALLS)
                new = sim.robot_toward(old, goal, ins, MAZE, P, WALLS, P.insect.dt_s, other)
            else:
                new = sim.robot_retreat(old, ins, MAZE, P, WALLS, P.insect.dt_s, other)
            for seg in WALLS:
                if (new.x, new.y) != (old.x, old.y):
                    assert not segments_cross(old.x, old.y, new.x, new.y, seg)
            bots[i] = new
            _check_apart(bots, (ins.x, ins.y))
        ins = sim.insect_step(ins, (), MAZE, P, rng, WALLS, tuple((b.x, b.y) for b in bots))
        _check_apart(bots, (ins.x, ins.y))  # nor does the insect walk into either


@given(
    seed=st.integers(0, 2**32 - 1),
    targets=st.lists(st.tuples(_target, _target), min_size=4, max_size=4),
    reactivity=st.floats(0.2, 3.0),
)
def test_two_robot_iterations_keep_the_rules_and_never_collide(seed, targets, reactivity):
    rng = np.random.default_rng(seed)
    w = sim.start_world(TWO, reactivity, params=P2)
    for pair in targets:
        it = sim.run_actions(w, pair, TWO, P2, rng)
        assert it.stop != "collision"
        s = it.spray_start
        if s is not None:  # None: the insect entered a restricted cell before the spray
            _check_apart(s.robots, s.insect)
        w = it.world
        _check_apart([(r.x, r.y) for r in w.robots], (w.insect.x, w.insect.y))
        assert len(w.others) == 1
        if it.stop is not None:
            break


@given(
    seed=st.integers(0, 2**32 - 1),
    directions=st.tuples(st.integers(0, 7), st.integers(0, 7)),
    distances=st.tuples(st.sampled_from((230.0, 260.0, 290.0)), st.sampled_from((230.0, 290.0))),
)
def test_the_spray_begins_when_the_last_robot_arrives_or_at_the_timeout(
    seed, directions, distances
):
    """With an insect that stays put, at spray_start every robot stands on its action point
    (no sooner than its straight way allows), unless the travel timeout came first."""
    w = sim.start_world(TWO, 1.0, params=STILL)
    ins = (w.insect.x, w.insect.y)
    targets = tuple(action_point(ins, a, d) for a, d in zip(directions, distances, strict=True))
    it = sim.run_actions(w, targets, TWO, STILL, np.random.default_rng(seed))
    s = it.spray_start
    assert s.insect[:2] == ins and all(p.t0 == s.t for p in it.world.puffs)
    assert len(it.world.puffs) == 2
    timeout = STILL.robot.travel_timeout_s
    if s.t < timeout:
        for start, target, at in zip(w.robots, targets, s.robots, strict=True):
            goal = sim.reachable_target(w.insect, target, TWO, STILL, WALLS)
            assert math.hypot(at[0] - goal[0], at[1] - goal[1]) < 1e-6
            way = math.hypot(goal[0] - start.x, goal[1] - start.y)
            assert s.t + STILL.insect.dt_s >= way / STILL.robot.speed_mm_s - 1e-9
    else:
        assert s.t < timeout + STILL.insect.dt_s + 1e-9
    assert it.world.insect.t >= s.t + STILL.robot.react_s - 1e-9


@given(
    a=st.tuples(st.floats(0.0, 2200.0), st.floats(0.0, 1800.0), st.floats(0.0, 10.0)),
    b=st.tuples(st.floats(0.0, 2200.0), st.floats(0.0, 1800.0), st.floats(0.0, 10.0)),
    at=st.tuples(st.floats(0.0, 2200.0), st.floats(0.0, 1800.0), st.floats(0.0, 20.0)),
)
def test_odor_from_two_puffs_is_the_sum_of_each_alone(a, b, at):
    pa, pb = sim.Puff(*a, 1.0), sim.Puff(*b, 1.0)
    x, y, t = at
    ca = sim.concentration((pa,), x, y, t, P.odor, WALLS)
    cb = sim.concentration((pb,), x, y, t, P.odor, WALLS)
    both = sim.concentration((pa, pb), x, y, t, P.odor, WALLS)
    assert both == ca + cb and both >= ca >= 0.0 and both >= cb >= 0.0
    assert sim.concentration((pb, pa), x, y, t, P.odor, WALLS) == cb + ca
