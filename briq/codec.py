"""Strict JSON in and out: the one codec of briq's files and protocol lines.

Pure: text (or UTF-8 bytes) in, values out, and back; no I/O. Stricter than
:mod:`json` where a lenient reader would let a bad message through as data:

- ``NaN``, ``Infinity`` and ``-Infinity`` are refused both ways (STYLE.md: JSON out
  with ``allow_nan=False``, JSON in rejecting the constants): no silent NaN; so is a
  number literal that no float can hold (``1e400``, an integer of 400 digits), which
  Python would otherwise read as ``inf`` or as an int that overflows later;
- a duplicate key in an object is refused (``json`` keeps the last one silently);
- nesting deeper than :data:`MAX_DEPTH` levels is refused before parsing, and a
  text that still exhausts Python's recursion limit is a :class:`JsonError`
  (:data:`TOO_DEEP`), never a crash.

Every error is a :class:`JsonError` (a ``ValueError``) whose message says what was
found; callers prefix the source (file, line).

>>> loads('{"a": [1, 2.5]}')
{'a': [1, 2.5]}
>>> dumps({"a": [1, 2.5, "é"]})
'{"a":[1,2.5,"\\\\u00e9"]}'
"""

from __future__ import annotations

import itertools
import json
import math
import re
import tomllib
from typing import Any

MAX_DEPTH = 100
"""Deepest nesting of arrays and objects that :func:`loads` accepts (briq's own data needs 4)."""
MAX_LINE_BYTES = 1 << 20
"""The longest line of JSON-lines input briq reads (``briq step``'s protocol, ``briq fuzzy``)."""

TOO_DEEP = "not JSON that briq reads: nested deeper than Python's recursion limit"
"""The error of a text whose nesting Python's decoder cannot follow (not a crash)."""

_DEEPER_THAN_MAX = f"not JSON that briq reads: nested deeper than {MAX_DEPTH} levels"


class JsonError(ValueError):
    """Text that is not strict JSON, or a value that cannot be written as JSON."""


def _reject_constant(token: str) -> Any:
    raise JsonError(f"{token} is not allowed (expected a finite number)")


def _unique_object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    obj = dict(pairs)
    if len(obj) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise JsonError(f"duplicate key {_ENCODER.encode(key)}")
            seen.add(key)
    return obj


_FLOAT_MAX = 1.7976931348623157e308


def is_finite_number(v: object) -> bool:
    """An int or float (not a bool) that a float holds finitely: what every numeric field must be.

    Never raises: an int beyond the largest float (``10**400``) is simply not one.

    >>> is_finite_number(1e308), is_finite_number(10**400), is_finite_number(True)
    (True, False, False)
    """
    if type(v) is float:
        return v - v == 0.0  # False for NaN and ±inf
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    return abs(v) <= _FLOAT_MAX if isinstance(v, int) else math.isfinite(v)


def _shown(token: str) -> str:
    return token if len(token) <= 40 else token[:40] + "..."


def show(v: Any, width: int = 80) -> str:
    """A value for an error message: as JSON where it can be, cut to ``width`` characters.

    Never raises (Python's ``repr`` refuses an int of more than 4300 digits).

    >>> show([1, "a"]), show(10**400), show(float("nan"))
    ('[1,"a"]', 'an integer of 401 digits', 'nan')
    """
    if isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > 1000:
        return f"an integer of {len(str(v)) if v.bit_length() < 14000 else 'over 4000'} digits"[
            :width
        ]
    try:
        text = _ENCODER.encode(v)
    except (ValueError, TypeError, RecursionError):
        try:
            text = repr(v)
        except Exception:  # a message must never fail
            text = f"<{type(v).__name__}>"
    return text if len(text) <= width else text[: width - 3] + "..."


def _out_of_range(token: str) -> JsonError:
    return JsonError(f"number {_shown(token)} is out of range (expected a finite number)")


def _finite_float(token: str) -> float:
    v = float(token)
    if v - v != 0.0:  # inf: a literal beyond the largest float (NaN cannot come from a literal)
        raise _out_of_range(token)
    return v


def _bounded_int(token: str) -> int:
    # No float holds it (every number briq reads must fit one); past 310 characters
    # there is no need to convert (and past 4300 digits Python refuses to).
    if len(token) <= 310:
        v = int(token)
        if abs(v) <= _FLOAT_MAX:
            return v
    raise _out_of_range(token)


_DECODER = json.JSONDecoder(
    parse_float=_finite_float,
    parse_int=_bounded_int,
    parse_constant=_reject_constant,
    object_pairs_hook=_unique_object,
)
_ENCODER = json.JSONEncoder(ensure_ascii=True, allow_nan=False, separators=(",", ":"))

# A string (an unterminated one runs to the end), and what is not a bracket.
_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"?', re.DOTALL)
_NOT_BRACKET = re.compile(r"[^\[\]{}]+")
_STEP = {"[": 1, "{": 1, "]": -1, "}": -1}


def _depth(text: str) -> int:
    """Deepest nesting of the brackets outside strings (C-speed: two regex passes and a sum)."""
    brackets = _NOT_BRACKET.sub("", _STRING.sub("", text))
    return max(itertools.accumulate(map(_STEP.__getitem__, brackets)), default=0)


def loads(text: str | bytes) -> Any:
    """Parse one JSON text strictly; bytes must be UTF-8.

    Raises:
        JsonError: not UTF-8, not JSON (``json``'s own message: line, column), a
            non-finite constant, a duplicate key, or nesting deeper than
            :data:`MAX_DEPTH`.

    >>> loads(b'[1, {"k": null}]')
    [1, {'k': None}]
    >>> loads('{"k": 1, "k": 2}')
    Traceback (most recent call last):
    briq.codec.JsonError: duplicate key "k"
    """
    if isinstance(text, bytes | bytearray):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise JsonError(f"not UTF-8: {exc}") from None
    # Counting is C speed; the scan runs only where deep nesting is possible at all.
    if text.count("[") + text.count("{") > MAX_DEPTH and _depth(text) > MAX_DEPTH:
        raise JsonError(_DEEPER_THAN_MAX)
    try:
        return _DECODER.decode(text)
    except JsonError:
        raise
    except ValueError as exc:
        raise JsonError(f"not JSON: {exc}") from None
    except RecursionError:
        raise JsonError(TOO_DEEP) from None


def loads_toml(text: str) -> Any:
    """Parse TOML as strictly as :func:`loads` parses JSON.

    TOML allows ``nan``, ``inf`` and integers of any size, and Python's reader
    recurses on nesting; here all of these are a :class:`JsonError` naming the
    place (``$["insect"]["dt_s"]``), so that a file's numbers are the ones a float holds.

    >>> loads_toml("a = [1, 2.5]")
    {'a': [1, 2.5]}
    >>> loads_toml("a = nan")
    Traceback (most recent call last):
    briq.codec.JsonError: not valid TOML: NaN at $["a"] is not allowed (expected a finite number)
    """
    if text.count("[") + text.count("{") > MAX_DEPTH and _depth(text) > MAX_DEPTH:
        raise JsonError(f"not valid TOML: nested deeper than {MAX_DEPTH} levels")
    try:
        obj = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise JsonError(f"not valid TOML: {exc}") from None
    except RecursionError:
        raise JsonError(
            f"not valid TOML: {TOO_DEEP.removeprefix('not JSON that briq reads: ')}"
        ) from None
    found = _non_finite(obj, "$", frozenset())
    if found is not None:
        token, where = found
        raise JsonError(
            f"not valid TOML: {token} at {where} is not allowed (expected a finite number)"
        )
    return obj


def _non_finite(obj: Any, path: str, open_ids: frozenset[int]) -> tuple[str, str] | None:
    """(token, path) of the first NaN, ±inf or int no float holds in ``obj``, depth first, or None.

    ``open_ids``: the containers being walked (a container inside itself is not walked again).
    """
    if isinstance(obj, float):
        if math.isfinite(obj):
            return None
        return ("NaN" if obj != obj else "Infinity" if obj > 0 else "-Infinity"), path
    if isinstance(obj, int) and not isinstance(obj, bool):
        return (
            None
            if abs(obj) <= _FLOAT_MAX
            else (
                _shown(str(obj))
                if obj.bit_length() < 14000
                else "an integer of more than 4000 digits",
                path,
            )
        )
    if id(obj) in open_ids:
        return None
    items: Any = ()
    if isinstance(obj, dict):
        items = ((f"{path}[{_ENCODER.encode(str(k))}]", v) for k, v in obj.items())
    elif isinstance(obj, list | tuple):
        items = ((f"{path}[{i}]", v) for i, v in enumerate(obj))
    inner = open_ids | {id(obj)}
    for where, v in items:
        found = _non_finite(v, where, inner)
        if found is not None:
            return found
    return None


def dumps(obj: Any) -> str:
    """One compact JSON line (``,`` and ``:`` without spaces, ASCII only).

    Raises:
        JsonError: ``obj`` holds NaN or ±inf (named, with its place: ``$["a"][1]``),
            or a container holds itself.
        TypeError: ``obj`` holds a value JSON has no form for (a set, bytes, …).
    """
    try:
        return _ENCODER.encode(obj)
    except ValueError as exc:
        found = _non_finite(obj, "$", frozenset())
        if found is None:
            raise JsonError(f"cannot write as JSON: {exc}") from None
        token, where = found
        raise JsonError(f"{token} at {where} is not allowed (expected a finite number)") from None


__all__ = [
    "MAX_DEPTH",
    "TOO_DEEP",
    "JsonError",
    "dumps",
    "is_finite_number",
    "loads",
    "loads_toml",
    "show",
]
