"""The trajectory to follow (thesis §6.3, Fig. 6.2-(c)): nearest point and the goal's two modes.

A trajectory is a polyline of (x, y) points in mm, travelled from the first point
to the last (and, when ``closed``, back to the first). Arc length ``s`` is
measured from the first point along the way of travel.

The goal (thesis §6.3): a circle of radius ``m`` around the insect, m being the
largest distance the insect moves in one iteration; d the shortest distance from
the insect to the trajectory.

- ``d ≥ m`` (far mode): the goal is on the circle toward the nearest trajectory
  point, so that the insect reaches the trajectory in the fewest moves.
- ``d < m`` (near mode): the goal is where the circle meets the trajectory ahead
  of the nearest point, the first crossing in the direction of travel.

briq's reading where the thesis is silent: on an open trajectory whose end lies
inside the circle, the goal is on the circle toward the end point; a closed
trajectory lying wholly inside the circle has no goal (an error); of several
nearest points (a tie) the first along the way is taken.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from briq.arguments import float_array, real
from briq.arguments import point as point_arg

FloatArray = npt.NDArray[np.float64]


class TrajectoryError(ValueError):
    """A polyline that is not a trajectory, a bad radius, or a point with no goal."""


class Nearest(NamedTuple):
    """The trajectory point nearest a query point."""

    x: float
    y: float
    distance: float
    segment: int  # index of the segment (i → i + 1, the last closing back to 0 when closed)
    s: float  # arc length from the first point


class Goal(NamedTuple):
    """The goal point of the insect and the mode it was found in."""

    x: float
    y: float
    mode: str  # "far" or "near"
    d: float  # the insect's distance to the trajectory
    s: float  # arc length of the trajectory point the goal aims at (near: the goal itself)


def as_polyline(polyline: npt.ArrayLike, closed: bool = False) -> FloatArray:
    """The polyline's vertices as a read-only (n, 2) float64 array, checked.

    At least two points, all finite, no two consecutive ones equal (nor, when
    ``closed``, the last and the first: the closing segment is implied).
    """
    p = float_array(
        polyline, TrajectoryError, "polyline must be at least 2 points of (x, y) numbers",
        copy=True,
    )  # fmt: skip
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2:
        raise TrajectoryError(
            f"a trajectory must be at least 2 points of (x, y), got shape {p.shape}"
        )
    if not np.isfinite(p).all():
        raise TrajectoryError("trajectory points must be finite, got a NaN or an infinity")
    seg = np.diff(np.vstack([p, p[:1]]) if closed else p, axis=0)
    zero = np.flatnonzero((seg == 0.0).all(axis=1))
    if zero.size:
        i = int(zero[0])
        raise TrajectoryError(
            f"trajectory points {i} and {(i + 1) % len(p)} coincide at {p[i].tolist()}: "
            "a zero-length segment has no direction"
        )
    p.setflags(write=False)
    return p


def _segments(p: FloatArray, closed: bool) -> tuple[FloatArray, FloatArray, FloatArray]:
    a = p
    b = np.vstack([p[1:], p[:1]]) if closed else p[1:]
    a = a[: len(b)]
    d = b - a
    length = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])  # IEEE-exact ops: same on every numpy
    s0 = np.concatenate([[0.0], np.cumsum(length)[:-1]])
    return a, d, np.stack([length, s0], axis=1)


def distances(points: npt.ArrayLike, polyline: npt.ArrayLike, closed: bool = False) -> FloatArray:
    """The shortest distance of each of ``points`` (shape (k, 2)) to the trajectory, batched."""
    q = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    a, d, ls = _segments(as_polyline(polyline, closed), closed)
    rel = q[:, None, :] - a[None, :, :]
    t = np.clip((rel * d[None]).sum(axis=2) / (ls[:, 0] ** 2)[None], 0.0, 1.0)
    off = rel - t[:, :, None] * d[None]
    out: FloatArray = np.sqrt(off[..., 0] ** 2 + off[..., 1] ** 2).min(axis=1)
    return out


def nearest(point: tuple[float, float], polyline: npt.ArrayLike, closed: bool = False) -> Nearest:
    """The trajectory point nearest ``point``: where, how far, on which segment, at what arc length."""
    x, y = point_arg("point", point, TrajectoryError)
    a, d, ls = _segments(as_polyline(polyline, closed), closed)
    rx, ry = x - a[:, 0], y - a[:, 1]
    t = np.clip((rx * d[:, 0] + ry * d[:, 1]) / ls[:, 0] ** 2, 0.0, 1.0)
    ox, oy = rx - t * d[:, 0], ry - t * d[:, 1]
    dist = np.sqrt(ox * ox + oy * oy)
    i = int(np.argmin(dist))
    ti = float(t[i])
    return Nearest(
        float(a[i, 0] + ti * d[i, 0]),
        float(a[i, 1] + ti * d[i, 1]),
        float(dist[i]),
        i,
        float(ls[i, 1] + ti * ls[i, 0]),
    )


def goal(
    insect_xy: tuple[float, float], polyline: npt.ArrayLike, m: float, closed: bool = False
) -> Goal:
    """The insect's goal point on the circle of radius ``m`` (module docstring: far and near modes).

    >>> goal((0.0, 50.0), [(0.0, 0.0), (100.0, 0.0)], 20.0)
    Goal(x=0.0, y=30.0, mode='far', d=50.0, s=0.0)
    >>> goal((0.0, 10.0), [(-100.0, 0.0), (100.0, 0.0)], 20.0).x.__round__(6)
    17.320508
    """
    real("m", m, TrajectoryError, finite=False)
    if not (math.isfinite(m) and m > 0.0):
        raise TrajectoryError(f"m must be a positive number, got {m!r}")
    cx, cy = point_arg("insect_xy", insect_xy, TrajectoryError)
    p = as_polyline(polyline, closed)
    near = nearest((cx, cy), p, closed)
    if near.distance >= m:
        k = m / near.distance
        return Goal(cx + k * (near.x - cx), cy + k * (near.y - cy), "far", near.distance, near.s)
    a, d, ls = _segments(p, closed)
    n_seg = len(a)
    t_from = (near.s - ls[near.segment, 1]) / ls[near.segment, 0]
    for j in range(n_seg + 1 if closed else n_seg - near.segment):
        i = (near.segment + j) % n_seg
        ax, ay, dx, dy = float(a[i, 0]), float(a[i, 1]), float(d[i, 0]), float(d[i, 1])
        # |a + t d − c|² = m², the larger root: the walk starts inside the circle.
        fx, fy = ax - cx, ay - cy
        qa = dx * dx + dy * dy
        qb = 2.0 * (fx * dx + fy * dy)
        qc = fx * fx + fy * fy - m * m
        disc = qb * qb - 4.0 * qa * qc
        if disc >= 0.0:
            t = (-qb + math.sqrt(disc)) / (2.0 * qa)
            lo = t_from if j == 0 else 0.0
            hi = t_from if j == n_seg else 1.0  # a closed lap ends where it began
            if lo <= t <= hi:
                gx, gy = ax + t * dx, ay + t * dy
                return Goal(gx, gy, "near", near.distance, float(ls[i, 1] + t * ls[i, 0]))
    if closed:
        raise TrajectoryError(
            f"the closed trajectory lies wholly within m = {m!r} of the insect at ({cx!r}, {cy!r}): no goal"
        )
    ex, ey = float(p[-1, 0]), float(p[-1, 1])
    de = math.hypot(ex - cx, ey - cy)
    total = float(ls[-1, 1] + ls[-1, 0])
    if de == 0.0:  # the insect stands on the end point: go on in the last segment's direction
        ux, uy = float(d[-1, 0]) / float(ls[-1, 0]), float(d[-1, 1]) / float(ls[-1, 0])
        return Goal(cx + m * ux, cy + m * uy, "near", near.distance, total)
    return Goal(cx + m * (ex - cx) / de, cy + m * (ey - cy) / de, "near", near.distance, total)
