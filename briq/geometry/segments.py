"""Segments and walls: crossing tests, clearances, and the shortest way around walls.

A wall is a segment ``(x0, y0, x1, y1)`` in mm. The simulator uses these for three
rules of the test bed (SPEC.md §6, docs/simulator.md): nothing walks or drives
through a wall, odor does not pass through one, and the robot plans its way
around the walls to its action point (:func:`shortest_way`).

>>> segments_cross(0.0, 0.0, 2.0, 2.0, (0.0, 2.0, 2.0, 0.0))
True
>>> point_segment_distance(1.0, 1.0, (0.0, 0.0, 2.0, 0.0))
1.0
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

Wall = tuple[float, float, float, float]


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


def crosses_any(ax: float, ay: float, bx: float, by: float, walls: Sequence[Wall]) -> bool:
    """Whether the segment a→b touches any of ``walls``."""
    return any(segments_cross(ax, ay, bx, by, w) for w in walls)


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
    """Whether a disc of radius ``clearance`` can move from a to b without touching a wall."""
    for w in walls:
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
    tuple when no way is free.

    >>> shortest_way((0.0, 0.0), (10.0, 0.0), [(5.0, -1.0, 5.0, 20.0)], 1.0, (-50, -50, 50, 50))
    ((3.0, -3.0), (10.0, 0.0))
    """
    if clear_of(*start, *goal, walls, clearance * (1.0 - 1e-9)):
        return (goal,)
    x_min, y_min, x_max, y_max = bounds
    # Way points 1 mm further out than the clearance, so that the edges through them pass.
    nodes = [start, goal] + [
        p
        for p in corner_points(walls, clearance + 1.0)
        if x_min <= p[0] <= x_max and y_min <= p[1] <= y_max
    ]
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
            (ax, ay), (bx, by) = nodes[i], nodes[j]
            if not clear_of(ax, ay, bx, by, walls, clearance * (1.0 - 1e-9)):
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
