"""Wall geometry (briq.geometry.segments): hand cases and properties."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from briq.geometry.segments import (
    clear_of,
    corner_points,
    point_segment_distance,
    segment_distance,
    segments_cross,
    shortest_way,
)


@pytest.mark.parametrize(
    ("a", "b", "wall", "expected"),
    [
        ((0, 0), (10, 10), (0, 10, 10, 0), True),
        ((0, 0), (4, 4), (0, 10, 10, 0), False),
        ((0, 0), (10, 0), (5, 0, 20, 0), True),  # collinear, overlapping
        ((0, 0), (4, 0), (5, 0, 20, 0), False),  # collinear, apart
        ((0, 0), (5, 5), (5, 5, 9, 0), True),  # touches an end
        ((0, 0), (1, 1), (5, -5, 5, 5), False),  # bounding boxes apart
        ((0, 0), (10, 0), (5, -5, 5, 5), True),  # a proper crossing
    ],
)
def test_segment_crossing(a, b, wall, expected):
    assert segments_cross(*map(float, a), *map(float, b), tuple(map(float, wall))) is expected


def test_distances_by_hand():
    wall = (0.0, 0.0, 10.0, 0.0)
    assert point_segment_distance(5.0, 3.0, wall) == 3.0  # above the middle
    assert point_segment_distance(13.0, 4.0, wall) == 5.0  # beyond the end: 3-4-5
    assert point_segment_distance(1.0, 1.0, (2.0, 2.0, 2.0, 2.0)) == math.sqrt(2.0)  # a point
    assert segment_distance(-5.0, 2.0, 15.0, 2.0, wall) == 2.0  # parallel
    assert segment_distance(5.0, -1.0, 5.0, 1.0, wall) == 0.0  # crossing
    assert clear_of(-5.0, 2.0, 15.0, 2.0, [wall], 1.9)
    assert not clear_of(-5.0, 2.0, 15.0, 2.0, [wall], 2.1)
    assert clear_of(100.0, 100.0, 200.0, 100.0, [wall], 50.0)  # far: the box test


def test_corner_points_lie_beyond_each_end_on_both_sides():
    pts = corner_points([(0.0, 0.0, 10.0, 0.0)], 2.0)
    assert sorted(pts) == [(-2.0, -2.0), (-2.0, 2.0), (12.0, -2.0), (12.0, 2.0)]


def test_shortest_way_goes_straight_round_an_end_or_nowhere():
    bounds = (-50.0, -50.0, 50.0, 50.0)
    assert shortest_way((0.0, 0.0), (10.0, 0.0), [], 1.0, bounds) == ((10.0, 0.0),)
    wall = (5.0, -1.0, 5.0, 20.0)
    way = shortest_way((0.0, 0.0), (10.0, 0.0), [wall], 1.0, bounds)
    assert way[-1] == (10.0, 0.0) and way[0][1] < -1.0  # under the wall's lower end
    closed = [(5.0, -60.0, 5.0, 60.0)]  # from edge to edge: no way round inside the bounds
    assert shortest_way((0.0, 0.0), (10.0, 0.0), closed, 1.0, bounds) == ()


coord = st.floats(-40.0, 40.0)


@given(sx=coord, sy=coord, gx=coord, gy=coord, wx=coord, wy=coord, length=st.floats(1.0, 30.0))
def test_every_leg_of_a_shortest_way_is_clear_and_no_shorter_than_straight(
    sx, sy, gx, gy, wx, wy, length
):
    walls = [(wx, wy, wx, wy + length)]
    c = 2.0
    assume(point_segment_distance(sx, sy, walls[0]) >= c)
    assume(point_segment_distance(gx, gy, walls[0]) >= c)
    way = shortest_way((sx, sy), (gx, gy), walls, c, (-100.0, -100.0, 100.0, 100.0))
    assert way and way[-1] == (gx, gy)  # a single free-standing wall always has a way round
    legs = [(sx, sy), *way]
    total = 0.0
    for (ax, ay), (bx, by) in itertools.pairwise(legs):
        assert clear_of(ax, ay, bx, by, walls, c * (1 - 1e-6))
        total += math.hypot(bx - ax, by - ay)
    assert total >= math.hypot(gx - sx, gy - sy) - 1e-9
