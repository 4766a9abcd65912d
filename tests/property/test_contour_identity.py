"""heading_from_contour gives the very bits it gave before #22's speed-up (main cc5c725).

A differential test against that implementation, kept here verbatim as the reference
(``reference_heading``; the shipped one computes the same roundings in another order of
work, never in another order of arithmetic): every outcome, a heading's bits or an
error's type and words, must be equal, on the simulator's contours (as rendered, rounded
to µm as a camera program sends them, reversed, rolled, scaled by powers of two and of
ten, offset) and on hypothesis' arbitrary, near-degenerate and circular ones. Any numpy
warning counts as a difference (the reference computes in Python floats and never warns).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from briq.geometry.contour import MIN_POINTS, ContourError, heading_from_contour
from briq.sim.camera import CameraParams, render_contour


def outcome(f, points, **kw):
    """What ``f(points)`` gives: ``("ok", hex of the heading)`` or (error type, its message)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return ("ok", f(points, **kw).hex())
        except (ValueError, ArithmeticError, RuntimeWarning) as exc:
            return (type(exc).__name__, str(exc))


def assert_same(points, **kw):
    got, want = (
        outcome(heading_from_contour, points, **kw),
        outcome(reference_heading, points, **kw),
    )
    assert got == want, points
    return got


def rendered(seed: int) -> list[list[float]]:
    """A contour of the simulator's camera, its size, noise and place drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    cam = dataclasses.replace(
        CameraParams(),
        contour_points=int(rng.integers(MIN_POINTS, 200)),
        contour_sd_mm=float(rng.choice([0.0, 0.2, 0.7, 3.0])),
    )
    insect = (rng.uniform(-2000, 2000), rng.uniform(-2000, 2000), rng.uniform(0, 360))
    return [list(p) for p in render_contour(insect, rng, cam)]


VARIANTS = {
    "as rendered": lambda c: c,
    "rounded to µm": lambda c: [[round(x, 3), round(y, 3)] for x, y in c],
    "reversed": lambda c: c[::-1],
    "rolled": lambda c: c[7:] + c[:7],
    "x 2^657": lambda c: [[math.ldexp(x, 657), math.ldexp(y, 657)] for x, y in c],
    "x 2^-900": lambda c: [[math.ldexp(x, -900), math.ldexp(y, -900)] for x, y in c],
    "x 2^-1060": lambda c: [[math.ldexp(x, -1060), math.ldexp(y, -1060)] for x, y in c],
    "x 1e160": lambda c: [[x * 1e160, y * 1e160] for x, y in c],
    "x 1e300": lambda c: [[x * 1e300, y * 1e300] for x, y in c],
    "x 1e-300": lambda c: [[x * 1e-300, y * 1e-300] for x, y in c],
    "+ 1e6": lambda c: [[x + 1e6, y - 1e6] for x, y in c],
    "+ 1e12": lambda c: [[x + 1e12, y] for x, y in c],
    "+ 1e300": lambda c: [[x + 1e300, y + 1e300] for x, y in c],
    "- 1e308": lambda c: [[x, y - 1e308] for x, y in c],
    "beside 1e-310": lambda c: [*c, [1e-310, -1e-310]],
    "beside 1e305": lambda c: [*c[:-1], [1e305, 0.0]],
}


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_simulators_contours_give_the_very_bits(variant):
    kinds = {}
    for seed in range(300):
        got = assert_same(VARIANTS[variant](rendered(seed)))
        kinds[got[0] if got[0] == "ok" else got[1]] = True
    assert "ok" in kinds or variant in {"- 1e308", "+ 1e300", "beside 1e305"}


@pytest.mark.parametrize("top", [0.01, 0.5, 0.85, 0.97, 0.999999, 0.0, 1.0, -0.5, math.nan])
def test_every_top_gives_the_very_bits(top):
    for seed in range(40):
        assert_same(rendered(seed), top=top)


@pytest.mark.parametrize(
    "points",
    [[[0, 0]] * 7, [[1, 1]] * 9, [[0, 0]] * 8 + [[math.nan, 1]], [[0, 0]] * 8 + [[math.inf, 1]],
     [[i, 2 * i] for i in range(10)], [[0, 0, 0]] * 8, [0.0] * 16, [[0.0, 0.0]] * 8,
     [[math.cos(k * math.pi / 8), math.sin(k * math.pi / 8)] for k in range(16)],
     [[5e-324 * k, 5e-324 * (k % 3)] for k in range(12)],
     [[1.7976931348623157e308 * (-1) ** k, -1.7976931348623157e308 * (k % 2)] for k in range(9)]],
)  # fmt: skip
def test_the_edges_give_the_very_outcome(points):
    assert_same(points)


finite = st.floats(allow_nan=False, allow_infinity=False)
moderate = st.floats(-1e4, 1e4, allow_nan=False)


@given(st.lists(st.tuples(finite, finite), min_size=1, max_size=60))
def test_arbitrary_points_give_the_very_outcome(points):
    assert_same(points)


@given(
    st.lists(st.tuples(moderate, moderate), min_size=MIN_POINTS, max_size=120),
    st.integers(-1074, 1009),  # 1e4 x 2^1009 < 2^1023: the scaled points stay finite
    st.tuples(
        st.sampled_from([0.0, 1.0, -3.5, 1e6, 1e15, 1e300]), st.sampled_from([0.0, 7.0, -1e9])
    ),
)
def test_scaled_and_offset_points_give_the_very_outcome(points, e, offset):
    assert_same([[math.ldexp(x, e), math.ldexp(y, e)] for x, y in points])
    assert_same([[x + offset[0], y + offset[1]] for x, y in points])


@given(
    st.integers(MIN_POINTS, 90),
    st.floats(0.0, 1e-6) | st.floats(0.0, 30.0),
    st.integers(0, 2**32 - 1),
    st.floats(0.05, 0.99),
)
def test_circles_lines_and_beetles_give_the_very_outcome(n, noise, seed, top):
    rng = np.random.default_rng(seed)
    phi = np.sort(rng.uniform(0.0, 2 * math.pi, n))
    jitter = rng.normal(0.0, noise, (n, 2))
    circle = np.stack([np.cos(phi), np.sin(phi)], axis=1) * 40.0 + jitter
    line = np.stack([phi, 3.0 * phi], axis=1) + jitter
    for shape in (circle, line, circle * [1.0, 0.3], np.concatenate([circle, [[90.0, 0.0]]])):
        assert_same(shape.tolist(), top=top)
        assert_same(shape, top=top)  # an ndarray as well as lists


# ----------------------------------------------------------------------------- the reference
# briq/geometry/contour.py at main cc5c725, verbatim but for the name and the annotations.

MIN_POINTS_REF = 8


def reference_heading(points, *, top=0.85):
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ContourError(f"points must have shape (n, 2), got {p.shape}")
    n = p.shape[0]
    if n < MIN_POINTS_REF:
        raise ContourError(f"a contour needs at least {MIN_POINTS_REF} points, got {n}")
    if not np.isfinite(p).all():
        raise ContourError("contour points must be finite, got a NaN or an infinity")
    if not 0.0 < top < 1.0:
        raise ContourError(f"top must be in (0, 1), got {top!r}")
    pts = _in_range(p.tolist())
    cx = math.fsum(q[0] for q in pts) / n
    cy = math.fsum(q[1] for q in pts) / n
    v = [(q[0] - cx, q[1] - cy) for q in pts]
    r = [math.hypot(a, b) for a, b in v]
    # degenerate: the 2 x 2 covariance's smaller eigenvalue vanishes beside the larger
    sxx = math.fsum(a * a for a, _ in v) / n
    syy = math.fsum(b * b for _, b in v) / n
    sxy = math.fsum(a * b for a, b in v) / n
    half, gap = (sxx + syy) / 2.0, math.hypot((sxx - syy) / 2.0, sxy)
    if max(r) == 0.0 or half - gap <= 1e-9 * (half + gap):
        raise ContourError("degenerate contour: its points lie on one line or one point")
    cut = _quantile(sorted(r), top)
    w = [max(ri - cut, 0.0) for ri in r]
    total = math.fsum(w)
    sx = math.fsum(wi * a / ri for wi, (a, _), ri in zip(w, v, r, strict=True) if wi > 0.0)
    sy = math.fsum(wi * b / ri for wi, (_, b), ri in zip(w, v, r, strict=True) if wi > 0.0)
    protrudes = max(r) - cut > 1e-9 * max(r)  # not a circle up to rounding
    if not protrudes or math.hypot(sx, sy) < 0.25 * total:
        raise ContourError(
            "the contour's farthest points have no common direction (no jaws stick out)"
        )
    return math.degrees(math.atan2(sy, sx)) % 360.0


SAFE_EXPONENT = 300


def _in_range(pts):
    """The points, scaled by a power of two (exactly) to a largest magnitude of about 1 when
    it lies outside [2^-300, 2^300]; unchanged otherwise, so that the usual contour gives the
    very bits it always gave."""
    big = max(abs(c) for q in pts for c in q)
    _, e = math.frexp(big)
    if big == 0.0 or -SAFE_EXPONENT <= e <= SAFE_EXPONENT:
        return pts
    return [[math.ldexp(a, -e), math.ldexp(b, -e)] for a, b in pts]


def _quantile(ordered, q):
    """The q-quantile of sorted values, linearly interpolated (numpy's default method)."""
    pos = q * (len(ordered) - 1)
    k = int(pos)
    if k + 1 >= len(ordered):
        return ordered[-1]
    return ordered[k] + (pos - k) * (ordered[k + 1] - ordered[k])
