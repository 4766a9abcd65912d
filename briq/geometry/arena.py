"""Arenas as data: platform, grid, walls, restricted cells, goal, areas and sub-goals.

An arena is a frozen :class:`Arena` spec. The chapter-4 logic reads it:
:func:`location_cell` (the 24 × 16 grid of Fig. 4.1), :func:`next_area`
(Algorithm 1, driven by the arena's transition rules), :func:`subgoal` (the
guiding point of an area), :func:`is_restricted`, :func:`in_goal`.

Coordinates: mm, origin at the platform's bottom-left corner, x to the right, y up.
Cells: ``ix = floor(x / cell_width)`` (0 = left), ``iy = floor(y / cell_height)``
(0 = bottom); a point on the right or top edge belongs to the last cell.

File form (TOML or JSON; ``briq/data/arenas/maze_ch4.toml`` is the example)::

    name = "..."; size_mm = [2200, 1800]; grid = [24, 16]; start_area = 1
    walls = [[x0, y0, x1, y1], ...]                 # segments, mm
    restricted = [{x = [0, 23], y = [0, 0]}, ...]   # inclusive cell ranges
    goal = [{x = [19, 22], y = [1, 4]}]
    subgoals = [{area = 1, x = 320.0, y = 956.0}, ...]   # mm
    transitions = [{from = 1, to = 2, axis = "x", op = "<", value = 8}, ...]  # Algorithm 1
    insect_start = [x, y, heading_deg]; robot_start = [x, y, heading_deg]
    other_robot_starts = [[x, y, heading_deg], ...]   # optional: robots 2, 3, ... (chapter 5)

Transitions are tried in file order for the current area; the first whose
``cell[axis] op value`` holds gives the new area; none holding keeps the area.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from briq.arguments import cell as cell_arg
from briq.arguments import instance, integer, real
from briq.codec import is_finite_number, show
from briq.data import Kind, load

SHIPPED_ARENAS = ("maze_ch4", "open_ch3", "arena_ch5")

MAX_GRID = 1000
"""Most cells along each side of an arena's grid (the thesis uses 24 x 16)."""

MAX_SIZE_MM = 1e6
"""Largest platform side in mm (a kilometre; the thesis' platform is 2.2 m x 1.8 m)."""


class ArenaError(ValueError):
    """An arena spec or file is not valid, or a point is outside the platform."""


@dataclass(frozen=True, slots=True)
class Transition:
    """Algorithm 1 as data: in ``from_area``, if ``cell[axis] op value`` then go to ``to_area``."""

    from_area: int
    to_area: int
    axis: str  # "x" or "y"
    op: str  # "<" or ">"
    value: int

    def holds(self, cell: tuple[int, int]) -> bool:
        c = cell[0] if self.axis == "x" else cell[1]
        return c < self.value if self.op == "<" else c > self.value


@dataclass(frozen=True, slots=True)
class Arena:
    """A platform and the chapter-4 logic's data (see the module docstring)."""

    name: str
    size_mm: tuple[float, float]
    grid: tuple[int, int]
    walls: tuple[tuple[float, float, float, float], ...]
    restricted: frozenset[tuple[int, int]]
    goal: frozenset[tuple[int, int]]
    subgoals: tuple[tuple[int, float, float], ...]  # (area, x_mm, y_mm)
    transitions: tuple[Transition, ...]
    start_area: int
    insect_start: tuple[float, float, float]
    robot_start: tuple[float, float, float]
    description: str = ""
    other_robot_starts: tuple[tuple[float, float, float], ...] = ()

    @property
    def robot_starts(self) -> tuple[tuple[float, float, float], ...]:
        """Every robot's start pose: ``robot_start`` first, then ``other_robot_starts``."""
        return (self.robot_start, *self.other_robot_starts)

    def cell_size_mm(self) -> tuple[float, float]:
        """Width and height of one grid cell."""
        return self.size_mm[0] / self.grid[0], self.size_mm[1] / self.grid[1]

    def areas(self) -> tuple[int, ...]:
        return tuple(a for a, _, _ in self.subgoals)


def location_cell(x: float, y: float, arena: Arena) -> tuple[int, int]:
    """The grid cell (ix, iy) of a point; outside the platform is an :class:`ArenaError`.

    >>> from briq.geometry.arena import load_arena
    >>> location_cell(0.0, 0.0, load_arena("maze_ch4")), location_cell(2200.0, 1800.0, load_arena("maze_ch4"))
    ((0, 0), (23, 15))
    """
    if type(x) is not float or type(y) is not float or type(arena) is not Arena:
        real("x", x, ArenaError, finite=False)  # (the simulator's floats skip the calls)
        real("y", y, ArenaError, finite=False)
        instance("arena", arena, Arena, ArenaError)
    w, h = arena.size_mm
    if not (0.0 <= x <= w and 0.0 <= y <= h):  # NaN fails these comparisons too
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ArenaError(f"position must be finite, got ({x!r}, {y!r})")
        raise ArenaError(
            f"position ({x!r}, {y!r}) is outside the platform [0, {w!r}] x [0, {h!r}] mm of arena {arena.name!r}"
        )
    nx, ny = arena.grid
    return min(int(x * nx / w), nx - 1), min(int(y * ny / h), ny - 1)


def next_area(area: int, cell: tuple[int, int], arena: Arena) -> int:
    """Algorithm 1: the area after the insect is seen in ``cell`` (arena transitions, in order)."""
    if not (
        type(area) is int
        and type(arena) is Arena
        and type(cell) is tuple
        and len(cell) == 2
        and type(cell[0]) is int
        and type(cell[1]) is int
    ):
        integer("area", area, ArenaError)
        cell = _checked(cell, arena)
    ix, iy = cell
    for t in arena.transitions:  # Transition.holds, inlined: this runs once per step
        if t.from_area == area:
            c = ix if t.axis == "x" else iy
            if (c < t.value) if t.op == "<" else (c > t.value):
                return t.to_area
    return area


def subgoal(area: int, arena: Arena) -> tuple[float, float]:
    """The guiding point (sub-goal) of an area, mm."""
    if type(area) is not int or type(arena) is not Arena:
        integer("area", area, ArenaError)
        instance("arena", arena, Arena, ArenaError)
    for a, x, y in arena.subgoals:
        if a == area:
            return x, y
    raise ArenaError(
        f"arena {arena.name!r} has no sub-goal for area {area!r} (areas: {arena.areas()})"
    )


def _cell_of(cell: tuple[int, int], arena: Arena) -> tuple[int, int]:
    """``cell`` as a tuple of two ints, checked with ``arena`` (:func:`_checked`); what the
    simulator passes (a tuple of ints, an Arena) goes through at once (a per-step call)."""
    if (
        type(arena) is Arena
        and type(cell) is tuple
        and len(cell) == 2
        and type(cell[0]) is int
        and type(cell[1]) is int
    ):
        return cell
    return _checked(cell, arena)


def is_restricted(cell: tuple[int, int], arena: Arena) -> bool:
    """A cell next to a wall: reaching it ends the episode as a failure."""
    return _cell_of(cell, arena) in arena.restricted


def in_goal(cell: tuple[int, int], arena: Arena) -> bool:
    """A cell of the goal area: reaching it ends the episode as a success."""
    return _cell_of(cell, arena) in arena.goal


def _checked(cell: Any, arena: Any) -> tuple[int, int]:
    """The cell as :func:`briq.arguments.cell` reads it (a list, numpy integers), once
    ``arena`` is an Arena; else an ArenaError naming the argument. (:func:`in_goal`,
    :func:`is_restricted` and :func:`next_area` run once per step: they call this only
    when ``cell`` is not a tuple of two ints, as :func:`location_cell` gives.)"""
    instance("arena", arena, Arena, ArenaError)
    return cell_arg("cell", cell, ArenaError)


# ----------------------------------------------------------------------------- validation


def validate_arena(a: Arena) -> list[str]:
    """Every problem of an arena spec."""
    instance("a", a, Arena, ArenaError)
    p: list[str] = []
    w, h = a.size_mm
    if not (0 < w <= MAX_SIZE_MM and 0 < h <= MAX_SIZE_MM):
        p.append(f"size_mm must be two numbers in (0, {MAX_SIZE_MM:g}] mm, got {a.size_mm!r}")
        return p
    nx, ny = a.grid
    if not (1 <= nx <= MAX_GRID and 1 <= ny <= MAX_GRID):
        p.append(f"grid must be two integers in [1, {MAX_GRID}], got {show(list(a.grid))}")
        return p
    for name, cells in (("restricted", a.restricted), ("goal", a.goal)):
        bad = sorted(c for c in cells if not (0 <= c[0] < nx and 0 <= c[1] < ny))
        if bad:
            p.append(f"{name}: cell {bad[0]!r} is outside the {nx} x {ny} grid")
    if not a.goal:
        p.append("goal: no cells")
    both = sorted(a.goal & a.restricted)
    if both:
        p.append(f"cell {both[0]!r} is both restricted and goal")
    areas = [s[0] for s in a.subgoals]
    if len(set(areas)) != len(areas):
        p.append(f"subgoals: an area appears twice in {areas!r}")
    for area, x, y in a.subgoals:
        if not (0 <= x <= w and 0 <= y <= h):
            p.append(
                f"subgoals: the sub-goal of area {area} ({x!r}, {y!r}) is outside the platform"
            )
    if a.start_area not in areas:
        p.append(f"start_area {a.start_area!r} has no sub-goal")
    for i, t in enumerate(a.transitions):
        if t.axis not in ("x", "y") or t.op not in ("<", ">"):
            p.append(
                f"transitions[{i}]: axis must be x or y and op < or >, got {t.axis!r} {t.op!r}"
            )
        for end in (t.from_area, t.to_area):
            if end not in areas:
                p.append(f"transitions[{i}]: area {end!r} has no sub-goal")
    for i, seg in enumerate(a.walls):
        if len(seg) != 4 or not all(math.isfinite(v) for v in seg):
            p.append(f"walls[{i}]: expected [x0, y0, x1, y1], got {seg!r}")
    poses = [("insect_start", a.insect_start), ("robot_start", a.robot_start)]
    poses += [(f"other_robot_starts[{i}]", q) for i, q in enumerate(a.other_robot_starts)]
    for name, pose in poses:
        x, y, hd = pose
        if not (0 <= x <= w and 0 <= y <= h and math.isfinite(hd)):
            p.append(f"{name}: {pose!r} is outside the platform or has a non-finite heading")
    if not p:
        cell = location_cell(a.insect_start[0], a.insect_start[1], a)
        if cell in a.restricted or cell in a.goal:
            p.append(f"insect_start is in cell {cell!r}, which is restricted or goal")
    return p


# ----------------------------------------------------------------------------- loading


def _cells(where: str, raw: Any, problems: list[str]) -> frozenset[tuple[int, int]]:
    """The cells of ``[{x = [i0, i1], y = [j0, j1]}, ...]``; a range wider than
    :data:`MAX_GRID` is refused before its cells are listed."""
    out: set[tuple[int, int]] = set()
    if not isinstance(raw, list):
        problems.append(
            f"{where}: expected a list of {{x = [i0, i1], y = [j0, j1]}} ranges, got {show(raw)}"
        )
        return frozenset()
    for k, r in enumerate(raw):
        try:
            (x0, x1), (y0, y1) = r["x"], r["y"]
            if not all(type(v) is int for v in (x0, x1, y0, y1)):
                raise TypeError
            if x1 - x0 >= MAX_GRID or y1 - y0 >= MAX_GRID:  # (len() of a huge range overflows)
                problems.append(
                    f"{where}[{k}]: a range wider than the largest grid ({MAX_GRID}): {show(r)}"
                )
                continue
            rx, ry = range(x0, x1 + 1), range(y0, y1 + 1)
        except (KeyError, TypeError, ValueError):
            problems.append(
                f"{where}[{k}]: expected {{x = [i0, i1], y = [j0, j1]}} integers, got {show(r)}"
            )
            continue
        out.update((i, j) for i in rx for j in ry)
    return frozenset(out)


def _list(key: str, d: Mapping[str, Any], problems: list[str]) -> list[Any]:
    v = d.get(key, [])
    if not isinstance(v, list):
        problems.append(f"{key}: expected a list, got {show(v)}")
        return []
    return v


def _floats(where: str, raw: Any, n: int, problems: list[str]) -> tuple[float, ...]:
    if not isinstance(raw, list) or len(raw) != n or not all(is_finite_number(v) for v in raw):
        problems.append(f"{where}: expected {n} finite numbers, got {show(raw)}")
        return tuple([math.nan] * n)
    return tuple(float(v) for v in raw)


_ARENA_KEYS = {
    "name",
    "description",
    "size_mm",
    "grid",
    "walls",
    "restricted",
    "goal",
    "subgoals",
    "transitions",
    "start_area",
    "insect_start",
    "robot_start",
    "other_robot_starts",
    "reconstruction",
}


def arena_from_dict(d: Mapping[str, Any], source: str = "") -> Arena:
    """Build and validate an arena from its dict form; every problem reported at once."""
    problems: list[str] = []
    if not isinstance(d, Mapping):
        raise ArenaError(f"{source}: expected a table/object at the top")
    for k in d:
        if k not in _ARENA_KEYS:
            problems.append(f"unknown field {k!r}")
    for k in (
        "name",
        "size_mm",
        "grid",
        "goal",
        "subgoals",
        "start_area",
        "insect_start",
        "robot_start",
    ):
        if k not in d:
            problems.append(f"missing field {k!r}")
    if problems:
        raise ArenaError(f"{source}: " + "; ".join(problems))
    size = _floats("size_mm", d["size_mm"], 2, problems)
    grid_raw = d["grid"]
    grid = (0, 0)
    if (
        isinstance(grid_raw, list)
        and len(grid_raw) == 2
        and all(isinstance(v, int) for v in grid_raw)
    ):
        grid = (int(grid_raw[0]), int(grid_raw[1]))
    else:
        problems.append(f"grid: expected two integers, got {show(grid_raw)}")
    walls = tuple(
        _floats(f"walls[{i}]", w, 4, problems) for i, w in enumerate(_list("walls", d, problems))
    )
    subgoals = []
    for i, s in enumerate(_list("subgoals", d, problems)):
        try:
            if type(s["area"]) is not int or not (
                is_finite_number(s["x"]) and is_finite_number(s["y"])
            ):
                raise TypeError
            subgoals.append((s["area"], float(s["x"]), float(s["y"])))
        except (KeyError, TypeError, ValueError):
            problems.append(f"subgoals[{i}]: expected {{area = n, x = mm, y = mm}}, got {show(s)}")
    transitions = []
    for i, t in enumerate(_list("transitions", d, problems)):
        try:
            if not all(type(t[k]) is int for k in ("from", "to", "value")):
                raise TypeError
            transitions.append(
                Transition(t["from"], t["to"], str(t["axis"]), str(t["op"]), t["value"])
            )
        except (KeyError, TypeError, ValueError):
            problems.append(
                f"transitions[{i}]: expected {{from, to, axis, op, value}}, got {show(t)}"
            )
    arena = Arena(
        name=str(d["name"]),
        size_mm=(size[0], size[1]),
        grid=grid,
        walls=tuple((w[0], w[1], w[2], w[3]) for w in walls),
        restricted=_cells("restricted", d.get("restricted", []), problems),
        goal=_cells("goal", d["goal"], problems),
        subgoals=tuple(subgoals),
        transitions=tuple(transitions),
        start_area=int(d["start_area"]) if isinstance(d["start_area"], int) else -1,
        insect_start=_pose("insect_start", d["insect_start"], problems),
        robot_start=_pose("robot_start", d["robot_start"], problems),
        description=str(d.get("description", "")),
        other_robot_starts=tuple(
            _pose(f"other_robot_starts[{i}]", q, problems)
            for i, q in enumerate(_list("other_robot_starts", d, problems))
        ),
    )
    if not problems:
        problems = validate_arena(arena)
    if problems:
        raise ArenaError(f"{source or arena.name}: " + "; ".join(problems))
    return arena


def _pose(where: str, raw: Any, problems: list[str]) -> tuple[float, float, float]:
    v = _floats(where, raw, 3, problems)
    return v[0], v[1], v[2]


def _arena_error(source: str, problem: str) -> ArenaError:
    return ArenaError(f"{source}: {problem}")


ARENAS: Kind[Arena] = Kind(
    "arena", "briq.data.arenas", SHIPPED_ARENAS, (".toml", ".json"), arena_from_dict, _arena_error
)
"""Arenas as shipped-or-file data (:func:`briq.data.load`)."""


def load_arena(name_or_path: str | Path) -> Arena:
    """A shipped arena by name (:data:`SHIPPED_ARENAS`) or a ``.toml``/``.json`` file."""
    return load(ARENAS, name_or_path)
