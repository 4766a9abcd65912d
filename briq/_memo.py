"""Memoisation on identity, for the hot paths' per-call look-ups of compiled forms."""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

K = TypeVar("K")
V = TypeVar("V")


class IdentityMemo(Generic[K, V]):
    """``make(key)``, computed once per key object: one dict look-up on ``id(key)``.

    For immutable keys whose derived value is a pure function of them (a rule base's
    compiled form, a config's C kernel), so memoisation is invisible. The memo holds
    each key, which keeps its id from being reused while cached; it is emptied when
    it reaches ``size`` entries.
    """

    __slots__ = ("_hits", "_make", "_size")

    def __init__(self, make: Callable[[K], V], size: int = 64) -> None:
        self._make = make
        self._size = size
        self._hits: dict[int, tuple[K, V]] = {}

    def __call__(self, key: K) -> V:
        hit = self._hits.get(id(key))
        if hit is not None and hit[0] is key:
            return hit[1]
        value = self._make(key)
        if len(self._hits) >= self._size:
            self._hits.clear()
        self._hits[id(key)] = (key, value)
        return value
