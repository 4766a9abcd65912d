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
along the outline roughly evenly (as an image's contour is). The sums are
:func:`math.fsum`, exactly rounded, so the result is the same on every numpy version
and for every order of the points.

Only the shape counts, so any unit and origin will do (#22): a contour whose largest
coordinate lies outside [2^-300, 2^300] is first scaled by a power of two to about 1
(exact, so that its squares and sums can neither overflow nor underflow); every other
contour is taken as it comes. A contour offset so far that its points coincide in
floating point (y = -1e308 + 686.5 is -1e308) is degenerate, as sent.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from briq.arguments import float_array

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
    p = float_array(points, ContourError, "points must be an (n, 2) array of numbers")
    if p.ndim != 2 or p.shape[1] != 2:
        raise ContourError(f"points must have shape (n, 2), got {p.shape}")
    n = p.shape[0]
    if n < MIN_POINTS:
        raise ContourError(f"a contour needs at least {MIN_POINTS} points, got {n}")
    if not np.isfinite(p).all():
        raise ContourError("contour points must be finite, got a NaN or an infinity")
    if isinstance(top, bool) or not isinstance(top, float | int) or not 0.0 < top < 1.0:
        raise ContourError(f"top must be in (0, 1), got {top!r}")
    x, y = _in_range(p).T
    cx = math.fsum(x.tolist()) / n
    cy = math.fsum(y.tolist()) / n
    a, b = x - cx, y - cy  # elementwise: the very roundings of Python's float arithmetic
    al, bl = a.tolist(), b.tolist()
    r = list(map(math.hypot, al, bl))
    # degenerate: the 2 x 2 covariance's smaller eigenvalue vanishes beside the larger
    sxx = math.fsum((a * a).tolist()) / n
    syy = math.fsum((b * b).tolist()) / n
    sxy = math.fsum((a * b).tolist()) / n
    half, gap = (sxx + syy) / 2.0, math.hypot((sxx - syy) / 2.0, sxy)
    r_max = max(r)
    if r_max == 0.0 or half - gap <= 1e-9 * (half + gap):
        raise ContourError("degenerate contour: its points lie on one line or one point")
    cut = _quantile(sorted(r), top)
    # the points beyond the quantile, each weighted by how far (the others weigh 0 and add 0)
    jaws = [(ri - cut, ai, bi, ri) for ai, bi, ri in zip(al, bl, r, strict=True) if ri - cut > 0.0]
    total = math.fsum([wi for wi, _, _, _ in jaws])
    sx = math.fsum([wi * ai / ri for wi, ai, _, ri in jaws])
    sy = math.fsum([wi * bi / ri for wi, _, bi, ri in jaws])
    protrudes = r_max - cut > 1e-9 * r_max  # not a circle up to rounding
    if not protrudes or math.hypot(sx, sy) < 0.25 * total:
        raise ContourError(
            "the contour's farthest points have no common direction (no jaws stick out)"
        )
    return math.degrees(math.atan2(sy, sx)) % 360.0


SAFE_EXPONENT = 300
"""Coordinates up to 2^300 in magnitude (and down to 2^-300) are taken as they are."""


def _in_range(p: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The points, scaled by a power of two (exactly) to a largest magnitude of about 1 when
    it lies outside [2^-300, 2^300]; unchanged otherwise, so that the usual contour gives the
    very bits it always gave."""
    big = float(np.abs(p).max())
    _, e = math.frexp(big)
    if big == 0.0 or -SAFE_EXPONENT <= e <= SAFE_EXPONENT:
        return p
    return np.ldexp(p, -e)


def _quantile(ordered: list[float], q: float) -> float:
    """The q-quantile of sorted values, linearly interpolated (numpy's default method)."""
    pos = q * (len(ordered) - 1)
    k = int(pos)
    if k + 1 >= len(ordered):
        return ordered[-1]
    return ordered[k] + (pos - k) * (ordered[k + 1] - ordered[k])
