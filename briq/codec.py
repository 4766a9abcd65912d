"""PLACEHOLDER (replaced by the fuzzy-room branch): strict JSON."""

from __future__ import annotations

import json
from typing import Any

MAX_DEPTH = 100
TOO_DEEP = "not JSON that briq reads: nested deeper than Python's recursion limit"


class JsonError(ValueError):
    pass


def _const(token: str) -> Any:
    raise JsonError(f"{token} is not allowed (expected a finite number)")


_DEC = json.JSONDecoder(parse_constant=_const)
_ENC = json.JSONEncoder(allow_nan=False, separators=(",", ":"))


def loads(text: str | bytes) -> Any:
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise JsonError(f"not UTF-8: {exc}") from None
    try:
        return _DEC.decode(text)
    except JsonError:
        raise
    except ValueError as exc:
        raise JsonError(f"not JSON: {exc}") from None
    except RecursionError:
        raise JsonError(TOO_DEEP) from None


def dumps(obj: Any) -> str:
    try:
        return _ENC.encode(obj)
    except ValueError as exc:
        raise JsonError(str(exc)) from None
