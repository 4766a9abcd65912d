"""The sign-flip test's exact path (#23): the meet-in-the-middle count equals the brute count."""

from __future__ import annotations

import itertools
import math
import re
import tracemalloc

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from briq import stats


def brute_p(diffs: list[float]) -> float:
    """Every one of the 2^n sign patterns, one at a time, in exact rational sums."""
    from fractions import Fraction

    d = [Fraction(v) for v in diffs]
    obs = abs(sum(d))
    tol = Fraction(1e-9) * max(Fraction(1), sum(abs(v) for v in d))
    hits = sum(
        abs(sum(s * v for s, v in zip(signs, d, strict=True))) >= obs - tol
        for signs in itertools.product((1, -1), repeat=len(d))
    )
    return hits / 2 ** len(d)


@pytest.mark.parametrize(
    ("diffs", "p"),
    [
        ([1.0, 1.0, 1.0], 2 / 8),  # only all-plus and all-minus reach 3
        ([1.0, -1.0], 1.0),  # the observed sum is 0: every pattern reaches it
        ([0.0], 1.0),
        ([2.0, 1.0], 2 / 4),  # |±2 ± 1| >= 3 twice
        ([5.0, 1.0, 1.0, 1.0], 2 / 16),  # only ±(5+1+1+1) reach 8
    ],
)
def test_sign_flip_by_hand(diffs, p):
    assert stats.sign_flip_p(diffs, np.random.default_rng(0)) == p


# Integers in tenths make ties common: the tolerance, not rounding, must decide them.
tenths = st.integers(-30, 30).map(lambda k: k / 10)


@given(st.lists(st.one_of(tenths, st.floats(-50, 50)), min_size=1, max_size=10))
def test_sign_flip_exact_path_counts_what_every_pattern_counts(diffs):
    assert stats.sign_flip_p(diffs, np.random.default_rng(0)) == brute_p(diffs)


@pytest.mark.parametrize(
    ("diffs", "p"),
    [
        # Found by review (#23): a half-sum whose ulp exceeds the bound counted some
        # patterns twice (p = 1.0625 and 1.0) when the halves were matched by search.
        ([-1.1897089787037254, 0.5791943889896465, 0.6105145920934969] * 2, 0.875),
        ([1.4191746575610682, -1.4191746547227189] * 2, 0.75),
    ],
)
def test_sign_flip_counts_each_pattern_once(diffs, p):
    assert stats.sign_flip_p(diffs, np.random.default_rng(0)) == p


@pytest.mark.parametrize(
    "diffs", [[1.0, math.nan], [math.nan], [math.inf, 1.0], [-math.inf], [1e308, 1e308]]
)
def test_sign_flip_refuses_what_is_not_finite(diffs):
    """7d38153 answered 0.0 for each, silently (#23)."""
    with pytest.raises(
        ValueError, match=re.escape("diffs: expected finite numbers with a finite sum, got [")
    ):
        stats.sign_flip_p(diffs, np.random.default_rng(0))


def test_sign_flip_at_twenty_pairs_is_exact_and_small():
    """n = 20, briq experiment's default, is the exact path: 2^20 patterns counted without
    holding them (#23: the old path built 2^20 tuples, 416 MB)."""
    rng = np.random.default_rng(3)
    d = np.round(rng.normal(0.0, 1.0, 20), 1)
    tracemalloc.start()
    p = stats.sign_flip_p(d, np.random.default_rng(0))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 8_000_000  # bytes: blocks of 256 x 1024 sums
    signs = np.array(list(itertools.product((1.0, -1.0), repeat=10)))
    a, b = signs @ d[:10], signs @ d[10:]
    obs, tol = abs(d.sum()), 1e-9 * max(1.0, float(np.abs(d).sum()))
    assert p == float(np.mean(np.abs(a[:, None] + b[None, :]) >= obs - tol))  # all 2^20 pairs
