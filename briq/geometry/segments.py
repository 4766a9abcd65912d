"""Segments and walls: crossing tests, clearances, and the shortest way around walls.

A wall is a segment ``(x0, y0, x1, y1)`` in mm. The simulator uses these for three
rules of the test bed (SPEC.md §6, docs/simulator.md): nothing walks or drives
through a wall, odor does not pass through one, and the robot plans its way
around the walls to its action point (:func:`shortest_way`).

The walls never move, so what depends on them alone is computed once, when they
are made :class:`Walls` (the simulator's :func:`briq.sim.interior_walls` are):
a grid that says, for each of its cells, how near each wall can be, and the
corner-to-corner edges of :func:`shortest_way`. A segment that stays farther from
a wall than that cannot touch it, so the tests below (:func:`crosses_any`,
:func:`first_crossed`, :func:`clear_of`, :func:`far_from`) test only the walls that
can matter where the segment is, one by one, as they test every wall of any other
sequence. The grid only skips tests whose answer it already knows (its bounds are
lower bounds, less a margin far above rounding, and a segment outside the grid,
or with a coordinate that is not a number, is tested against every wall), so
every answer is the one the wall-by-wall test gives.

>>> segments_cross(0.0, 0.0, 2.0, 2.0, (0.0, 2.0, 2.0, 0.0))
True
>>> point_segment_distance(1.0, 1.0, (0.0, 0.0, 2.0, 0.0))
1.0
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Wall = tuple[float, float, float, float]

GRID_CELLS = 192
"""The wall grid's cells along its longer side (:class:`WallGrid`), fewer for many walls."""
GRID_BOUNDS = 300_000
"""At most this many bounds (cells × walls) in a wall grid: the cells grow with the walls,
and walls too many for an 8 × 8 grid get none (every test is then wall by wall)."""


@dataclass(frozen=True, slots=True, eq=False)
class WallGrid:
    """Lower bounds of the distance to each of some walls, per cell of a grid (mm).

    The grid covers the walls' bounding box, widened by half its larger side on
    every side, in square cells of ``cell_mm``. Cell (i, j) is number
    ``k = j * nx + i``: ``near[k * n : (k + 1) * n]`` bound from below the distance from
    any of its points to each of the n walls (in their order), ``nearest[k]`` to the
    nearest one. Each is the distance from the cell's centre less half the cell's
    diagonal, less a margin (1e-9 of the walls' extent and coordinates) that
    rounding in these sums and in the callers' cannot reach inside the grid.
    """

    x0: float
    y0: float
    cell_mm: float
    nx: int
    ny: int
    near: tuple[float, ...]
    nearest: tuple[float, ...]


def wall_grid(walls: Sequence[Wall]) -> WallGrid | None:
    """The :class:`WallGrid` of ``walls``; None for no walls, walls that are not finite
    numbers, or more than :data:`GRID_BOUNDS` allows.

    :class:`Walls` computes it once; this function computes it afresh.
    """
    n = len(walls)
    per_side = min(GRID_CELLS, math.isqrt(GRID_BOUNDS // n)) if n else 0
    if per_side < 8:
        return None
    w = np.array(walls, dtype=float).reshape(n, 4)
    lo = np.minimum(w[:, :2], w[:, 2:]).min(axis=0)
    hi = np.maximum(w[:, :2], w[:, 2:]).max(axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        side = float(np.max(hi - lo))
    if not (np.all(np.isfinite(w)) and math.isfinite(side)):
        return None
    side = max(side, 1e-3)
    pad = side / 2.0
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
    margin = 1e-9 * (1.0 + float(np.abs(w).max()) + side)
    bound = np.maximum(dist - cell * math.sqrt(0.5) - margin, 0.0)
    near, nearest = tuple(bound.ravel().tolist()), tuple(bound.min(axis=1).tolist())
    return WallGrid(x0, y0, cell, nx, ny, near, nearest)


class Walls(tuple[Wall, ...]):
    """A tuple of walls that computes, once, what depends on them alone: its :class:`WallGrid`
    and the corner graphs of :func:`shortest_way`.

    It is a tuple (equal to the plain tuple of the same walls, and usable wherever one
    is); the wall tests read its grid, and test every wall of any other sequence.
    Slicing or adding to it gives a plain tuple.

    >>> w = Walls([(0.0, 0.0, 100.0, 0.0)])
    >>> w == ((0.0, 0.0, 100.0, 0.0),), w.grid is not None
    (True, True)
    """

    _grid: WallGrid | None
    _graphs: dict[tuple[float, tuple[float, float, float, float]], CornerGraph]

    def __new__(cls, walls: Sequence[Wall] = ()) -> Walls:
        as_floats = ((float(a), float(b), float(c), float(d)) for a, b, c, d in walls)
        self = super().__new__(cls, as_floats)
        self._grid = wall_grid(self)
        self._graphs = {}
        return self

    def __reduce__(self) -> tuple[type[Walls], tuple[tuple[Wall, ...]]]:
        return Walls, (tuple(self),)  # the grid is made anew, not pickled

    @property
    def grid(self) -> WallGrid | None:
        """The walls' grid (None for none, or walls it cannot serve: :func:`wall_grid`)."""
        return self._grid


def _cell(grid: WallGrid, x: float, y: float) -> int:
    """The index of the grid's cell that holds (x, y), or -1 outside the grid (or not finite)."""
    i = (x - grid.x0) / grid.cell_mm
    if 0.0 <= i < grid.nx:
        j = (y - grid.y0) / grid.cell_mm
        if 0.0 <= j < grid.ny:
            return int(j) * grid.nx + int(i)
    return -1


def walls_within(walls: Sequence[Wall], x: float, y: float, reach: float) -> Sequence[Wall]:
    """The walls, in their order, that may come within ``reach`` of (x, y).

    For :class:`Walls` with a grid holding (x, y), those whose bound there is not
    beyond ``reach``; otherwise every wall (a plain sequence, a point outside the grid,
    or a coordinate or reach that is not a number).

    >>> w = Walls([(0.0, 0.0, 100.0, 0.0), (0.0, 50.0, 100.0, 50.0)])
    >>> walls_within(w, 50.0, 10.0, 5.0), len(walls_within(w, 50.0, 10.0, 45.0))
    ((), 2)
    """
    grid = walls._grid if type(walls) is Walls else None
    if grid is None:
        return walls
    k = _cell(grid, x, y)
    if k < 0:
        return walls
    if grid.nearest[k] > reach:
        return ()
    n = len(walls)
    return [
        w for w, near in zip(walls, grid.near[k * n : (k + 1) * n], strict=True) if not near > reach
    ]


def wall_clearance(walls: Sequence[Wall], x: float, y: float) -> float:
    """A lower bound of the distance from (x, y) to the nearest of ``walls``.

    From the grid of :class:`Walls` where it holds (x, y); elsewhere 0 (inf for no walls).

    >>> w = Walls([(0.0, 0.0, 100.0, 0.0)])
    >>> 0.0 < wall_clearance(w, 50.0, 40.0) < 40.0, wall_clearance(w, 50.0, 0.0)
    (True, 0.0)
    """
    if len(walls) == 0:
        return math.inf
    grid = walls._grid if type(walls) is Walls else None
    k = -1 if grid is None else _cell(grid, x, y)
    return 0.0 if grid is None or k < 0 else grid.nearest[k]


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

    Every point of a→b lies within |b − a| / 2 of its midpoint: only the walls that may
    come that near the midpoint (:func:`walls_within`) are tested.
    """
    half = 0.5 * math.hypot(bx - ax, by - ay)
    for w in walls_within(walls, 0.5 * (ax + bx), 0.5 * (ay + by), half):
        if segments_cross(ax, ay, bx, by, w):
            return w
    return None


def crosses_any(ax: float, ay: float, bx: float, by: float, walls: Sequence[Wall]) -> bool:
    """Whether the segment a→b touches any of ``walls``."""
    return first_crossed(ax, ay, bx, by, walls) is not None


def far_from(px: float, py: float, walls: Sequence[Wall], distance: float) -> bool:
    """Whether every one of ``walls`` is at least ``distance`` from the point p."""
    return all(
        point_segment_distance(px, py, w) >= distance for w in walls_within(walls, px, py, distance)
    )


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

    Every point of a→b lies within |b − a| / 2 of its midpoint: only the walls that may
    come within that plus the clearance of the midpoint (:func:`walls_within`) are tested.
    """
    reach = 0.5 * math.hypot(bx - ax, by - ay) + clearance
    for w in walls_within(walls, 0.5 * (ax + bx), 0.5 * (ay + by), reach):
        # Bounding boxes farther apart than the clearance: that wall is clear.
        if (
            max(ax, bx) + clearance < min(w[0], w[2])
            or min(ax, bx) - clearance > max(w[0], w[2])
            or max(ay, by) + clearance < min(w[1], w[3])
            or min(ay, by) - clearance > max(w[1], w[3])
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
    tuple when no way is free. An edge is tested when the search first reaches it;
    :class:`Walls` keep those between corners (:class:`CornerGraph`) for the next call.

    >>> shortest_way((0.0, 0.0), (10.0, 0.0), [(5.0, -1.0, 5.0, 20.0)], 1.0, (-50, -50, 50, 50))
    ((3.0, -3.0), (10.0, 0.0))
    """
    passes = clearance * (1.0 - 1e-9)
    if clear_of(*start, *goal, walls, passes):
        return (goal,)
    graph = corner_graph(walls, clearance, bounds)
    nodes = [start, goal, *graph.corners]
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
            if i >= 2 and j >= 2:  # corner to corner: kept by the graph
                length = graph.edge(i - 2, j - 2)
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


@dataclass(frozen=True, slots=True, eq=False)
class CornerGraph:
    """The way points of :func:`shortest_way` round some walls, and the edges between them.

    ``corners`` are :func:`corner_points` 1 mm further out than ``clearance`` (so that
    the edges through them pass) inside ``bounds``; :meth:`edge` is the length of the
    straight way from corner i to corner j, or None where a disc of radius
    ``clearance`` cannot take it (:func:`clear_of`), tested once, when first asked.
    """

    walls: Sequence[Wall]
    clearance: float
    corners: tuple[tuple[float, float], ...]
    edges: dict[tuple[int, int], float | None]

    def edge(self, i: int, j: int) -> float | None:
        """The length of the edge from corner i to corner j, or None if it is blocked."""
        key = (i, j)
        if key not in self.edges:
            (ax, ay), (bx, by) = self.corners[i], self.corners[j]
            passes = self.clearance * (1.0 - 1e-9)
            clear = clear_of(ax, ay, bx, by, self.walls, passes)
            self.edges[key] = math.hypot(bx - ax, by - ay) if clear else None
        return self.edges[key]


MAX_GRAPHS = 16
"""Corner graphs a :class:`Walls` keeps (one per clearance and bounds asked for)."""


def corner_graph(
    walls: Sequence[Wall], clearance: float, bounds: tuple[float, float, float, float]
) -> CornerGraph:
    """The :class:`CornerGraph` of ``walls``: kept by :class:`Walls` (up to
    :data:`MAX_GRAPHS` of them), made afresh for any other sequence."""
    x_min, y_min, x_max, y_max = bounds
    key = (clearance, (x_min, y_min, x_max, y_max))
    graphs = walls._graphs if type(walls) is Walls else None
    if graphs is not None and key in graphs:
        return graphs[key]
    corners = tuple(
        p
        for p in corner_points(walls, clearance + 1.0)
        if x_min <= p[0] <= x_max and y_min <= p[1] <= y_max
    )
    graph = CornerGraph(walls, clearance, corners, {})
    if graphs is not None:
        if len(graphs) >= MAX_GRAPHS:
            graphs.clear()
        graphs[key] = graph
    return graph
