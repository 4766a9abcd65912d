"""Checks of a public function's arguments: each names the argument and shows the value.

Every room raises its own error (a ``ValueError`` subclass: ``QLearningError``,
``AngleError``, …), so each check takes the error class to raise. A check returns the
value as the function uses it (a float, an int, a tuple of floats); valid values pass
unchanged, so results do not change (#25, item 7).

>>> real("alpha", 0.5, ValueError)
0.5
>>> real("alpha", "0.5", ValueError)
Traceback (most recent call last):
...
ValueError: alpha must be a finite real number, got "0.5"
"""

from __future__ import annotations

import math
import numbers
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from briq.codec import show

T = TypeVar("T")


def real(name: str, value: Any, error: type[Exception], *, finite: bool = True) -> float:
    """``value`` as a float: a real number (int, float, numpy scalar), not a bool; finite
    unless ``finite=False`` (NaN is refused either way)."""
    if type(value) is float and value - value == 0.0:  # finite: the common case, cheaply
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(f"{name} must be a{' finite' if finite else ''} real number, got {show(value)}")
    try:
        v = float(value)
    except OverflowError:
        raise error(f"{name} must be a finite real number, got {show(value)}") from None
    if math.isnan(v) or (finite and math.isinf(v)):
        raise error(f"{name} must be {'finite' if finite else 'a number'}, got {v!r}")
    return v


def integer(name: str, value: Any, error: type[Exception]) -> int:
    """``value`` as an int: an integer (int or numpy integer), not a bool."""
    if type(value) is int:
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise error(f"{name} must be an integer, got {show(value)}")
    return int(value)


def point(name: str, value: Any, error: type[Exception], n: int = 2) -> tuple[float, ...]:
    """``value`` as ``n`` finite floats: a sequence (tuple, list, 1-D array) of n real numbers."""
    if not _has_length(value, n):
        raise error(f"{name} must be {n} finite real numbers, got {show(value)}")
    out = []
    for i, v in enumerate(value):
        if type(v) is not float or v - v != 0.0:  # else finite already (hot paths pass floats)
            v = real(f"{name}[{i}]", v, error)
        out.append(v)
    return tuple(out)


def instance(name: str, value: Any, cls: type[T], error: type[Exception]) -> T:
    """``value`` itself when it is a ``cls``."""
    if not isinstance(value, cls):
        a = "an" if cls.__name__[:1] in "AEIOU" else "a"
        raise error(f"{name} must be {a} {cls.__name__}, got {type(value).__name__} {show(value)}")
    return value


def cell(name: str, value: Any, error: type[Exception]) -> tuple[int, int]:
    """``value`` as a grid cell ``(ix, iy)``: a pair (tuple, list, 1-D array) of integers."""
    if not _has_length(value, 2):
        raise error(f"{name} must be a pair of integers (ix, iy), got {show(value)}")
    return integer(f"{name}[0]", value[0], error), integer(f"{name}[1]", value[1], error)


def _has_length(value: Any, n: int) -> bool:
    """``value`` is a sequence of ``n`` items, not a string (a 0-d array has no length)."""
    if type(value) is tuple:
        return len(value) == n
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        return False
    try:
        return len(value) == n
    except TypeError:
        return False


def float_array(
    value: Any, error: type[Exception], expected: str, *, copy: bool = False
) -> npt.NDArray[np.float64]:
    """``value`` as a float64 array (a copy with ``copy``, else possibly ``value`` itself);
    what numpy cannot read as numbers is ``error`` saying what was ``expected`` and showing
    the value (the shape is the caller's to check)."""
    try:
        return np.array(value, dtype=np.float64) if copy else np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise error(f"{expected}, got {show(value)}") from None
