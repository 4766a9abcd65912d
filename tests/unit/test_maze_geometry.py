"""briq.geometry.maze builds chapter 4's maze from its free numbers (#24): the shipped
maze_ch4 at the defaults, and a refusal naming what is wrong otherwise. The band's and the
walls' mechanics are checked cell by cell on issue #12's hand-placed maze
(tests.worlds.HAND_MAZE), whose cells these hand computations name."""

from __future__ import annotations

import re
from dataclasses import fields, replace

import pytest

import briq
from briq.geometry.maze import (
    GOAL_CELLS,
    MazeError,
    MazeGeometry,
    cell_centre,
    maze_ch4,
    maze_ch5,
    maze_problems,
    restricted_cells,
)
from tests.worlds import HAND_MAZE

SHIPPED = briq.load_arena("maze_ch4")
HAND = maze_ch4(HAND_MAZE)


def test_defaults_give_the_shipped_maze_field_by_field():
    built = maze_ch4()
    for f in fields(type(SHIPPED)):
        assert getattr(built, f.name) == getattr(SHIPPED, f.name), f.name
    assert built == SHIPPED


def test_band_reads_one_cell_between_56_and_72_mm():
    # A cell touching a wall along a side has its centre 45.8 or 56.25 mm from it; one
    # touching it only at a corner, 72.5 mm: any band in between gives the shipped set.
    for band in (56.3, 60.0, 72.4):
        assert restricted_cells(replace(HAND_MAZE, band_mm=band)) == HAND.restricted
    assert (14, 7) in restricted_cells(replace(HAND_MAZE, band_mm=73.0))  # the wall end's corner
    assert (14, 7) not in HAND.restricted


@pytest.mark.parametrize(
    ("geometry", "cells_in", "cells_out"),
    [
        # the wall one cell shorter: its band starts one column earlier
        (replace(HAND_MAZE, wall_left_mm=1283.3333333333333), [(14, 7), (14, 8)], []),
        # the wall a row higher: the band moves up with it
        (replace(HAND_MAZE, wall_y_mm=1012.5), [(16, 8), (16, 9)], [(16, 7)]),
        # the block a column wider: the band right of it moves right
        (replace(HAND_MAZE, block_right_mm=825.0), [(9, 11), (8, 9)], [(10, 11)]),
    ],
)
def test_the_band_follows_the_walls(geometry, cells_in, cells_out):
    got = maze_ch4(geometry)
    for c in cells_in:
        assert c in got.restricted, c
    for c in cells_out:
        assert c not in got.restricted, c


def test_start_moves_the_insect_only():
    g = MazeGeometry(start_x_mm=1512.5, start_y_mm=1293.75)
    got = maze_ch4(g)
    assert got.insect_start == (1512.5, 1293.75, 180.0)
    assert replace(got, insect_start=SHIPPED.insect_start) == SHIPPED


def test_cell_centre():
    assert cell_centre((12, 12)) == pytest.approx(HAND.insect_start[:2])
    assert cell_centre((0, 0)) == pytest.approx((2200 / 48, 1800 / 32))


@pytest.mark.parametrize(
    ("geometry", "message"),
    [
        (MazeGeometry(band_mm=140.0), "maze.band_mm = 140 restricts goal cells [(22, 1)"),
        (
            replace(HAND_MAZE, block_right_mm=1400.0),
            "maze.block_right_mm must lie between 0 and maze.wall_left_mm = 1375.0",
        ),
        (
            MazeGeometry(start_y_mm=843.75),
            "the insect's start must lie in area 1: above the maze wall and right of the block",
        ),
        (
            replace(HAND_MAZE, start_y_mm=1750.0),
            "the insect's start (1145.83, 1750) mm lies in cell (12, 15), a restricted cell",
        ),
        (MazeGeometry(band_mm=-1.0), "maze.band_mm must be positive, got -1.0"),
        (MazeGeometry(wall_y_mm=float("nan")), "maze.wall_y_mm must be a finite number, got nan"),
    ],
)
def test_refused_with_the_reason(geometry, message):
    assert any(message in p for p in maze_problems(geometry)), maze_problems(geometry)
    with pytest.raises(MazeError, match=re.escape(message)):
        maze_ch4(geometry)


def test_every_problem_at_once():
    p = maze_problems(MazeGeometry(band_mm=140.0, start_y_mm=1750.0))
    assert len(p) >= 2


def test_goal_cells_are_the_shipped_goal():
    assert SHIPPED.goal == GOAL_CELLS


def test_the_defaults_are_the_shipped_calibrations_point():
    # #24: MazeGeometry's defaults are the point estimate of the shipped posterior (`briq
    # calibrate report`'s point column), rounded to three significant digits
    # (benchmarks/apply_calibration.py writes them).
    import json
    from importlib import resources

    from briq.calibration import shipped_value

    doc = resources.files("briq.data").joinpath("calibration_posterior.json").read_text("utf-8")
    point = json.loads(doc)["point"]
    for f in fields(MazeGeometry):
        assert getattr(MazeGeometry(), f.name) == shipped_value(point["maze." + f.name]), f.name


def test_chapter_5s_test_bed_is_the_maze_with_a_second_robot_right_of_the_block():
    shipped = briq.load_arena("arena_ch5")
    assert maze_ch5() == shipped  # field by field, at the defaults
    # the second robot follows the block (a calibration's draw moves it), clear of it
    for right in (733.3333333333334, 752.0, 916.0):
        bed = maze_ch5(replace(HAND_MAZE, block_right_mm=right))
        ((x, y, _),) = bed.other_robot_starts
        assert (x, y) == (right + 98.0, 1650.0)
        assert x - right > 37.0  # the e-puck's radius
        assert bed.walls == maze_ch4(replace(HAND_MAZE, block_right_mm=right)).walls
