"""Chapter 6's properties: eq. 6.1-6.2 moves with the scene and inverts; the goal's two modes; the levels."""

import itertools
import math

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from briq.geometry.camera import aim, insect_position, insect_xy
from briq.geometry.trajectory import distances, goal, nearest
from briq.rl.qtable import q_update
from briq.tasks.ch6 import (
    CHOOSE,
    N_CELLS,
    Ch6Params,
    action_cell,
    action_position,
    behavior_state,
    classify_motion,
    inner_search,
)

coord = st.floats(-2000.0, 2000.0)
angle = st.floats(-720.0, 720.0)
elev = st.floats(0.5, 85.0)
dims = st.fixed_dictionaries(
    {"r1": st.floats(0.0, 60.0), "l": st.floats(5.0, 80.0), "h1": st.floats(5.0, 150.0)}
)


def segments(pts, closed):
    return [*itertools.pairwise(pts), *([(pts[-1], pts[0])] if closed else [])]


def rot(x, y, deg):
    a = math.radians(deg)
    return x * math.cos(a) - y * math.sin(a), x * math.sin(a) + y * math.cos(a)


@given(coord, coord, angle, angle, elev, dims, angle, coord, coord)
def test_camera_moves_with_the_scene(rx, ry, h, az, el, d, turn, tx, ty):
    b = insect_position([rx, ry], h, az, el, **d)
    rrx, rry = rot(rx, ry, turn)
    b2 = insect_position([rrx + tx, rry + ty], h + turn, az, el, **d)
    bx, by = rot(float(b[0]), float(b[1]), turn)
    assert math.isclose(float(b2[0]), bx + tx, abs_tol=1e-6)
    assert math.isclose(float(b2[1]), by + ty, abs_tol=1e-6)


@given(coord, coord, angle, elev, dims)
def test_zero_azimuth_is_on_the_heading_line(rx, ry, h, el, d):
    b = insect_position([rx, ry], h, 0.0, el, **d)
    dx, dy = float(b[0]) - rx, float(b[1]) - ry
    a = math.radians(h)
    assert abs(dx * math.sin(a) - dy * math.cos(a)) <= 1e-6 * (
        1.0 + math.hypot(dx, dy)
    )  # on the line
    assert dx * math.cos(a) + dy * math.sin(a) > d["l"]  # ahead of the robot, beyond the arm


@given(coord, coord, angle, st.floats(-179.0, 180.0), elev, dims)
def test_aim_inverts_insect_position(rx, ry, h, az, el, d):
    b = insect_position([rx, ry], h, az, el, **d)
    az2, el2 = aim((rx, ry, h), (float(b[0]), float(b[1])), **d)
    assert math.isclose(el2, el, abs_tol=1e-6)
    assert abs((az2 - az + 180.0) % 360.0 - 180.0) <= 1e-6


@given(
    st.lists(st.tuples(coord, coord), min_size=2, max_size=6),
    st.booleans(),
    coord,
    coord,
    st.floats(1.0, 500.0),
)
def test_goal_is_on_the_circle_and_points_right(pts, closed, x, y, m):
    segs = segments(pts, closed)
    assume(all(math.dist(a, b) > 1.0 for a, b in segs))
    try:
        g = goal((x, y), pts, m, closed)
    except ValueError:
        assume(False)  # a closed path wholly inside the circle: no goal
        return
    assert math.isclose(math.dist((g.x, g.y), (x, y)), m, rel_tol=1e-9, abs_tol=1e-6)
    near = nearest((x, y), pts, closed)
    if g.mode == "far":
        assert near.distance >= m
        # collinear with the insect and the nearest point, toward it
        vx, vy = near.x - x, near.y - y
        assert math.isclose(g.x - x, m * vx / near.distance, abs_tol=1e-6)
        assert math.isclose(g.y - y, m * vy / near.distance, abs_tol=1e-6)
    else:
        assert near.distance < m
        if closed:
            total = sum(math.dist(a, b) for a, b in segs)
            ahead = (g.s - near.s) % total
            assert ahead > 0.0 or math.isclose(g.s, near.s + total)  # forward along the way
        else:
            assert g.s >= near.s  # forward along the path (the end, at worst)


@given(angle, angle, st.floats(0.0, 1000.0), angle)
def test_behavior_state_is_rotation_invariant_and_mirrored(h, gdir, dist, turn):
    p = Ch6Params()
    s = behavior_state(h, gdir, dist, p)
    assert 1 <= s <= 8
    assert behavior_state(h + turn, gdir + turn, dist, p) == s
    delta = (gdir - h + 180.0) % 360.0 - 180.0
    assume(abs(abs(delta) - 180.0) > 1e-6)  # straight behind is not mirrored (it counts left)
    mirror = behavior_state(-h, -gdir, dist, p)
    assert mirror == (s if s <= 2 else s + 3 if s <= 5 else s - 3)


@given(coord, coord, angle, coord, coord, angle, angle, coord, coord)
def test_classify_motion_is_rigid_motion_invariant(x0, y0, h0, dx, dy, dh, turn, tx, ty):
    assume(abs(math.hypot(dx, dy) - 20.0) > 1e-6)
    p = Ch6Params()
    m = classify_motion((x0, y0, h0), (x0 + dx, y0 + dy, h0 + dh), p)
    a, b = rot(x0, y0, turn), rot(x0 + dx, y0 + dy, turn)
    m2 = classify_motion(
        (a[0] + tx, a[1] + ty, h0 + turn), (b[0] + tx, b[1] + ty, h0 + dh + turn), p
    )
    rel = (math.degrees(math.atan2(dy, dx)) - h0 + 180.0) % 360.0 - 180.0
    assume(min(abs(abs(rel) - e) for e in (p.ahead_deg, p.side_deg)) > 1e-6)
    assert m2 == m


@given(coord, coord, angle, st.integers(0, N_CELLS - 1))
def test_action_position_lies_in_its_cell(x, y, h, c):
    p = Ch6Params()
    assert action_cell((x, y, h), action_position((x, y, h), c, p), p) == c


@given(
    st.integers(0, 2**32 - 1),
    st.integers(0, N_CELLS - 1),
    st.integers(1, 30),
    st.dictionaries(st.integers(0, N_CELLS - 1), st.floats(0.01, 1.0), max_size=5),
)
def test_inner_search_learns_only_what_it_walked(seed, start, steps, goals):
    p = Ch6Params(sub_steps=steps)
    q0 = np.random.default_rng(seed).uniform(0.0, 1.0, (N_CELLS, 9))
    res = inner_search(q0, goals, start, np.random.default_rng(seed), p)
    assert res.walk[0] == start and len(res.walk) <= steps + 1
    assert len(res.walk) == steps + 1 or res.chose
    met = [c for c in res.walk if c in goals]
    if met:
        assert res.cell in met and goals[res.cell] == max(goals[c] for c in met)
    else:
        assert res.cell == res.walk[-1]
    # only the cells walked from changed; "choose" only where the walk chose, by eq. 2.5, terminal
    left = set(res.walk[:-1]) | ({res.walk[-1]} if res.chose else set())
    for c in range(N_CELLS):
        if c not in left:
            assert np.array_equal(res.q[c], q0[c])
    last = res.walk[-1]
    if res.chose:
        r = 1.0 if last in goals else 0.0
        want = q_update(q0, last, CHOOSE, r, last, alpha=p.alpha, gamma=p.gamma, terminal=True)
        assert res.q[last, CHOOSE] == want[last, CHOOSE]
    else:
        assert np.array_equal(res.q[:, CHOOSE], q0[:, CHOOSE])


@given(
    st.lists(
        st.tuples(coord, coord, angle, st.floats(-179.0, 180.0), elev), min_size=1, max_size=20
    ),
    dims,
)
def test_batched_camera_equals_one_point_at_a_time(rows, d):
    a = np.array(rows)
    batched = insect_position(a[:, :2], a[:, 2], a[:, 3], a[:, 4], **d)
    one = [insect_position([x, y], h, az, el, **d) for x, y, h, az, el in rows]
    assert np.array_equal(batched, np.array(one))
    # the learner's scalar path (math, not numpy) is the same equation
    scalar = [insect_xy((x, y), h, az, el, **d) for x, y, h, az, el in rows]
    assert np.allclose(batched, np.array(scalar), rtol=1e-12, atol=1e-9)


@given(
    st.lists(st.tuples(coord, coord), min_size=2, max_size=6),
    st.booleans(),
    st.lists(st.tuples(coord, coord), min_size=1, max_size=10),
)
def test_batched_distances_equal_nearest_one_point_at_a_time(pts, closed, queries):
    segs = segments(pts, closed)
    assume(all(math.dist(a, b) > 1.0 for a, b in segs))
    want = [nearest(q, pts, closed).distance for q in queries]
    got = distances(queries, pts, closed)
    assert np.allclose(got, want, rtol=1e-12, atol=1e-9)
    # and no trajectory point is nearer than that: the nearest is a minimum over the vertices too
    for q, dq in zip(queries, got, strict=True):
        assert dq <= min(math.dist(q, p) for p in pts) + 1e-9
