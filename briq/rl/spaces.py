"""Finite spaces, Gymnasium ``Discrete``-style: where a Q-table's shape comes from.

A task names its state and action spaces; the agent sizes its tables from them,
so chapter 4's 64 × 8, chapter 5's 24 action points and chapter 6's 8 × 5 and
21-cell levels share one tabular learner. :class:`Product` encodes a tuple of
indices into one (row-major, the last index fastest) and back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


class SpaceError(ValueError):
    """An index outside its space, or a space that cannot exist."""


def _check_size(where: str, n: object) -> None:
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        raise SpaceError(f"{where} must be a positive integer, got {n!r}")


@dataclass(frozen=True, slots=True)
class Discrete:
    """The integers 0 … n − 1."""

    n: int

    def __post_init__(self) -> None:
        _check_size("Discrete.n", self.n)

    def contains(self, x: object) -> bool:
        return isinstance(x, int) and not isinstance(x, bool) and 0 <= x < self.n


@dataclass(frozen=True, slots=True)
class Product:
    """Tuples (i_0, …, i_k) with 0 ≤ i_j < sizes[j], numbered row-major.

    >>> Product((8, 8)).encode(4, 4), Product((8, 8)).decode(36)
    (36, (4, 4))
    """

    sizes: tuple[int, ...]

    def __post_init__(self) -> None:
        if not self.sizes:
            raise SpaceError("Product.sizes must not be empty")
        for j, n in enumerate(self.sizes):
            _check_size(f"Product.sizes[{j}]", n)

    @property
    def n(self) -> int:
        """How many tuples there are: the product of the sizes."""
        return math.prod(self.sizes)

    def encode(self, *index: int) -> int:
        """The number of a tuple of indices."""
        if len(index) != len(self.sizes):
            raise SpaceError(f"expected {len(self.sizes)} indices, got {len(index)}")
        flat = 0
        for j, (i, n) in enumerate(zip(index, self.sizes, strict=True)):
            if not (isinstance(i, int) and not isinstance(i, bool) and 0 <= i < n):
                raise SpaceError(f"index {j} must be an integer in [0, {n}), got {i!r}")
            flat = flat * n + i
        return flat

    def decode(self, flat: int) -> tuple[int, ...]:
        """The tuple of indices numbered ``flat``."""
        if not (isinstance(flat, int) and not isinstance(flat, bool) and 0 <= flat < self.n):
            raise SpaceError(f"index must be an integer in [0, {self.n}), got {flat!r}")
        out = []
        for n in reversed(self.sizes):
            flat, i = divmod(flat, n)
            out.append(i)
        return tuple(reversed(out))
