"""The few statistics the experiments report: confidence intervals and two tests.

- :func:`wilson_interval` for a success rate k/n (Wilson score interval);
- :func:`bootstrap_mean_interval` for the mean of per-seed rates (percentile
  bootstrap, seeded);
- :func:`sign_flip_p` a paired two-sided permutation test on per-seed differences
  (exact up to 20 pairs, Monte Carlo beyond);
- :func:`fisher_exact_p` the two-sided Fisher exact test of two k/n rates (used for
  the thesis' own 16/32 against 6/32).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
Z95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a rate k/n.

    >>> tuple(round(v, 4) for v in wilson_interval(16, 32))
    (0.3363, 0.6637)
    """
    if not (0 <= k <= n) or n == 0:
        raise ValueError(f"expected 0 <= k <= n and n > 0, got k={k!r}, n={n!r}")
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def bootstrap_mean_interval(
    values: Sequence[float], rng: np.random.Generator, n_boot: int = 10_000, level: float = 0.95
) -> tuple[float, float]:
    """Percentile-bootstrap interval of the mean of ``values``."""
    v = np.asarray(values, dtype=float)
    if v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError(f"expected a non-empty sequence of finite numbers, got {values!r}")
    means = v[rng.integers(0, v.size, size=(n_boot, v.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def sign_flip_p(diffs: Sequence[float], rng: np.random.Generator, n_mc: int = 100_000) -> float:
    """Two-sided p of a paired sign-flip permutation test of mean(diffs) = 0.

    Exact (all 2^n sign patterns) for n ≤ 20, else Monte Carlo with ``n_mc`` draws
    (the observed pattern counted, so p > 0). A pattern counts when its
    ``|Σ s_i d_i|`` reaches the observed ``|Σ d_i|`` less a tolerance of
    1e-9 · max(1, Σ|d_i|), so that rounding never decides a tie. Differences that
    are not finite, or whose sum is not, are refused.

    The exact count meets in the middle: the 2^⌊n/2⌋ signed sums of one half of
    ``diffs`` against the 2^⌈n/2⌉ of the other, a block of rows at a time, so memory
    grows as 2^(n/2), not 2^n (2^20 patterns at n = 20, a few MB at a time).

    >>> sign_flip_p([1.0, 1.0, 1.0], np.random.default_rng(0))
    0.25
    """
    d = np.asarray(diffs, dtype=float)
    n = d.size
    if n == 0:
        raise ValueError("expected at least one difference")
    with np.errstate(over="ignore", invalid="ignore"):
        obs = abs(d.sum())
        tol = 1e-9 * max(1.0, float(np.abs(d).sum()))
    if not (np.all(np.isfinite(d)) and math.isfinite(tol)):
        raise ValueError(f"diffs: expected finite numbers with a finite sum, got {list(diffs)!r}")
    if n <= 20:
        return _exact_sign_flip_count(d, obs - tol) / 2.0**n
    signs = rng.choice((1.0, -1.0), size=(n_mc, n))
    return float((np.sum(np.abs(signs @ d) >= obs - tol) + 1) / (n_mc + 1))


def _signed_sums(d: FloatArray) -> FloatArray:
    """``Σ s_i d_i`` for every sign pattern s of ``d`` (2^len(d) values)."""
    patterns = itertools.product((1.0, -1.0), repeat=d.size)
    signs = np.array(list(patterns), dtype=float).reshape(1 << d.size, d.size)
    sums: FloatArray = signs @ d
    return sums


def _exact_sign_flip_count(d: FloatArray, bound: float) -> int:
    """How many of the 2^n sign patterns s have ``|Σ s_i d_i| >= bound``: every sum a of the
    first half's patterns against every sum b of the second's, ``|a + b| >= bound``."""
    half = d.size // 2
    a, b = _signed_sums(d[:half]), _signed_sums(d[half:])
    rows = 256  # 256 x 1024 sums at most at a time
    return sum(
        int(np.count_nonzero(np.abs(a[i : i + rows, None] + b[None, :]) >= bound))
        for i in range(0, a.size, rows)
    )


def fisher_exact_p(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided Fisher exact p of k1/n1 against k2/n2 (tables as likely or less).

    >>> round(fisher_exact_p(16, 32, 6, 32), 4)
    0.0169
    """
    if not (0 <= k1 <= n1 and 0 <= k2 <= n2):
        raise ValueError(f"expected 0 <= k <= n, got {k1}/{n1} and {k2}/{n2}")
    k = k1 + k2
    n = n1 + n2
    total = math.comb(n, k)

    def prob(a: int) -> float:
        return math.comb(n1, a) * math.comb(n2, k - a) / total

    p_obs = prob(k1)
    lo, hi = max(0, k - n2), min(k, n1)
    return min(1.0, sum(prob(a) for a in range(lo, hi + 1) if prob(a) <= p_obs * (1 + 1e-9)))
