"""Chapter 5's run-long measures from a constant-size summary equal those of every reward kept.

Issue #25 item 6: ``measures_over = "run"`` kept every reward and re-scored them all at
each episode's end. A :class:`~briq.agents.expertise.RewardSums` now sums the earlier
episodes; these properties pin its measures to the old computation (``_reference``: the
whole run's lists, summed as numpy sums them) on random rewards and episode splits.
"""

import math

import numpy as np
from hypothesis import example, given
from hypothesis import strategies as st

from briq.agents.expertise import RewardSums, add_rewards, empty_sums, measures_with

TOL = 1e-12
reward = st.one_of(st.floats(-1, 1), st.sampled_from([-1.0, -0.0, 0.0, 1.0, 0.1, 0.2, 0.3]))
deltas = st.one_of(st.just(0.0), st.floats(-1, 1))


def _reference(lists, delta):
    """The old computation: eq. 5.10–5.14 over every reward of lists[k][l], kept in full,
    padded into one (robots, fields, max M) array and summed along its last axis."""
    counts = np.array([[len(r) for r in row] for row in lists])
    mask = np.arange(max(counts.max(), 1)) < counts[..., None]
    x = np.zeros(mask.shape)
    x[mask] = [v for row in lists for r in row for v in r]
    above = (x > delta) & mask
    n = np.maximum(counts, 1.0)
    return x.sum(axis=-1) / n, above.sum(axis=-1) / n, np.where(above, x, 0.0).sum(axis=-1) / n


@st.composite
def runs(draw):
    """Episodes of rewards per (robot, field): a run split into episodes at random."""
    n_r, n_f = draw(st.integers(1, 3)), draw(st.integers(1, 3))
    n_ep = draw(st.integers(1, 6))
    cell = st.lists(reward, max_size=draw(st.sampled_from([3, 40, 300])))
    row = st.lists(cell, min_size=n_f, max_size=n_f)
    return [draw(st.lists(row, min_size=n_r, max_size=n_r)) for _ in range(n_ep)]


def _summarised(episodes, delta):
    sums = empty_sums(len(episodes[0]), len(episodes[0][0]), delta)
    for ep in episodes[:-1]:
        sums = add_rewards(sums, ep)
    return sums


def _whole_run(episodes, shape):
    return [[[v for ep in episodes for v in ep[k][ell]] for ell in range(shape[1])]
            for k in range(shape[0])]  # fmt: skip


@given(episodes=runs(), delta=deltas)
def test_the_summary_gives_the_measures_of_every_reward_kept(episodes, delta):
    sums = _summarised(episodes, delta)
    avg, cnt, pst = measures_with(sums, episodes[-1])
    r_avg, r_cnt, r_pst = _reference(_whole_run(episodes, sums.shape), delta)
    np.testing.assert_allclose(avg, r_avg, rtol=0, atol=TOL)
    np.testing.assert_allclose(pst, r_pst, rtol=0, atol=TOL)
    np.testing.assert_array_equal(cnt, r_cnt)  # a count over M: the same float


@given(episodes=runs(), delta=deltas)
@example(episodes=[[[[-2.472951618594322e-109, -1.0, 0.3]]], [[[]]], [[[]]]], delta=0.0)  # a tie
@example(  # CI's find: a sum of about 2.3 whose hi differs by its ulp between groupings
    episodes=[[[[], [], [1.0]]], [[[], [], [1.0]]],
              [[[], [], [0.3451170982559655, 2.703251508985782e-283]]], [[[], [], []]],
              [[[], [], []]]],
    delta=0.0,
)  # fmt: skip
def test_the_summary_has_one_size_and_folds_in_any_grouping(episodes, delta):
    sums = _summarised(episodes, delta)
    at_once = add_rewards(empty_sums(len(episodes[0]), len(episodes[0][0]), delta),
                          _whole_run(episodes[:-1], sums.shape))  # fmt: skip
    assert isinstance(sums, RewardSums) and sums.shape == at_once.shape
    assert (sums.count, sums.above) == (at_once.count, at_once.above)
    for mine, theirs in ((sums.total, at_once.total), (sums.positive, at_once.positive)):
        for row_a, row_b in zip(mine, theirs, strict=True):
            for (hi_a, lo_a), (hi_b, lo_b) in zip(row_a, row_b, strict=True):
                # both hi + lo are the exact sum to ~2^-106 of its size (hi may differ by
                # one ulp of the sum: a tie rounded the other way in another grouping)
                size = max(abs(hi_a), abs(hi_b))
                assert abs(hi_a - hi_b) <= math.ulp(size)
                assert abs((hi_a - hi_b) + (lo_a - lo_b)) <= 2.0**-100 * max(1.0, size)


@given(episodes=runs(), delta=deltas)
def test_no_summary_gives_the_lists_own_measures_float_for_float(episodes, delta):
    last = episodes[-1]
    got = measures_with(empty_sums(len(last), len(last[0]), delta), last)
    for mine, ref in zip(got, _reference(last, delta), strict=True):
        np.testing.assert_array_equal(mine, ref)
