"""Sectors (SPEC.md §3), the maze arena and Algorithm 1, by hand."""

import math
import re

import pytest

import briq
from briq import ArenaError, location_cell, next_area, sector8, subgoal, wrap_angle

MAZE = briq.load_arena("maze_ch4")


@pytest.mark.parametrize(
    ("angle", "sector"),
    [
        (0.0, 1),
        (22.5, 1),
        (22.500001, 2),
        (-22.5, 8),
        (337.5, 8),
        (337.500001, 1),
        (45.0, 2),
        (67.5, 2),
        (67.500001, 3),
        (112.5, 3),
        (157.5, 4),
        (180.0, 5),
        (202.5, 5),
        (202.500001, 6),
        (247.5, 6),
        (270.0, 7),
        (292.5, 7),
        (315.0, 8),
        (359.9999, 1),
        (360.0, 1),
        (720.0 + 22.5, 1),
        (-90.0, 7),
        (1e9, 7),
        (-1e9, 3),
    ],
)
def test_sector_boundaries_are_right_closed(angle, sector):
    assert sector8(angle) == sector


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_sector_of_a_non_finite_angle_raises(bad):
    with pytest.raises(briq.AngleError, match=re.escape(f"angle_deg must be finite, got {bad!r}")):
        sector8(bad)


def test_wrap_angle():
    assert wrap_angle(-90.0) == 270.0
    assert wrap_angle(360.0) == 0.0
    assert wrap_angle(-1e-20) == 0.0  # 360 - 1e-20 rounds to 360: still in [0, 360)


def test_maze_geometry():
    assert MAZE.size_mm == (2200.0, 1800.0)
    assert MAZE.grid == (24, 16)
    assert location_cell(0.0, 0.0, MAZE) == (0, 0)
    assert location_cell(2200.0, 1800.0, MAZE) == (
        23,
        15,
    )  # right/top edges belong to the last cell
    assert location_cell(91.67, 112.5, MAZE) == (1, 1)
    assert location_cell(91.66, 112.49, MAZE) == (0, 0)
    start = location_cell(*MAZE.insect_start[:2], MAZE)
    assert start == (18, 12)  # (1730, 1370) mm: the calibrated start (maze_ch4.toml)
    assert not briq.is_restricted(start, MAZE)
    assert briq.is_restricted((0, 5), MAZE) and briq.is_restricted((15, 7), MAZE)
    assert briq.in_goal((20, 2), MAZE) and not briq.in_goal((18, 2), MAZE)
    assert subgoal(3, MAZE) == (1925.0, 337.5)
    assert briq.validate_arena(MAZE) == []


@pytest.mark.parametrize(("x", "y"), [(-0.1, 5.0), (5.0, 1800.1), (2200.5, 0.0), (math.nan, 1.0)])
def test_points_outside_the_platform_are_errors(x, y):
    with pytest.raises(ArenaError):
        location_cell(x, y, MAZE)


# Algorithm 1, each branch, with the shipped thresholds 8, 15, 9, 14.
@pytest.mark.parametrize(
    ("area", "cell", "expected"),
    [
        (1, (7, 12), 2),
        (1, (8, 12), 1),
        (1, (8, 3), 1),
        (2, (16, 3), 3),
        (2, (15, 3), 2),
        (2, (5, 10), 1),
        (2, (5, 9), 2),
        (2, (16, 12), 3),  # x rule first
        (3, (13, 3), 2),
        (3, (14, 3), 3),
        (3, (20, 12), 3),
    ],
)
def test_algorithm_1_transitions(area, cell, expected):
    assert next_area(area, cell, MAZE) == expected


def test_arena_file_errors_name_the_problem(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text(
        'name = "x"\nsize_mm = [10, 10]\ngrid = [2, 2]\nstart_area = 1\n'
        "goal = [{ x = [5, 5], y = [0, 0] }]\nsubgoals = [{ area = 1, x = 1, y = 1 }]\n"
        'insect_start = [1, 1, 0]\nrobot_start = [2, 2, 0]\ncolour = "red"\n',
        encoding="utf-8",
    )
    with pytest.raises(ArenaError, match=re.escape(f"{p}: unknown field 'colour'")):
        briq.load_arena(p)
    p.write_text(p.read_text().replace('colour = "red"\n', ""), encoding="utf-8")
    with pytest.raises(ArenaError, match=re.escape("goal: cell (5, 0) is outside the 2 x 2 grid")):
        briq.load_arena(p)
    with pytest.raises(ArenaError, match="not a shipped arena"):
        briq.load_arena("maze_ch9")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"name": "x", "size_mm": [NaN, 10]}', "NaN is not allowed (expected a finite number)"),
        ('{"name": "x", "grid": [2, 2], "grid": [3, 3]}', 'duplicate key "grid"'),
        ('{"name": "x"', "not JSON: Expecting ',' delimiter: line 1 column 13 (char 12)"),
        ("[1, 2]", "expected a table/object at the top"),
    ],
)
def test_arena_json_is_read_strictly(tmp_path, text, message):
    p = tmp_path / "a.json"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(ArenaError, match=re.escape(f"{p}: {message}")):
        briq.load_arena(p)


def test_arena_file_that_is_not_utf8_is_an_arena_error(tmp_path):
    p = tmp_path / "a.json"
    p.write_bytes(b'{"name": "\xff"}')
    with pytest.raises(
        ArenaError, match=re.escape(f"{p}: not UTF-8 text: 'utf-8' codec can't decode")
    ):
        briq.load_arena(p)
