"""Chapter 4's maze (Fig. 4.1) built from a few numbers, so a calibration can vary it (#24).

``briq/data/arenas/maze_ch4.toml`` is our reading of Fig. 4.1 (the picture prints no
coordinate). :func:`maze_ch4` builds that arena from a :class:`MazeGeometry`, and at
the defaults gives exactly the shipped arena (tests/unit/test_maze_geometry.py):

- the maze wall runs from the platform's right edge to ``wall_left_mm`` at height
  ``wall_y_mm`` (our reading: its right end stays on the edge, or a second way into
  the goal area would open);
- a walled-off block fills the top-left corner, right side at ``block_right_mm``,
  lower side at ``block_bottom_mm`` (SPEC.md §3: the way from area 1 into area 2
  crosses x = 8 at rows <= 9);
- restricted cells: every cell whose centre lies within ``band_mm`` of a wall or of
  the platform's edge ("restricted states shaded red near the wall", thesis
  lines 1539-1541), and every cell inside the block. At 60 mm this is the shipped
  band one cell wide: a cell that touches a wall along a side (centre 45.8 or
  56.25 mm from it) is in, one that touches it only at a corner (72.5 mm) is out;
- the insect starts at ``(start_x_mm, start_y_mm)`` facing left; the robot's start,
  the goal cells, the sub-goals and Algorithm 1's thresholds are the shipped ones
  (text, not picture: the thresholds; ours: the rest).

:func:`maze_ch5` is chapter 5's test bed on the same geometry (``arena_ch5``: a second
robot). :func:`maze_problems` says why a geometry cannot make a maze (the start in a
restricted cell, the band over the goal or a sub-goal, the block meeting the wall,
…), every problem at once. Pure: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from briq.geometry.arena import Arena, Transition, validate_arena
from briq.geometry.segments import point_segment_distance

SIZE_MM = (2200.0, 1800.0)
GRID = (24, 16)
GOAL_CELLS = frozenset((x, y) for x in range(19, 23) for y in range(1, 5))
SUBGOALS = (
    (1, 595.8333333333334, 618.75),  # centre of cell (6, 5)
    (2, 1604.1666666666667, 506.25),  # centre of cell (17, 4)
    (3, 1925.0, 337.5),  # centre of the goal area
)
TRANSITIONS = (  # Algorithm 1, in order (thesis lines 1571-1615)
    Transition(1, 2, "x", "<", 8),
    Transition(2, 3, "x", ">", 15),
    Transition(2, 1, "y", ">", 9),
    Transition(3, 2, "x", "<", 14),
)
ROBOT_START = (1450.0, 1650.0, 180.0)
CH5_ROBOT_2_RIGHT_OF_BLOCK_MM = 98.0
"""Chapter 5's second robot starts this far right of the block, at the first robot's
height, facing right (our reading of Fig. 5.5: ``arena_ch5.toml``)."""
CH5_DESCRIPTION = (
    "Chapter 5 platform (Fig. 5.5, reconstructed): the chapter-4 maze, 2200 x 1800 mm, "
    "24 x 16 cells, two robots"
)
DESCRIPTION = (
    "Chapter 4 maze (Fig. 4.1, reconstructed): 2200 x 1800 mm, 24 x 16 cells, "
    "a wall and a walled-off block"
)


class MazeError(ValueError):
    """A maze geometry that cannot make a maze; says which values and why."""


@dataclass(frozen=True, slots=True)
class MazeGeometry:
    """The numbers of Fig. 4.1 our reading leaves free (mm; defaults: the shipped maze)."""

    wall_left_mm: float = 1320.0  # the maze wall's left end (it runs to the right edge)
    wall_y_mm: float = 851.0  # its height
    block_right_mm: float = 752.0  # the block's right side
    block_bottom_mm: float = 1050.0  # the block's lower side
    band_mm: float = 70.3  # a cell whose centre is this near a wall is restricted
    start_x_mm: float = 1730.0  # the insect's start (facing left)
    start_y_mm: float = 1370.0


GEOMETRY_KEYS = tuple(f.name for f in fields(MazeGeometry))
"""The names a calibration may vary, as ``maze.<name>``."""


WALL_KINDS = ("edge", "edge", "edge", "edge", "maze wall", "block", "block")
"""What each of :func:`maze_walls`' walls is, in its order."""


def maze_walls(g: MazeGeometry) -> tuple[tuple[float, float, float, float], ...]:
    """The platform's four edges, the maze wall and the block's two sides, in the shipped order."""
    w, h = SIZE_MM
    return (
        (0.0, 0.0, w, 0.0),
        (w, 0.0, w, h),
        (w, h, 0.0, h),
        (0.0, h, 0.0, 0.0),
        (g.wall_left_mm, g.wall_y_mm, w, g.wall_y_mm),
        (0.0, g.block_bottom_mm, g.block_right_mm, g.block_bottom_mm),
        (g.block_right_mm, g.block_bottom_mm, g.block_right_mm, h),
    )


def cell_centre(cell: tuple[int, int]) -> tuple[float, float]:
    """The centre of grid cell (ix, iy) of the maze, mm."""
    cw, ch = SIZE_MM[0] / GRID[0], SIZE_MM[1] / GRID[1]
    return (cell[0] + 0.5) * cw, (cell[1] + 0.5) * ch


def restricted_cells(g: MazeGeometry) -> frozenset[tuple[int, int]]:
    """Cells whose centre is within ``band_mm`` of a wall or edge, and cells inside the block."""
    walls = maze_walls(g)
    out = set()
    for ix in range(GRID[0]):
        for iy in range(GRID[1]):
            cx, cy = cell_centre((ix, iy))
            inside = cx < g.block_right_mm and cy > g.block_bottom_mm
            if inside or min(point_segment_distance(cx, cy, s) for s in walls) < g.band_mm:
                out.add((ix, iy))
    return frozenset(out)


def maze_problems(g: MazeGeometry) -> list[str]:
    """Why ``g`` cannot make chapter 4's maze (empty when it can), every reason at once."""
    p = []
    w, h = SIZE_MM
    for f in fields(MazeGeometry):
        v = getattr(g, f.name)
        if not (isinstance(v, float) and math.isfinite(v)):
            p.append(f"maze.{f.name} must be a finite number, got {v!r}")
    if p:
        return p
    if not 0.0 < g.wall_left_mm < w:
        p.append(
            f"maze.wall_left_mm must lie inside the platform (0, {w:g}), got {g.wall_left_mm!r}"
        )
    if not 0.0 < g.wall_y_mm < h:
        p.append(f"maze.wall_y_mm must lie inside the platform (0, {h:g}), got {g.wall_y_mm!r}")
    if not 0.0 < g.block_right_mm < g.wall_left_mm:
        p.append(
            f"maze.block_right_mm must lie between 0 and maze.wall_left_mm = "
            f"{g.wall_left_mm!r} (the block may not meet the wall), got {g.block_right_mm!r}"
        )
    if not 0.0 < g.block_bottom_mm < h:
        p.append(
            f"maze.block_bottom_mm must lie inside the platform (0, {h:g}), got {g.block_bottom_mm!r}"
        )
    if g.band_mm <= 0.0:
        p.append(f"maze.band_mm must be positive, got {g.band_mm!r}")
    if not (0.0 < g.start_x_mm < w and 0.0 < g.start_y_mm < h):
        p.append(
            f"maze.start_x_mm, maze.start_y_mm must lie on the platform, got "
            f"({g.start_x_mm!r}, {g.start_y_mm!r})"
        )
    if p:
        return p
    restricted = restricted_cells(g)
    cw, ch = w / GRID[0], h / GRID[1]
    start = (int(g.start_x_mm // cw), int(g.start_y_mm // ch))
    if start in restricted or start in GOAL_CELLS:
        p.append(
            f"the insect's start ({g.start_x_mm:g}, {g.start_y_mm:g}) mm lies in cell {start}, "
            f"a {'restricted' if start in restricted else 'goal'} cell (maze.band_mm = {g.band_mm:g})"
        )
    if g.start_y_mm <= g.wall_y_mm or g.start_x_mm <= g.block_right_mm:
        p.append(
            "the insect's start must lie in area 1: above the maze wall and right of the block"
        )
    hit = sorted(GOAL_CELLS & restricted)
    if hit:
        p.append(f"maze.band_mm = {g.band_mm:g} restricts goal cells {hit}")
    for area, x, y in SUBGOALS[:2]:
        cell = (int(x // cw), int(y // ch))
        if cell in restricted:
            p.append(f"sub-goal {area}'s cell {cell} is restricted (maze.band_mm = {g.band_mm:g})")
    return p


def maze_ch4(g: MazeGeometry | None = None, name: str = "maze_ch4") -> Arena:
    """Chapter 4's maze from ``g`` (default: the shipped ``maze_ch4``, equal field by field).

    Raises:
        MazeError: :func:`maze_problems` or the arena's own checks found a problem.
    """
    g = MazeGeometry() if g is None else g
    p = maze_problems(g)
    if p:
        raise MazeError("; ".join(p))
    arena = Arena(
        name=name,
        size_mm=SIZE_MM,
        grid=GRID,
        walls=maze_walls(g),
        restricted=restricted_cells(g),
        goal=GOAL_CELLS,
        subgoals=SUBGOALS,
        transitions=TRANSITIONS,
        start_area=1,
        insect_start=(g.start_x_mm, g.start_y_mm, 180.0),
        robot_start=ROBOT_START,
        description=DESCRIPTION,
    )
    p = validate_arena(arena)
    if p:
        raise MazeError("; ".join(p))
    return arena


def maze_ch5(g: MazeGeometry | None = None) -> Arena:
    """Chapter 5's test bed from ``g``: :func:`maze_ch4` with a second robot
    :data:`CH5_ROBOT_2_RIGHT_OF_BLOCK_MM` right of the block (default: the shipped
    ``arena_ch5``, equal field by field).

    Raises:
        MazeError: as :func:`maze_ch4`, or the second robot's start is not clear of the
            walls (:func:`briq.geometry.arena.validate_arena`).
    """
    g = MazeGeometry() if g is None else g
    other = ((g.block_right_mm + CH5_ROBOT_2_RIGHT_OF_BLOCK_MM, ROBOT_START[1], 0.0),)
    arena = replace(maze_ch4(g, "arena_ch5"), description=CH5_DESCRIPTION, other_robot_starts=other)
    p = validate_arena(arena)
    if p:
        raise MazeError("; ".join(p))
    return arena
