"""The insect's heading from its silhouette's contour (thesis §6.3, Fig. 6.2-(e)).

The stag beetle's jaws stick out ahead of its body. The contour points are moved
into polar coordinates about their centre of mass; the jaws are the points of
largest radius, and their direction is the heading. briq's reading of "the
distance and angle relation": the points whose radius exceeds the ``top``
quantile of the radii vote for their direction, each weighted by how far it
sticks out beyond that quantile; the heading is the direction of the weighted sum
of their unit vectors. Two symmetric jaws so give the direction between them.

The centre of mass is the mean of the points, so the result does not depend on
their order or on where the contour starts; it assumes the points are spread
along the outline roughly evenly (as an image's contour is).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

MIN_POINTS = 8


class ContourError(ValueError):
    """A contour that gives no heading: too few points, non-finite, degenerate or symmetric."""


def heading_from_contour(points: npt.ArrayLike, *, top: float = 0.85) -> float:
    """The heading in [0, 360) degrees of the silhouette outlined by ``points`` (shape (n, 2)).

    Errors (:class:`ContourError`): fewer than 8 points, a non-finite coordinate, all
    points on one line or one point (degenerate), and a contour whose farthest
    points have no common direction (a circle, an ellipse without jaws).

    >>> round(heading_from_contour([[30, 0], [28, 3], [28, -3], [0, 10], [-15, 8], [-20, 0],
    ...                             [-15, -8], [0, -10]]), 6)
    0.0
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ContourError(f"points must have shape (n, 2), got {p.shape}")
    n = p.shape[0]
    if n < MIN_POINTS:
        raise ContourError(f"a contour needs at least {MIN_POINTS} points, got {n}")
    if not np.isfinite(p).all():
        raise ContourError("contour points must be finite, got a NaN or an infinity")
    if not 0.0 < top < 1.0:
        raise ContourError(f"top must be in (0, 1), got {top!r}")
    v = p - p.mean(axis=0)
    r = np.hypot(v[:, 0], v[:, 1])
    scale = float(r.max())
    ev = np.linalg.eigvalsh(v.T @ v / n)
    if scale == 0.0 or ev[0] <= 1e-9 * ev[1]:
        raise ContourError("degenerate contour: its points lie on one line or one point")
    w = np.clip(r - np.quantile(r, top), 0.0, None)
    total = float(w.sum())
    ux, uy = v[:, 0] / np.where(r > 0, r, 1.0), v[:, 1] / np.where(r > 0, r, 1.0)
    sx, sy = float(w @ ux), float(w @ uy)
    if total == 0.0 or math.hypot(sx, sy) < 0.25 * total:
        raise ContourError(
            "the contour's farthest points have no common direction (no jaws stick out)"
        )
    return math.degrees(math.atan2(sy, sx)) % 360.0
