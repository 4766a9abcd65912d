"""The shipped arenas keep the rules their files claim (SPEC.md §3, issue #12).

maze_ch4: Algorithm 1 never flips areas on it, a restricted band one cell wide
lies beside every wall, every free cell can be reached from the start, and the
straight ways to the sub-goals keep clear of the restricted cells.
"""

from __future__ import annotations

import math

import pytest

import briq
from briq import sim
from briq.geometry.segments import point_segment_distance, segments_cross

MAZE = briq.load_arena("maze_ch4")
OPEN = briq.load_arena("open_ch3")


def _cells(arena):
    nx, ny = arena.grid
    return [(i, j) for i in range(nx) for j in range(ny)]


def _rect(cell, arena):
    cw, ch = arena.cell_size_mm()
    i, j = cell
    return i * cw, j * ch, (i + 1) * cw, (j + 1) * ch


def _touches(cell, wall, arena) -> bool:
    """A cell touches an axis-aligned wall along a stretch of its edge (not at a corner)."""
    x0, y0, x1, y1 = _rect(cell, arena)
    wx0, wy0, wx1, wy1 = wall
    eps = 1e-6
    if wy0 == wy1:  # horizontal
        overlap = min(x1, max(wx0, wx1)) - max(x0, min(wx0, wx1))
        return y0 - eps <= wy0 <= y1 + eps and overlap > eps
    overlap = min(y1, max(wy0, wy1)) - max(y0, min(wy0, wy1))
    return x0 - eps <= wx0 <= x1 + eps and overlap > eps


def _free(arena):
    return {c for c in _cells(arena) if c not in arena.restricted and c not in arena.goal}


def _reachable(arena) -> set[tuple[int, int]]:
    """Cells the insect can walk to from its start without crossing a wall (4-neighbours)."""
    cw, ch = arena.cell_size_mm()
    start = briq.location_cell(*arena.insect_start[:2], arena)
    seen, todo = {start}, [start]
    walls = sim.interior_walls(arena)
    nx, ny = arena.grid
    while todo:
        i, j = todo.pop()
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            k = (i + di, j + dj)
            if not (0 <= k[0] < nx and 0 <= k[1] < ny) or k in seen:
                continue
            a = ((i + 0.5) * cw, (j + 0.5) * ch)
            b = ((k[0] + 0.5) * cw, (k[1] + 0.5) * ch)
            if any(segments_cross(*a, *b, w) for w in walls):
                continue
            seen.add(k)
            if k not in arena.restricted:  # a restricted cell ends the episode: no way on
                todo.append(k)
    return seen


def test_algorithm_1_never_flips_on_the_maze():
    # An insect standing in any free cell it can reach settles in one area: applying
    # Algorithm 1 again and again reaches a fixed point and never cycles (the old
    # reconstruction flipped 1 -> 2 -> 1 -> ... in the top corridor left of x = 8).
    reach = _reachable(MAZE)
    for cell in _free(MAZE) & reach:
        for area in MAZE.areas():
            seen = [area]
            for _ in range(len(MAZE.areas()) + 1):
                seen.append(briq.next_area(seen[-1], cell, MAZE))
            assert seen[-1] == seen[-2], (cell, seen)


def test_the_way_from_area_1_into_area_2_crosses_x_8_at_rows_up_to_9():
    reach = _reachable(MAZE) - MAZE.restricted
    assert {c for c in reach if c[0] < 8} and all(c[1] <= 9 for c in reach if c[0] < 8)


@pytest.mark.parametrize("arena", [MAZE, OPEN], ids=lambda a: a.name)
def test_the_restricted_band_is_one_cell_wide_beside_every_wall(arena):
    if arena is OPEN:
        assert arena.restricted == frozenset()  # chapter 3 defines none (issue #12)
        return
    for wall in arena.walls:
        assert wall[0] == wall[2] or wall[1] == wall[3]  # axis-aligned: _touches needs it
    touching = {c for c in _cells(arena) for w in arena.walls if _touches(c, w, arena)}
    reach = _reachable(arena)
    assert touching & reach <= arena.restricted
    # Every reachable restricted cell touches a wall: the band is one cell wide.
    assert (arena.restricted & reach) <= touching


def test_every_free_cell_of_the_maze_can_be_reached():
    reach = _reachable(MAZE)
    _cw, _ch = MAZE.cell_size_mm()
    block = {c for c in _cells(MAZE) if c[0] <= 7 and c[1] >= 10}  # walled off
    assert _free(MAZE) <= reach
    assert not (reach & block) and block <= MAZE.restricted
    assert MAZE.goal <= reach


def _clearance(a, b, arena) -> float:
    """The least distance from the segment a-b to a reachable restricted cell's rectangle."""
    reach = _reachable(arena)
    out = math.inf
    for c in arena.restricted & reach:
        x0, y0, x1, y1 = _rect(c, arena)
        edges = ((x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0))
        for e in edges:
            d = min(
                point_segment_distance(*a, e),
                point_segment_distance(*b, e),
                point_segment_distance(e[0], e[1], (*a, *b)),
                point_segment_distance(e[2], e[3], (*a, *b)),
            )
            out = min(out, d)
    return out


def test_the_straight_ways_to_the_sub_goals_keep_clear_of_the_restricted_cells():
    start = MAZE.insect_start[:2]
    sg1, sg2 = briq.subgoal(1, MAZE), briq.subgoal(2, MAZE)
    assert _clearance(start, sg1, MAZE) >= 100.0
    # Area 2 begins where the way to sub-goal 1 crosses x = 8 (x = 733 mm).
    k = (start[0] - 2200 / 3) / (start[0] - sg1[0])
    entry = (2200 / 3, start[1] + k * (sg1[1] - start[1]))
    assert entry[1] < 1125.0  # row <= 9
    assert _clearance(entry, sg2, MAZE) >= 100.0
    for area in MAZE.areas():
        cell = briq.location_cell(*briq.subgoal(area, MAZE), MAZE)
        assert cell not in MAZE.restricted


CH5 = briq.load_arena("arena_ch5")


def test_arena_ch5_is_the_test_bed_maze_with_a_second_robot():
    # Our reading of Fig. 5.5 (issue #13): the maze the checks above hold for, so they
    # hold for arena_ch5 too; only the name, the description and robot 2 differ.
    same = ("size_mm", "grid", "walls", "restricted", "goal", "subgoals", "transitions")
    for name in (*same, "start_area", "insect_start", "robot_start"):
        assert getattr(CH5, name) == getattr(MAZE, name), name
    assert len(CH5.robot_starts) == 2 and MAZE.robot_starts == (MAZE.robot_start,)
    assert CH5.areas() == (1, 2, 3)  # three fields, sub-goals #2, #3, #4


def test_arena_ch5_robots_start_clear_of_walls_the_insect_and_each_other():
    params = sim.SimParams()
    r = params.robot.radius_mm
    x0, y0, x1, y1 = sim.robot_bounds(CH5, params.robot)
    starts = CH5.robot_starts
    for x, y, _ in starts:
        assert x0 <= x <= x1 and y0 <= y <= y1
        assert min(point_segment_distance(x, y, w) for w in CH5.walls) >= r
        assert math.dist((x, y), CH5.insect_start[:2]) >= sim.contact_mm(params) + 100.0
    assert math.dist(starts[0][:2], starts[1][:2]) >= 2 * r + 100.0
