"""Membership functions (thesis eq. 2.7–2.9, SPEC.md §1).

Every function is vectorised: a float in gives a float out, an array in gives a
new float64 array of the same shape out. All four are piecewise linear and
*left-continuous*: the intervals of SPEC.md §1 are right-closed, so where a shape
has a vertical edge (``a == b`` and the like) the value on the edge is the limit
from the left. ``triangle(0.0, 0.0, 0.0, 1.0)`` is therefore 0, while
``triangle(1e-300, 0.0, 0.0, 1.0)`` is 1: a single point never changes an
integral, and one rule for all shapes keeps point lists (FCL) and shapes equal.

±inf inputs are well defined (the shoulders saturate); NaN raises ``ValueError``.
"""

from __future__ import annotations

import math
import numbers
from typing import overload

import numpy as np
import numpy.typing as npt

from briq.codec import show

FloatArray = npt.NDArray[np.float64]
ArrayLike = float | int | npt.ArrayLike


class MembershipError(ValueError):
    """A membership function got parameters out of order or a NaN input."""


def _check_order(shape: str, names: str, values: tuple[float, ...]) -> None:
    for v, n in zip(values, names, strict=True):
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise MembershipError(f"{shape}: parameter {n} must be a finite number, got {show(v)}")
        try:
            finite = math.isfinite(v)
        except OverflowError:  # an int beyond the largest float
            finite = False
        if not finite:
            raise MembershipError(f"{shape}: parameter {n} must be finite, got {v!r}")
    for i in range(len(values) - 1):
        if values[i] > values[i + 1]:
            raise MembershipError(
                f"{shape}: parameters must satisfy {' <= '.join(names)}, "
                f"got {names[i]}={values[i]!r} > {names[i + 1]}={values[i + 1]!r}"
            )


def _as_input(u: ArrayLike) -> tuple[FloatArray, bool]:
    try:
        arr = np.asarray(u, dtype=np.float64)
    except (ValueError, TypeError, OverflowError):
        raise MembershipError(f"membership input u must be numbers, got {show(u)}") from None
    if np.isnan(arr).any():
        raise MembershipError("membership input u contains NaN")
    return arr, arr.ndim == 0


def _out(y: FloatArray, scalar: bool) -> float | FloatArray:
    return float(y) if scalar else y


def _rise(u: FloatArray, a: float, b: float) -> FloatArray:
    """0 for u <= a, (u - a)/(b - a) on (a, b], 1 for u > b (a == b: a step after a)."""
    if a == b:
        return np.where(u > a, 1.0, 0.0)
    return np.clip((u - a) / (b - a), 0.0, 1.0)


def _fall(u: FloatArray, c: float, d: float) -> FloatArray:
    """1 for u <= c, (d - u)/(d - c) on (c, d], 0 for u > d (c == d: a step after c)."""
    if c == d:
        return np.where(u > c, 0.0, 1.0)
    return np.clip((d - u) / (d - c), 0.0, 1.0)


@overload
def l_shoulder(u: float, a: float, b: float) -> float: ...
@overload
def l_shoulder(u: npt.ArrayLike, a: float, b: float) -> float | FloatArray: ...
def l_shoulder(u: ArrayLike, a: float, b: float) -> float | FloatArray:
    """Left shoulder, eq. 2.7 corrected: 1 for u ≤ a, (b − u)/(b − a) on (a, b], 0 beyond.

    Eq. 2.7 as printed has the slope upside down (it contradicts its own end
    values); SPEC.md §1 settles the decreasing form used here.

    >>> l_shoulder(-30.0, -50.0, -25.0)
    0.2
    """
    _check_order("l_shoulder", "ab", (a, b))
    x, scalar = _as_input(u)
    return _out(_fall(x, a, b), scalar)


@overload
def r_shoulder(u: float, a: float, b: float) -> float: ...
@overload
def r_shoulder(u: npt.ArrayLike, a: float, b: float) -> float | FloatArray: ...
def r_shoulder(u: ArrayLike, a: float, b: float) -> float | FloatArray:
    """Right shoulder, eq. 2.9: 0 for u ≤ a, (u − a)/(b − a) on (a, b], 1 beyond.

    >>> r_shoulder(30.0, 25.0, 50.0)
    0.2
    """
    _check_order("r_shoulder", "ab", (a, b))
    x, scalar = _as_input(u)
    return _out(_rise(x, a, b), scalar)


@overload
def triangle(u: float, a: float, b: float, c: float) -> float: ...
@overload
def triangle(u: npt.ArrayLike, a: float, b: float, c: float) -> float | FloatArray: ...
def triangle(u: ArrayLike, a: float, b: float, c: float) -> float | FloatArray:
    """Triangle, eq. 2.8 corrected: (u − a)/(b − a) on (a, b], (c − u)/(c − b) on (b, c], else 0.

    Eq. 2.8 prints the outer bounds with the wrong letters (SPEC.md §1).

    >>> triangle(10.0, 0.0, 25.0, 50.0)
    0.4
    """
    _check_order("triangle", "abc", (a, b, c))
    x, scalar = _as_input(u)
    y = np.where(x <= b, _rise(x, a, b), _fall(x, b, c))
    return _out(y, scalar)


@overload
def trapezoid(u: float, a: float, b: float, c: float, d: float) -> float: ...
@overload
def trapezoid(u: npt.ArrayLike, a: float, b: float, c: float, d: float) -> float | FloatArray: ...
def trapezoid(u: ArrayLike, a: float, b: float, c: float, d: float) -> float | FloatArray:
    """Trapezoid: rises on (a, b], 1 on (b, c], falls on (c, d], 0 elsewhere.

    ``trapezoid(u, a, b, b, c) == triangle(u, a, b, c)``.

    >>> trapezoid(0.5, 0.0, 1.0, 2.0, 3.0)
    0.5
    """
    _check_order("trapezoid", "abcd", (a, b, c, d))
    x, scalar = _as_input(u)
    y = np.where(x <= c, _rise(x, a, b), _fall(x, c, d))
    return _out(y, scalar)
