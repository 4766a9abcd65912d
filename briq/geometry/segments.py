"""Segments and walls: crossing tests, clearances, and the shortest way around walls.

A wall is a segment ``(x0, y0, x1, y1)`` in mm. The simulator uses these for three
rules of the test bed (SPEC.md §6, docs/simulator.md): nothing walks or drives
through a wall, odor does not pass through one, and the robot plans its way
around the walls to its action point (:func:`shortest_way`).

The walls never move, so what depends on them alone is computed once per tuple of
walls (:func:`wall_grid`): a grid that says, for each of its cells, how near each
wall can be. A segment that stays farther from a wall than that cannot touch it,
so the tests below (:func:`crosses_any`, :func:`first_crossed`, :func:`clear_of`,
:func:`far_from`) test only the walls that can matter where the segment is, one by
one, as before. The grid only skips tests whose answer it already knows (its
bounds are lower bounds, less a margin far above rounding), so every answer is
the one the wall-by-wall test gives.

>>> segments_cross(0.0, 0.0, 2.0, 2.0, (0.0, 2.0, 2.0, 0.0))
True
>>> point_segment_distance(1.0, 1.0, (0.0, 0.0, 2.0, 0.0))
1.0
"""

from __future__ import annotations

import functools
import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from briq._memo import IdentityMemo

Wall = tuple[float, float, float, float]

GRID_CELLS = 192
"""The wall grid's cells along its longer side (:func:`wall_grid`), fewer for many walls."""
GRID_BOUNDS = 300_000
"""At most this many bounds (cells × walls) in a wall grid: the cells grow with the walls."""


@dataclass(frozen=True, slots=True, eq=False)
class WallGrid:
    """Lower bounds of the distance to each of some walls, per cell of a grid (mm).

    The grid covers the walls' bounding box, widened by half its larger side on
    every side, in square cells of ``cell_mm``. Cell (i, j) is number
    ``k = j * nx + i``: ``near[k * n : (k + 1) * n]`` bound from below the distance from
    any of its points to each of the n walls (in their order), ``nearest[k]`` to the
    nearest one. Outside the grid
    the distance to each wall's bounding box (``boxes``) is the bound. Every bound is
    less ``margin_mm``, which rounding in these sums and in the callers' cannot reach.
    """

    x0: float
    y0: float
    cell_mm: float
    nx: int
    ny: int
    near: tuple[float, ...]
    nearest: tuple[float, ...]
    boxes: tuple[tuple[float, float, float, float], ...]  # each wall's (x_min, y_min, x_max, y_max)
    margin_mm: float


def _find_wall_grid(walls: tuple[Wall, ...]) -> WallGrid:
    w = np.array(walls, dtype=float).reshape(-1, 4)
    lo = np.minimum(w[:, :2], w[:, 2:]).min(axis=0)
    hi = np.maximum(w[:, :2], w[:, 2:]).max(axis=0)
    side = max(float(hi[0] - lo[0]), float(hi[1] - lo[1]), 1e-3)
    pad = side / 2.0
    per_side = max(16, min(GRID_CELLS, math.isqrt(GRID_BOUNDS // len(walls))))
    cell = (side + 2.0 * pad) / per_side
    x0, y0 = float(lo[0]) - pad, float(lo[1]) - pad
    nx = math.ceil((float(hi[0] - lo[0]) + 2.0 * pad) / cell)
    ny = math.ceil((float(hi[1] - lo[1]) + 2.0 * pad) / cell)
    px, py = np.meshgrid(x0 + (np.arange(nx) + 0.5) * cell, y0 + (np.arange(ny) + 0.5) * cell)
    px, py = px.ravel()[:, None], py.ravel()[:, None]  # (cells, 1), row-major: j * nx + i
    ax, ay, bx, by = w[:, 0], w[:, 1], w[:, 2], w[:, 3]
    vx, vy = bx - ax, by - ay
    n2 = vx * vx + vy * vy
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(n2 > 0.0, ((px - ax) * vx + (py - ay) * vy) / n2, 0.0)
    u = np.clip(u, 0.0, 1.0)
    dist = np.hypot(px - (ax + u * vx), py - (ay + u * vy))  # (cells, walls), from the centres
    # Less half the cell's diagonal (any point of the cell), less the margin.
    margin = 1e-9 * (1.0 + float(np.abs(w).max()) + side)
    bound = np.maximum(dist - cell * math.sqrt(0.5) - margin, 0.0)
    boxes = tuple((min(ax, bx), min(ay, by), max(ax, bx), max(ay, by)) for ax, ay, bx, by in walls)
    near, nearest = tuple(bound.ravel().tolist()), tuple(bound.min(axis=1).tolist())
    return WallGrid(x0, y0, cell, nx, ny, near, nearest, boxes, margin)


class Walls(tuple[Wall, ...]):
    """A tuple of walls that carries its :class:`WallGrid`, computed once when it is made.

    It is a tuple (equal to the plain tuple of the same walls, and usable wherever one
    is); :func:`wall_grid` reads its grid instead of looking it up.

    >>> w = Walls([(0.0, 0.0, 100.0, 0.0)])
    >>> w == ((0.0, 0.0, 100.0, 0.0),), wall_grid(w) is w.grid
    (True, True)
    """

    grid: WallGrid | None

    def __new__(cls, walls: Sequence[Wall] = ()) -> Walls:
        self = super().__new__(cls, walls)
        self.grid = _find_wall_grid(tuple(self)) if self else None
        return self


_wall_grids: IdentityMemo[tuple[Wall, ...], WallGrid] = IdentityMemo(_find_wall_grid)


def wall_grid(walls: Sequence[Wall]) -> WallGrid | None:
    """The :class:`WallGrid` of ``walls``, None for no walls.

    A :class:`Walls` carries its own; a plain tuple's is computed once per tuple
    object (a tuple is immutable); another sequence's afresh at every call.
    """
    if type(walls) is Walls:
        return walls.grid
    if not walls:
        return None
    if type(walls) is tuple:
        return _wall_grids(walls)
    return _find_wall_grid(tuple(walls))


def _cell(grid: WallGrid, x: float, y: float) -> int:
    """The index of the grid's cell that holds (x, y), or -1 outside the grid (or not finite)."""
    i = (x - grid.x0) / grid.cell_mm
    if 0.0 <= i < grid.nx:
        j = (y - grid.y0) / grid.cell_mm
        if 0.0 <= j < grid.ny:
            return int(j) * grid.nx + int(i)
    return -1


def wall_clearances(grid: WallGrid, x: float, y: float) -> tuple[float, ...]:
    """A lower bound of the distance from (x, y) to each of the grid's walls (0 if not finite).

    >>> g = wall_grid(((0.0, 0.0, 100.0, 0.0), (0.0, 50.0, 100.0, 50.0)))
    >>> [0.0 < v < 25.0 for v in wall_clearances(g, 50.0, 25.0)]  # type: ignore[arg-type]
    [True, True]
    """
    k = _cell(grid, x, y)
    n = len(grid.boxes)
    if k >= 0:
        return grid.near[k * n : (k + 1) * n]
    if not (math.isfinite(x) and math.isfinite(y)):
        return (0.0,) * n
    m = grid.margin_mm
    return tuple(
        math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1)) - m
        for x0, y0, x1, y1 in grid.boxes
    )


def wall_clearance(grid: WallGrid, x: float, y: float) -> float:
    """A lower bound of the distance from (x, y) to the nearest of the grid's walls (0 if not finite).

    >>> g = wall_grid(((0.0, 0.0, 100.0, 0.0),))
    >>> 0.0 < wall_clearance(g, 50.0, 40.0) < 40.0, wall_clearance(g, 50.0, 0.0)  # type: ignore[arg-type]
    (True, 0.0)
    """
    k = _cell(grid, x, y)
    return grid.nearest[k] if k >= 0 else min(wall_clearances(grid, x, y))


def segments_cross(ax: float, ay: float, bx: float, by: float, wall: Wall) -> bool:
    """Whether the segment a→b touches ``wall`` (crossing it, or meeting it at a point)."""
    cx, cy, dx, dy = wall
    if (
        max(ax, bx) < min(cx, dx)
        or min(ax, bx) > max(cx, dx)
        or max(ay, by) < min(cy, dy)
        or min(ay, by) > max(cy, dy)
    ):
        return False  # the bounding boxes do not meet
    d1 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d2 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if (d1 > 0 and d2 > 0) or (d1 < 0 and d2 < 0):
        return False
    d3 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d4 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    if (d3 > 0 and d4 > 0) or (d3 < 0 and d4 < 0):
        return False
    if d1 == 0 and d2 == 0:  # collinear: touching only if the projections meet
        return max(min(ax, bx), min(cx, dx)) <= min(max(ax, bx), max(cx, dx)) and max(
            min(ay, by), min(cy, dy)
        ) <= min(max(ay, by), max(cy, dy))
    return True


def first_crossed(ax: float, ay: float, bx: float, by: float, walls: Sequence[Wall]) -> Wall | None:
    """The first of ``walls`` (in their order) that the segment a→b touches, or None.

    Every point of a→b lies within |b − a| / 2 of its midpoint: a wall farther than
    that from the midpoint (:func:`wall_clearances`) is not touched and not tested.
    """
    grid = wall_grid(walls)
    if grid is None:
        return None
    mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
    k = _cell(grid, mx, my)
    half = 0.5 * math.hypot(bx - ax, by - ay)
    if k >= 0 and grid.nearest[k] > half:
        return None
    for w, near in zip(walls, wall_clearances(grid, mx, my), strict=True):
        if near <= half and segments_cross(ax, ay, bx, by, w):
            return w
    return None


def crosses_any(ax: float, ay: float, bx: float, by: float, walls: Sequence[Wall]) -> bool:
    """Whether the segment a→b touches any of ``walls``."""
    return first_crossed(ax, ay, bx, by, walls) is not None


def far_from(px: float, py: float, walls: Sequence[Wall], distance: float) -> bool:
    """Whether every one of ``walls`` is at least ``distance`` from the point p."""
    grid = wall_grid(walls)
    if grid is None:
        return True
    k = _cell(grid, px, py)
    if k >= 0 and grid.nearest[k] >= distance:
        return True
    for w, near in zip(walls, wall_clearances(grid, px, py), strict=True):
        if near < distance and point_segment_distance(px, py, w) < distance:
            return False
    return True


def point_segment_distance(px: float, py: float, wall: Wall) -> float:
    """The distance from the point p to the nearest point of ``wall``."""
    x0, y0, x1, y1 = wall
    vx, vy = x1 - x0, y1 - y0
    n2 = vx * vx + vy * vy
    u = 0.0 if n2 == 0.0 else max(0.0, min(1.0, ((px - x0) * vx + (py - y0) * vy) / n2))
    return math.hypot(px - (x0 + u * vx), py - (y0 + u * vy))


def segment_distance(ax: float, ay: float, bx: float, by: float, wall: Wall) -> float:
    """The least distance between the segment a→b and ``wall`` (0 if they touch)."""
    if segments_cross(ax, ay, bx, by, wall):
        return 0.0
    cx, cy, dx, dy = wall
    return min(
        point_segment_distance(ax, ay, wall),
        point_segment_distance(bx, by, wall),
        point_segment_distance(cx, cy, (ax, ay, bx, by)),
        point_segment_distance(dx, dy, (ax, ay, bx, by)),
    )


def clear_of(
    ax: float, ay: float, bx: float, by: float, walls: Sequence[Wall], clearance: float
) -> bool:
    """Whether a disc of radius ``clearance`` can move from a to b without touching a wall.

    Every point of a→b lies within |b − a| / 2 of its midpoint: a wall farther than
    that plus the clearance from the midpoint (:func:`wall_clearances`) is not tested.
    """
    grid = wall_grid(walls)
    if grid is None:
        return True
    mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
    k = _cell(grid, mx, my)
    reach = 0.5 * math.hypot(bx - ax, by - ay) + clearance
    if k >= 0 and grid.nearest[k] > reach:
        return True
    nears = wall_clearances(grid, mx, my)
    lo_x, hi_x, lo_y, hi_y = min(ax, bx), max(ax, bx), min(ay, by), max(ay, by)
    for w, near, (wx0, wy0, wx1, wy1) in zip(walls, nears, grid.boxes, strict=True):
        # Farther from a than the way plus the clearance, or bounding boxes farther
        # apart than the clearance: that wall is clear.
        if (
            near > reach
            or hi_x + clearance < wx0
            or lo_x - clearance > wx1
            or hi_y + clearance < wy0
            or lo_y - clearance > wy1
        ):
            continue
        if segment_distance(ax, ay, bx, by, w) < clearance:
            return False
    return True


def corner_points(walls: Sequence[Wall], clearance: float) -> list[tuple[float, float]]:
    """Way points around each wall's ends: beyond the end by ``clearance``, on both sides.

    A disc of radius below ``clearance`` can go round a free wall end through them.
    """
    out = []
    for x0, y0, x1, y1 in walls:
        length = math.hypot(x1 - x0, y1 - y0)
        if length == 0.0:
            continue
        ux, uy = (x1 - x0) / length, (y1 - y0) / length
        for ex, ey, sx, sy in ((x0, y0, -ux, -uy), (x1, y1, ux, uy)):
            for side in (1.0, -1.0):
                out.append((ex + clearance * (sx - side * sy), ey + clearance * (sy + side * sx)))
    return out


def shortest_way(
    start: tuple[float, float],
    goal: tuple[float, float],
    walls: Sequence[Wall],
    clearance: float,
    bounds: tuple[float, float, float, float],
) -> tuple[tuple[float, float], ...]:
    """The shortest way for a disc of radius ``clearance`` from ``start`` to ``goal``.

    Walls are kept at ``clearance`` at least; the way goes straight when it can and
    otherwise through :func:`corner_points` (a visibility graph searched by
    Dijkstra's algorithm), which must lie inside ``bounds`` = (x_min, y_min, x_max,
    y_max). Returns the way points after ``start``, ending with ``goal``; an empty
    tuple when no way is free. The edges between corners depend on the walls alone
    and are found once (:func:`corner_graph`); only those from ``start`` and to
    ``goal`` are tested at each call.

    >>> shortest_way((0.0, 0.0), (10.0, 0.0), [(5.0, -1.0, 5.0, 20.0)], 1.0, (-50, -50, 50, 50))
    ((3.0, -3.0), (10.0, 0.0))
    """
    if not isinstance(walls, tuple):
        walls = tuple(walls)  # one grid for every test below (wall_grid)
    passes = clearance * (1.0 - 1e-9)
    if clear_of(*start, *goal, walls, passes):
        return (goal,)
    corners, edges = corner_graph(walls, clearance, tuple(bounds))
    nodes = [start, goal, *corners]
    best = {0: 0.0}
    prev: dict[int, int] = {}
    heap = [(0.0, 0)]
    done: set[int] = set()
    while heap:
        d, i = heapq.heappop(heap)
        if i in done:
            continue
        done.add(i)
        if i == 1:
            break
        for j in range(1, len(nodes)):
            if j in done:
                continue
            if i >= 2 and j >= 2:  # corner to corner: known
                length = edges[i - 2][j - 2]
                if length is None:
                    continue
            else:
                (ax, ay), (bx, by) = nodes[i], nodes[j]
                if not clear_of(ax, ay, bx, by, walls, passes):
                    continue
                length = math.hypot(bx - ax, by - ay)
            nd = d + length
            if nd < best.get(j, math.inf):
                best[j], prev[j] = nd, i
                heapq.heappush(heap, (nd, j))
    if 1 not in done:
        return ()
    way = [1]
    while way[-1] != 0:
        way.append(prev[way[-1]])
    return tuple(nodes[k] for k in reversed(way[:-1]))


@functools.lru_cache(maxsize=64)
def corner_graph(
    walls: tuple[Wall, ...], clearance: float, bounds: tuple[float, float, float, float]
) -> tuple[tuple[tuple[float, float], ...], tuple[tuple[float | None, ...], ...]]:
    """The way points of :func:`shortest_way` and the edges between them, once per walls.

    The points are :func:`corner_points` 1 mm further out than ``clearance`` (so that
    the edges through them pass) inside ``bounds``; ``edges[i][j]`` is the length of
    the straight way from point i to point j, or None where a disc of radius
    ``clearance`` cannot take it (:func:`clear_of`).
    """
    x_min, y_min, x_max, y_max = bounds
    corners = tuple(
        p
        for p in corner_points(walls, clearance + 1.0)
        if x_min <= p[0] <= x_max and y_min <= p[1] <= y_max
    )
    passes = clearance * (1.0 - 1e-9)
    edges = tuple(
        tuple(
            math.hypot(bx - ax, by - ay) if clear_of(ax, ay, bx, by, walls, passes) else None
            for bx, by in corners
        )
        for ax, ay in corners
    )
    return corners, edges
