"""Test doubles for byte streams, and JSON documents with one value replaced."""

from __future__ import annotations

import copy
import io


class Trickle(io.RawIOBase):
    """A pipe that hands over a few bytes per read, at the sizes given (cycled)."""

    def __init__(self, data: bytes, sizes: list[int]) -> None:
        self.data, self.sizes, self.pos, self.k = data, sizes, 0, 0

    def readable(self) -> bool:
        return True

    def read1(self, n: int = -1) -> bytes:
        size = self.sizes[self.k % len(self.sizes)]
        size = size if n < 0 else min(n, size)
        self.k += 1
        out = self.data[self.pos : self.pos + size]
        self.pos += len(out)
        return out


def replaced(doc, path, value):
    """A deep copy of ``doc`` with the value at ``path`` (keys and indices) set to ``value``."""
    out = copy.deepcopy(doc)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out
