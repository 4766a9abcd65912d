"""The wall grid (#23) skips only tests whose answer it knows: every wall test, grid or not,
gives the wall-by-wall answer, on random walls and on segments made to touch them."""

from __future__ import annotations

import heapq
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

import briq
from briq import sim
from briq.geometry.segments import (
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
    wall_clearances,
    wall_grid,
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


@given(walls=walls_st, a=point, b=point)
def test_first_crossed_and_crosses_any_are_the_wall_by_wall_answer(walls, a, b):
    want = naive_first(*a, *b, walls)
    assert first_crossed(*a, *b, walls) == want
    assert crosses_any(*a, *b, walls) is (want is not None)


@given(walls=walls_st, data=st.data())
def test_a_segment_that_ends_on_a_wall_is_answered_as_wall_by_wall(walls, data):
    a, b = touching(walls, data)
    assert first_crossed(*a, *b, walls) == naive_first(*a, *b, walls)
    assert first_crossed(*b, *a, walls) == naive_first(*b, *a, walls)


@given(walls=walls_st, a=point, b=point, c=st.floats(0.0, 80.0), data=st.data())
def test_clear_of_and_far_from_are_the_wall_by_wall_answer(walls, a, b, c, data):
    if data.draw(st.booleans()):
        a, b = touching(walls, data)
    assert clear_of(*a, *b, walls, c) is naive_clear(*a, *b, walls, c)
    assert far_from(*b, walls, c) is all(point_segment_distance(*b, w) >= c for w in walls)


@given(walls=walls_st, p=point)
def test_the_grid_bounds_every_wall_distance_from_below(walls, p):
    grid = wall_grid(walls)
    assert grid is not None
    bounds = wall_clearances(grid, *p)
    dist = [point_segment_distance(*p, w) for w in walls]
    assert len(bounds) == len(walls)
    assert all(0.0 <= lo <= d or lo < 0.0 for lo, d in zip(bounds, dist, strict=True))
    assert all(lo <= d for lo, d in zip(bounds, dist, strict=True))
    assert wall_clearance(grid, *p) <= min(dist)


def test_the_grid_by_hand():
    g = wall_grid(((0.0, 0.0, 100.0, 0.0),))
    assert g is not None
    near = wall_clearance(g, 50.0, 60.0)
    assert 60.0 - g.cell_mm * math.sqrt(0.5) - 1e-6 <= near <= 60.0  # half a cell's diagonal
    assert wall_clearance(g, 50.0, 0.0) == 0.0  # on the wall
    far = wall_clearance(g, 50.0, 1e6)  # outside the grid: the wall's bounding box
    assert far == pytest.approx(1e6, rel=1e-9) and far < 1e6
    assert wall_clearance(g, math.nan, 0.0) == 0.0 and wall_clearance(g, math.inf, 0.0) == 0.0
    assert wall_grid(()) is None and wall_grid([]) is None
    walls = ((0.0, 0.0, 1.0, 1.0),)
    assert wall_grid(walls) is wall_grid(walls)  # once per tuple
    assert wall_grid(list(walls)) is not wall_grid(list(walls))  # a list may change: afresh


def test_a_disc_that_grazes_a_wall_is_not_clear():
    """Just under the clearance from a wall's end: the grid must not wave it through."""
    w = ((0.0, 0.0, 100.0, 0.0),)
    assert not clear_of(150.0, 10.0, 103.0, 4.0, w, 5.0 + 1e-12)  # ends 5 mm from (100, 0)
    assert clear_of(150.0, 10.0, 103.0, 4.0, w, 5.0 - 1e-12)
    assert far_from(103.0, 4.0, w, 5.0) and not far_from(103.0, 4.0, w, 5.0 + 1e-12)


def live_shortest_way(start, goal, walls, clearance, bounds):
    """shortest_way as it was before #23: every edge tested when it is reached."""
    passes = clearance * (1.0 - 1e-9)
    if naive_clear(*start, *goal, walls, passes):
        return (goal,)
    x0, y0, x1, y1 = bounds
    nodes = [start, goal] + [
        p for p in corner_points(walls, clearance + 1.0) if x0 <= p[0] <= x1 and y0 <= p[1] <= y1
    ]
    best, prev, heap, done = {0: 0.0}, {}, [(0.0, 0)], set()
    while heap:
        d, i = heapq.heappop(heap)
        if i in done:
            continue
        done.add(i)
        if i == 1:
            break
        for j in range(1, len(nodes)):
            (ax, ay), (bx, by) = nodes[i], nodes[j]
            if j in done or not naive_clear(ax, ay, bx, by, walls, passes):
                continue
            nd = d + math.hypot(bx - ax, by - ay)
            if nd < best.get(j, math.inf):
                best[j], prev[j] = nd, i
                heapq.heappush(heap, (nd, j))
    if 1 not in done:
        return ()
    way = [1]
    while way[-1] != 0:
        way.append(prev[way[-1]])
    return tuple(nodes[k] for k in reversed(way[:-1]))


@given(walls=walls_st, a=point, b=point, c=st.floats(0.5, 40.0))
def test_shortest_way_is_the_way_every_edge_tested_live_gives(walls, a, b, c):
    bounds = (-300.0, -300.0, 300.0, 300.0)
    assert shortest_way(a, b, walls, c, bounds) == live_shortest_way(a, b, walls, c, bounds)


def test_corner_graph_holds_each_corner_edge_clear_of_says():
    walls = sim.interior_walls(briq.load_arena("maze_ch4"))
    corners, edges = corner_graph(walls, 37.0, (37.0, 37.0, 2163.0, 1763.0))
    assert corners and len(edges) == len(corners)
    for (ax, ay), row in zip(corners, edges, strict=True):
        for (bx, by), length in zip(corners, row, strict=True):
            ok = naive_clear(ax, ay, bx, by, walls, 37.0 * (1.0 - 1e-9))
            assert length == (math.hypot(bx - ax, by - ay) if ok else None)
