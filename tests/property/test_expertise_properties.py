"""Properties of chapter 5's expertise and sharing that a wrong implementation cannot pass."""

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from briq.agents.expertise import (
    expertise_measures,
    expertise_score,
    measures_of,
    share_knowledge,
    sharing_weights,
)

EPS = np.finfo(np.float64).eps
rewards = st.lists(st.floats(-1, 1), max_size=30)
deltas = st.one_of(st.just(0.0), st.floats(-1.5, 1.5))
score_values = st.one_of(st.just(0.0), st.floats(0, 10), st.floats(0, 1e-300))


@st.composite
def tables_and_scores(draw, min_robots=1):
    r = draw(st.integers(min_robots, 5))
    f, s, a = draw(st.integers(1, 3)), draw(st.integers(1, 3)), draw(st.integers(1, 4))
    q = draw(hnp.arrays(np.float64, (r, f, s, a), elements=st.floats(-1e3, 1e3)))
    scores = draw(hnp.arrays(np.float64, (r, f), elements=score_values))
    return q, scores


def tol(q):
    """A few roundings of the largest entry: the sums differ from exact by that much."""
    return 16 * EPS * max(1.0, float(np.max(np.abs(q))))


# ----------------------------------------------------------------------------- measures


@given(r=rewards, delta=deltas)
def test_measures_stay_in_their_bounds(r, delta):
    avg, cnt, pst = expertise_measures(r, delta)
    m = len(r)
    assert -1.0 <= avg <= 1.0
    assert 0.0 <= cnt <= 1.0
    assert abs(cnt * m - round(cnt * m)) <= 1e-9  # a fraction of the M rewards
    # Each counted tau lies in (delta, 1]: delta * cnt <= pst <= cnt, so |pst| <= cnt.
    assert delta * cnt - 1e-12 <= pst <= cnt + 1e-12
    if delta >= 0.0:
        assert pst >= 0.0  # only positive rewards count
    if delta <= 0.0:
        assert pst >= avg - 1e-12  # what pst leaves out is <= delta <= 0
    if m == 0:
        assert (avg, cnt, pst) == (0.0, 0.0, 0.0)


@given(a=rewards, b=rewards, delta=deltas)
def test_measures_of_a_concatenation_are_the_length_weighted_means(a, b, delta):
    ma, mb = len(a), len(b)
    assume(ma + mb > 0)
    both = expertise_measures(a + b, delta)
    for x, y, z in zip(
        expertise_measures(a, delta), expertise_measures(b, delta), both, strict=True
    ):
        assert abs(z - (ma * x + mb * y) / (ma + mb)) <= 1e-12


@given(r=rewards, delta=deltas, data=st.data())
def test_measures_do_not_depend_on_the_rewards_order(r, delta, data):
    perm = data.draw(st.permutations(r))
    for x, y in zip(expertise_measures(r, delta), expertise_measures(perm, delta), strict=True):
        assert abs(x - y) <= 1e-12


@given(r=rewards, delta=st.floats(-1, 1))
def test_a_reward_at_or_below_delta_only_moves_the_average(r, delta):
    m = len(r)
    avg, cnt, pst = expertise_measures(r, delta)
    avg2, cnt2, pst2 = expertise_measures([*r, delta], delta)  # tau > delta is strict
    assert abs(cnt2 * (m + 1) - cnt * m) <= 1e-9
    assert abs(pst2 * (m + 1) - pst * m) <= 1e-9
    assert abs(avg2 * (m + 1) - (avg * m + delta)) <= 1e-9


@given(
    lists=st.integers(1, 4).flatmap(
        lambda f: st.lists(st.lists(rewards, min_size=f, max_size=f), min_size=1, max_size=4)
    ),
    delta=deltas,
)
def test_the_masked_batch_is_each_lists_measures(lists, delta):
    batch = measures_of(lists, delta)
    for k, row in enumerate(lists):
        for ell, cell in enumerate(row):
            one = expertise_measures(cell, delta)
            for arr, v in zip(batch, one, strict=True):
                assert abs(arr[k, ell] - v) <= 1e-15 * max(1, len(cell))


@given(
    r=hnp.arrays(
        np.float64, st.tuples(st.integers(1, 4), st.integers(0, 8)), elements=st.floats(-1, 1)
    ),
    data=st.data(),
    delta=deltas,
)
def test_a_mask_drops_exactly_its_false_entries(r, data, delta):
    mask = data.draw(hnp.arrays(np.bool_, r.shape))
    junk = np.where(mask, r, data.draw(st.sampled_from([np.nan, np.inf, 5.0, -0.0])))
    batch = expertise_measures(junk, delta, mask=mask)
    for k in range(r.shape[0]):
        one = expertise_measures(r[k][mask[k]].tolist(), delta)
        for arr, v in zip(batch, one, strict=True):
            assert abs(arr[k] - v) <= 1e-15 * max(1, r.shape[1])


# ----------------------------------------------------------------------------- score

avgs, units = st.floats(-1, 1), st.floats(0, 1)


@given(a=avgs, c=units, p=units)
def test_score_lies_in_zero_one(a, c, p):
    s = expertise_score(a, c, p)
    assert 0.0 < s <= 1.0
    # The extremes are a lone E (1/12) and a lone A (11/12): the centroid cannot go past them.
    assert 1 / 12 - 1e-12 <= s <= 11 / 12 + 1e-12


@given(r=rewards, delta=deltas)
def test_scores_of_real_measures_lie_in_zero_one(r, delta):
    s = expertise_score(*expertise_measures(r, delta))
    assert 0.0 < s <= 1.0


@given(
    pts=st.lists(
        st.tuples(st.floats(-2, 2), st.floats(-1, 2), st.floats(-1, 2)), min_size=1, max_size=40
    )
)
def test_batched_score_equals_the_scalar_score(pts):
    a, c, p = (np.array(col) for col in zip(*pts, strict=True))
    batch = expertise_score(a, c, p)
    loop = [expertise_score(*x) for x in pts]
    np.testing.assert_allclose(batch, loop, rtol=0, atol=1e-12)
    grid = expertise_score(a.reshape(-1, 1), c.reshape(1, -1), p.reshape(1, -1))
    assert grid.shape == (len(pts), len(pts))
    np.testing.assert_allclose(np.diag(grid), loop, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- sharing


@given(qs=tables_and_scores())
def test_weights_are_the_scores_shares_or_equal(qs):
    _, scores = qs
    w = sharing_weights(scores)
    r = scores.shape[0]
    assert (w >= 0.0).all()
    np.testing.assert_allclose(w.sum(axis=0), 1.0, rtol=0, atol=4 * r * EPS)
    total = scores.sum(axis=0)
    for ell in range(scores.shape[1]):
        if total[ell] == 0.0:
            assert (w[:, ell] == 1.0 / r).all()
        else:  # w_k is proportional to S^{k,l} (a subnormal w_k is exact to 5e-324 only)
            np.testing.assert_allclose(
                w[:, ell] * total[ell], scores[:, ell], rtol=4 * r * EPS, atol=1e-323 * total[ell]
            )


@given(qs=tables_and_scores())
def test_shared_tables_are_convex_combinations_given_to_every_robot(qs):
    q, scores = qs
    out = share_knowledge(q, scores)
    assert out.shape == q.shape
    assert not out.flags.writeable
    t = tol(q)
    assert (out >= q.min(axis=0) - t).all()
    assert (out <= q.max(axis=0) + t).all()
    for k in range(q.shape[0]):
        np.testing.assert_array_equal(out[k], out[0])
    # The weighted sum itself, per field, from the weights (eq. 5.23).
    w = sharing_weights(scores)
    for ell in range(q.shape[1]):
        expected = sum(w[k, ell] * q[k, ell] for k in range(q.shape[0]))
        np.testing.assert_allclose(out[0, ell], expected, rtol=0, atol=q.shape[0] * t)


@given(qs=tables_and_scores(), robots=st.integers(1, 5))
def test_identical_robots_are_a_fixed_point(qs, robots):
    q, _ = qs
    same = np.repeat(q[:1], robots, axis=0)
    scores = np.random.default_rng(robots).uniform(0, 1, same.shape[:2])
    np.testing.assert_allclose(share_knowledge(same, scores), same, rtol=0, atol=tol(q))


@given(qs=tables_and_scores(), data=st.data())
def test_permuting_robots_changes_nothing(qs, data):
    q, scores = qs
    perm = data.draw(st.permutations(range(q.shape[0])))
    np.testing.assert_allclose(
        share_knowledge(q[perm], scores[perm]),
        share_knowledge(q, scores),
        rtol=0,
        atol=q.shape[0] * tol(q),
    )


@given(qs=tables_and_scores())
def test_one_robot_alone_is_unchanged(qs):
    q, scores = qs
    np.testing.assert_array_equal(share_knowledge(q[:1], scores[:1]), q[:1])


@given(qs=tables_and_scores(min_robots=2), data=st.data())
def test_raising_a_score_moves_the_shared_table_toward_that_robot(qs, data):
    q, scores = qs
    k = data.draw(st.integers(0, q.shape[0] - 1))
    ell = data.draw(st.integers(0, q.shape[1] - 1))
    raised = scores.copy()
    raised[k, ell] += data.draw(st.floats(1e-3, 10))
    before = np.abs(share_knowledge(q, scores)[0, ell] - q[k, ell])
    after = np.abs(share_knowledge(q, raised)[0, ell] - q[k, ell])
    assert (after <= before + q.shape[0] * tol(q)).all()
    # Other fields keep their tables.
    others = [m for m in range(q.shape[1]) if m != ell]
    np.testing.assert_array_equal(
        share_knowledge(q, raised)[:, others], share_knowledge(q, scores)[:, others]
    )


@given(qs=tables_and_scores())
def test_sharing_leaves_its_arguments_unchanged(qs):
    q, scores = qs
    q0, s0 = q.copy(), scores.copy()
    share_knowledge(q, scores)
    np.testing.assert_array_equal(q, q0)
    np.testing.assert_array_equal(scores, s0)
