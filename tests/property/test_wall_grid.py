"""The wall grid (#23) skips only tests whose answer it knows: every wall test on `Walls`
gives the wall-by-wall answer, on random walls, on segments made to touch them, and on the
hostile inputs a review found (NaN, inf, huge segments, lists, mutated walls)."""

from __future__ import annotations

import itertools
import math
import pickle

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import briq
from briq import sim
from briq.geometry.segments import (
    GRID_BOUNDS,
    Walls,
    clear_of,
    corner_graph,
    corner_points,
    crosses_any,
    far_from,
    first_crossed,
    point_segment_distance,
    segment_distance,
    segments_cross,
    shortest_way,
    wall_clearance,
    wall_grid,
    walls_within,
)

# Coordinates on a half-millimetre lattice make touching, collinear and end-to-end
# cases common; the floats between them make the generic ones.
lattice = st.integers(-400, 400).map(lambda k: k / 2.0)
coord = st.one_of(lattice, st.floats(-250.0, 250.0))
point = st.tuples(coord, coord)
wall = st.tuples(coord, coord, coord, coord)
walls_st = st.lists(wall, min_size=1, max_size=6).map(tuple)


def naive_first(ax, ay, bx, by, walls):
    return next((w for w in walls if segments_cross(ax, ay, bx, by, w)), None)


def naive_clear(ax, ay, bx, by, walls, c):
    return all(segment_distance(ax, ay, bx, by, w) >= c for w in walls)


def touching(walls, data):
    """A segment that ends on one of the walls (or at its end), from anywhere."""
    x0, y0, x1, y1 = data.draw(st.sampled_from(walls))
    u = data.draw(st.sampled_from([0.0, 0.25, 0.5, 1.0]))
    a = data.draw(point)
    return a, (x0 + u * (x1 - x0), y0 + u * (y1 - y0))


@given(walls=walls_st, a=point, b=point, data=st.data())
def test_first_crossed_and_crosses_any_are_the_wall_by_wall_answer(walls, a, b, data):
    if data.draw(st.booleans()):
        a, b = touching(walls, data)
    compiled = Walls(walls)
    want = naive_first(*a, *b, walls)
    for ws in (compiled, walls):
        assert first_crossed(*a, *b, ws) == want
        assert crosses_any(*a, *b, ws) is (want is not None)
    assert first_crossed(*b, *a, compiled) == naive_first(*b, *a, walls)


@given(walls=walls_st, a=point, b=point, c=st.floats(0.0, 80.0), data=st.data())
def test_clear_of_and_far_from_are_the_wall_by_wall_answer(walls, a, b, c, data):
    if data.draw(st.booleans()):
        a, b = touching(walls, data)
    compiled = Walls(walls)
    assert clear_of(*a, *b, compiled, c) is naive_clear(*a, *b, walls, c)
    far = all(point_segment_distance(*b, w) >= c for w in walls)
    assert far_from(*b, compiled, c) is far
    assert far_from(*b, walls, c) is far


@given(walls=walls_st, p=point, reach=st.floats(0.0, 300.0))
def test_the_grid_keeps_every_wall_that_comes_within_reach(walls, p, reach):
    compiled = Walls(walls)
    kept = walls_within(compiled, *p, reach)
    for w in walls:
        if point_segment_distance(*p, w) <= reach:
            assert w in kept
    assert list(kept) == [w for w in walls if w in kept]  # in the walls' order
    assert wall_clearance(compiled, *p) <= min(point_segment_distance(*p, w) for w in walls)


def test_the_grid_by_hand():
    w = Walls([(0.0, 0.0, 100.0, 0.0)])
    g = w.grid
    assert g is not None
    assert (g.x0, g.y0, g.x0 + g.nx * g.cell_mm) == (-50.0, -50.0, 150.0)  # half the side round
    near = wall_clearance(w, 50.0, 40.0)
    assert 40.0 - g.cell_mm * math.sqrt(0.5) - 1e-6 <= near <= 40.0  # half a cell's diagonal
    assert wall_clearance(w, 50.0, 0.0) == 0.0  # on the wall
    assert wall_clearance(w, 50.0, 1e6) == 0.0  # outside the grid: no bound
    assert wall_clearance(w, math.nan, 0.0) == wall_clearance(w, math.inf, 0.0) == 0.0
    assert wall_clearance((), 1.0, 1.0) == math.inf
    assert wall_clearance(((0.0, 0.0, 1.0, 1.0),), 50.0, 50.0) == 0.0  # a plain tuple: none
    assert walls_within(w, 50.0, 40.0, 10.0) == ()
    assert walls_within(w, 50.0, 40.0, math.nan) == [w[0]]  # NaN: every wall is tested
    assert Walls().grid is None and wall_grid([]) is None
    assert w == ((0.0, 0.0, 100.0, 0.0),) and Walls([[0, 0, 1, 1]]) == ((0.0, 0.0, 1.0, 1.0),)


def test_walls_pickle_without_their_grid_and_rebuild_it():
    w = sim.interior_walls(briq.load_arena("maze_ch4"))
    assert type(w) is Walls and w.grid is not None
    raw = pickle.dumps(w)
    assert len(raw) < 1000  # the walls, not the grid
    back = pickle.loads(raw)
    assert type(back) is Walls and back == w and back.grid is not None


def test_walls_the_grid_cannot_serve_are_tested_one_by_one():
    """Found by review (#23): each raised, or answered otherwise than 7d38153."""
    inf, nan = math.inf, math.nan
    for walls, want in [
        (((5.0, -1.0, 5.0, inf),), True),
        (((5.0, -1.0, 5.0, nan),), False),
        (((-1e308, -1.0, 1e308, 1.0),), True),  # its extent overflows
    ]:
        assert Walls(walls).grid is None
        assert crosses_any(0.0, 0.0, 10.0, 0.0, Walls(walls)) is want
        assert crosses_any(0.0, 0.0, 10.0, 0.0, walls) is want
    many = Walls([(float(k), 0.0, float(k), 1.0) for k in range(GRID_BOUNDS // 63)])
    assert many.grid is None  # fewer than 8 x 8 cells would be left: none


def test_hostile_coordinates_get_the_wall_by_wall_answer():
    """Found by review (#23): NaN points and a segment 1e8 times the walls' size."""
    nan = math.nan
    w = ((5.0, -1.0, 5.0, 1.0),)
    for walls in (Walls(w), w):
        assert naive_first(nan, 0.0, 10.0, 0.0, w) is not None  # 7d38153's answer: a crossing
        assert crosses_any(nan, 0.0, 10.0, 0.0, walls)
        assert far_from(nan, 0.0, walls, 1.0) is False
        assert far_from(0.0, 0.0, walls, nan) is False
    puff = sim.Puff(nan, 0.0, 0.0, 1.0)
    odor = sim.SimParams().odor
    assert (
        sim.concentration((puff,), 10.0, 0.0, 1.0, odor, Walls([(50.0, -10.0, 50.0, 10.0)])) == 0.0
    )
    long = (0.8323328066213028, 0.6773335882390431, 0.13780796396973805, 0.6404332083450334)
    a, b = long[:2], (56194670.9859649, 87928945.92317693)  # a is the wall's end
    assert segments_cross(*a, *b, long)
    assert crosses_any(*a, *b, Walls([long])) and not clear_of(*a, *b, Walls([long]), 1e-300)


def test_walls_as_lists_arrays_and_mutated_lists_are_read_as_they_are_now():
    """Found by review (#23): lists of lists broke a cache key, an array its truth value, and
    a tuple of lists mutated after a call met a stale grid."""
    assert shortest_way(
        (0.0, 0.0), (10.0, 0.0), [[5.0, -1.0, 5.0, 20.0]], 1.0, (-50, -50, 50, 50)
    ) == (
        (3.0, -3.0),
        (10.0, 0.0),
    )
    assert crosses_any(
        0.0, 0.0, 10.0, 0.0, np.array([[5.0, -1.0, 5.0, 1.0], [6.0, -1.0, 6.0, 1.0]])
    )
    w = ([0.0, 0.0, 100.0, 0.0],)
    assert crosses_any(50.0, -1.0, 50.0, 1.0, w)
    w[0][1] = w[0][3] = 500.0
    assert crosses_any(50.0, 499.0, 50.0, 501.0, w)


def floyd_distance(start, goal, walls, clearance, bounds):
    """The shortest way's length by another algorithm: Floyd–Warshall over start, goal and
    the corners inside the bounds, each edge a disc of the clearance can take."""
    passes = clearance * (1.0 - 1e-9)
    x0, y0, x1, y1 = bounds
    nodes = [start, goal] + [
        p for p in corner_points(walls, clearance + 1.0) if x0 <= p[0] <= x1 and y0 <= p[1] <= y1
    ]
    n = len(nodes)
    d = [[0.0 if i == j else math.inf for j in range(n)] for i in range(n)]
    for i, (ax, ay) in enumerate(nodes):
        for j, (bx, by) in enumerate(nodes):
            if i != j and naive_clear(ax, ay, bx, by, walls, passes):
                d[i][j] = math.hypot(bx - ax, by - ay)
    for k in range(n):
        for i in range(n):
            for j in range(n):
                d[i][j] = min(d[i][j], d[i][k] + d[k][j])
    return d[0][1]


@given(walls=walls_st, a=point, b=point, c=st.floats(0.5, 40.0))
def test_shortest_way_is_shortest_with_kept_edges_and_without(walls, a, b, c):
    bounds = (-300.0, -300.0, 300.0, 300.0)
    compiled = Walls(walls)
    way = shortest_way(a, b, compiled, c, bounds)
    assert shortest_way(a, b, compiled, c, bounds) == way  # again, from the kept graph
    assert shortest_way(a, b, walls, c, bounds) == way  # a plain tuple: every edge afresh
    best = floyd_distance(a, b, walls, c, bounds)
    if not way:
        assert best == math.inf
        return
    legs = [a, *way]
    assert way[-1] == b
    for (ax, ay), (bx, by) in itertools.pairwise(legs):
        assert naive_clear(ax, ay, bx, by, walls, c * (1.0 - 1e-9))
    total = sum(math.hypot(q[0] - p[0], q[1] - p[1]) for p, q in itertools.pairwise(legs))
    assert total == pytest.approx(best, rel=1e-12, abs=1e-9)


def test_a_kept_corner_graph_holds_each_edge_clear_of_gives():
    walls = sim.interior_walls(briq.load_arena("maze_ch4"))
    bounds = (37.0, 37.0, 2163.0, 1763.0)
    graph = corner_graph(walls, 37.0, bounds)
    assert corner_graph(walls, 37.0, bounds) is graph  # kept by the Walls
    assert corner_graph(tuple(walls), 37.0, bounds) is not corner_graph(tuple(walls), 37.0, bounds)
    assert graph.corners
    for i, (ax, ay) in enumerate(graph.corners):
        for j, (bx, by) in enumerate(graph.corners):
            ok = naive_clear(ax, ay, bx, by, walls, 37.0 * (1.0 - 1e-9))
            assert graph.edge(i, j) == (math.hypot(bx - ax, by - ay) if ok else None)
