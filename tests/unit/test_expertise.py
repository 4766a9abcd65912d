"""Chapter 5's expertise measures, score and sharing (eq. 5.10–5.23), by hand."""

import dataclasses
import re

import numpy as np
import pytest

import briq
from briq.agents.expertise import (
    ExpertiseError,
    expertise_measures,
    expertise_score,
    measures_of,
    scores_of,
    share_knowledge,
    sharing_round,
    sharing_weights,
)

# ----------------------------------------------------------------------------- measures

MEASURE_CASES = [
    # rewards, delta, (avg, cnt, pst)
    ([0.5, -0.2, 0.0, 0.9], 0.0, (0.3, 0.5, 0.35)),  # above 0: 0.5, 0.9
    ([0.5, -0.2, 0.0, 0.9], 0.6, (0.3, 0.25, 0.225)),  # above 0.6: 0.9 only
    ([], 0.0, (0.0, 0.0, 0.0)),  # M = 0: Algorithm 5's else branch
    ([0.0, 0.0], 0.0, (0.0, 0.0, 0.0)),  # tau > delta is strict
    ([1.0, 1.0], 0.0, (1.0, 1.0, 1.0)),
    ([-1.0, -1.0, -1.0], 0.0, (-1.0, 0.0, 0.0)),
    ([-0.3, -0.8], -0.5, (-0.55, 0.5, -0.15)),  # delta < 0: -0.3 counts, pst < 0
    ([1, -1, 0], 0.0, (0.0, 1 / 3, 1 / 3)),  # integers are rewards too
    ([0.2, 0.4], 5.0, (0.3, 0.0, 0.0)),  # no reward above a large delta
]


@pytest.mark.parametrize(("rewards", "delta", "expected"), MEASURE_CASES)
def test_measures_by_hand(rewards, delta, expected):
    got = expertise_measures(rewards, delta)
    assert all(type(v) is float for v in got)
    assert got == pytest.approx(expected, abs=1e-15)


def test_batched_measures_are_the_rows_measures():
    r = np.array([[0.5, -0.2, 0.0, 0.9], [1.0, 1.0, -1.0, 0.2]])
    avg, cnt, pst = expertise_measures(r)
    assert avg.shape == cnt.shape == pst.shape == (2,)
    np.testing.assert_allclose(avg, [0.3, 0.3], atol=1e-15)
    np.testing.assert_allclose(cnt, [0.5, 0.75], atol=1e-15)
    np.testing.assert_allclose(pst, [0.35, 0.55], atol=1e-15)
    avg3, _, _ = expertise_measures(r.reshape(1, 2, 4))
    assert avg3.shape == (1, 2)


def test_an_empty_last_axis_gives_zeros_per_row():
    avg, cnt, pst = expertise_measures(np.zeros((3, 0)))
    for v in (avg, cnt, pst):
        np.testing.assert_array_equal(v, np.zeros(3))


def test_mask_ignores_padding_whatever_it_holds():
    r = np.array([[0.5, np.nan, 9.0], [0.2, 0.4, -0.3], [np.inf, 7.0, -7.0]])
    mask = np.array([[True, False, False], [True, True, True], [False, False, False]])
    avg, cnt, pst = expertise_measures(r, mask=mask)
    np.testing.assert_allclose(avg, [0.5, 0.1, 0.0], atol=1e-15)
    np.testing.assert_allclose(cnt, [1.0, 2 / 3, 0.0], atol=1e-15)
    np.testing.assert_allclose(pst, [0.5, 0.2, 0.0], atol=1e-15)


def test_mask_padding_is_not_counted_above_a_negative_delta():
    # The one real reward -0.3 is above -0.5; the padding must not count (M = 1).
    avg, cnt, pst = expertise_measures([[-0.3, 0.0, 0.0]], -0.5, mask=[[True, False, False]])
    assert (avg.tolist(), cnt.tolist(), pst.tolist()) == ([-0.3], [1.0], [-0.3])


def test_measures_of_ragged_lists():
    lists = [[[0.5, -0.5], []], [[1.0], np.array([0.2, 0.4, -0.3])]]
    avg, cnt, pst = measures_of(lists)
    assert avg.shape == (2, 2)
    np.testing.assert_allclose(avg, [[0.0, 0.0], [1.0, 0.1]], atol=1e-15)
    np.testing.assert_allclose(cnt, [[0.5, 0.0], [1.0, 2 / 3]], atol=1e-15)
    np.testing.assert_allclose(pst, [[0.25, 0.0], [1.0, 0.2]], atol=1e-15)
    _, cnt6, pst6 = measures_of(lists, 0.3)
    np.testing.assert_allclose(cnt6, [[0.5, 0.0], [1.0, 1 / 3]], atol=1e-15)
    np.testing.assert_allclose(pst6, [[0.25, 0.0], [1.0, 0.4 / 3]], atol=1e-15)


def test_measures_of_no_robots_and_no_fields():
    assert [v.shape for v in measures_of([])] == [(0, 0)] * 3
    assert [v.shape for v in measures_of([[], []])] == [(2, 0)] * 3


BAD_MEASURES = [
    (
        ([0.5, 1.5],),
        {},
        "rewards[1] must be a finite reward in [-1, 1] (the thesis: -1 <= tau <= 1), got 1.5",
    ),
    (
        ([[0.1, np.nan]],),
        {},
        "rewards[0, 1] must be a finite reward in [-1, 1] (the thesis: -1 <= tau <= 1), got nan",
    ),
    (
        ([-np.inf],),
        {},
        "rewards[0] must be a finite reward in [-1, 1] (the thesis: -1 <= tau <= 1), got -inf",
    ),
    (([0.1], float("nan")), {}, "delta must be finite, got nan"),
    (([0.1], "0"), {}, 'delta must be a finite real number, got "0"'),
    (([0.1], True), {}, "delta must be a finite real number, got true"),
    ((0.5,), {}, "rewards must have a last axis of M rewards, got 0.5"),
    ((["a"],), {}, 'rewards must be real numbers, got <U1 ["a"]'),
    (([True, False],), {}, "rewards must be real numbers, got bool [true,false]"),
    (([0.1, 0.2],), {"mask": [True]}, "mask shape (1,) does not match rewards shape (2,)"),
    (([0.1, 0.2],), {"mask": [1.0, 0.0]}, "mask must be booleans, got float64 [1.0,0.0]"),
    (
        ([0.1, 0.2, 3.0],),
        {"mask": [True, True, True]},
        "rewards[2] must be a finite reward in [-1, 1] (the thesis: -1 <= tau <= 1), got 3.0",
    ),
]


@pytest.mark.parametrize(("args", "kwargs", "message"), BAD_MEASURES)
def test_bad_measures_are_refused_naming_argument_index_and_value(args, kwargs, message):
    with pytest.raises(ExpertiseError, match=re.escape(message)):
        expertise_measures(*args, **kwargs)


def test_ragged_rewards_point_to_mask_and_measures_of():
    with pytest.raises(
        ExpertiseError,
        match=re.escape("rewards must be a rectangular array of numbers (use mask, or measures_of"),
    ):
        expertise_measures([[0.1], [0.2, 0.3]])


BAD_LISTS = [
    (
        [[[0.1], [0.2]], [[0.3]]],
        "lists[1] has 1 fields and lists[0] has 2: every robot needs the same fields",
    ),
    ([[[0.1, "x"]]], 'lists[0][0][1] must be a number, got "x"'),
    ([[[0.1], [0.3, 0.1, [0.5]]]], "lists[0][1][2] must be a number, got [0.5]"),
    (
        [[[0.1]], [[0.2, 2.0]]],
        "lists[1][0][1] must be a finite reward in [-1, 1] (the thesis: -1 <= tau <= 1), got 2.0",
    ),
    (
        [[[0.1]], [[0.2, None]]],
        "lists[1][0][1] must be a finite reward in [-1, 1] (the thesis: -1 <= tau <= 1), got nan",
    ),
    ([[0.5]], "lists[0][0] must be a sequence of rewards, got 0.5"),
    ([["0.5"]], 'lists[0][0] must be a sequence of rewards, got "0.5"'),
    (5, "lists must be a sequence (robots) of sequences (fields) of reward sequences, got 5"),
]


@pytest.mark.parametrize(("lists", "message"), BAD_LISTS)
def test_bad_reward_lists_are_refused_naming_the_position(lists, message):
    with pytest.raises(ExpertiseError, match=re.escape(message)):
        measures_of(lists)


# ----------------------------------------------------------------------------- score

# Computed by hand from SPEC.md §1's memberships and Table 5.2. Output sets over [0, 1]:
# E = tri(-0.25, 0, 0.25), D = tri(0, 0.25, 0.5), C = tri(0.25, 0.5, 0.75),
# B = tri(0.5, 0.75, 1), A = tri(0.75, 1, 1.25).
SCORE_CASES = [
    # All GD (avg >= 0.5, cnt, pst >= 0.75): only "GD GD GD -> A" fires, at 1. A on [0, 1]
    # is its rising edge on [0.75, 1]: a right triangle, centroid (0.75 + 1 + 1) / 3.
    ((1.0, 1.0, 1.0), 11 / 12),
    ((0.5, 0.75, 0.75), 11 / 12),
    # M = 0 gives (0, 0, 0): avg NM = 1, cnt BD = 1, pst BD = 1: "NM BD BD -> E" alone;
    # E on [0, 1] is its falling edge on [0, 0.25]: centroid (0 + 0 + 0.25) / 3.
    ((0.0, 0.0, 0.0), 1 / 12),
    ((-1.0, 0.0, 0.0), 1 / 12),  # "BD BD BD -> E"
    ((0.0, 0.5, 0.5), 0.5),  # "NM NM NM -> C": the whole symmetric triangle C
    ((-1.0, 0.0, 1.0), 0.25),  # "BD BD GD -> D"
    ((1.0, 1.0, 0.0), 0.75),  # "GD GD BD -> B"
    # Two rules at 0.5: pst = 0.375 is BD 0.5 and NM 0.5, so "GD GD NM -> A" and
    # "GD GD BD -> B" both fire at 0.5. The aggregate rises from 0 at 0.5 to 0.5 at
    # 0.625 (B's edge) and stays 0.5 to 1 (B clipped, then A clipped from 0.875).
    # Area 1/32 + 3/16 = 7/32; moment (1/32)(7/12) + (3/16)(13/16) = 131/768.
    ((0.5, 0.75, 0.375), (131 / 768) / (7 / 32)),  # = 131/168
    # Unequal strengths: avg 0.4 is GD 0.8, NM 0.2; cnt 0.5 is NM 1; pst 1 is GD 1:
    # "GD NM GD -> A" at 0.8, "NM NM GD -> B" at 0.2. Aggregate: B's edge 0 → 0.2 on
    # [0.5, 0.55], flat 0.2 to 0.8, A's edge 0.2 → 0.8 on [0.8, 0.95], flat 0.8 to 1.
    # Areas 0.005, 0.05, 0.075, 0.04 (sum 0.17); moments 0.005 * 1.6/3, 0.05 * 0.675,
    # 4 [u^3/3 - 0.375 u^2] from 0.8 to 0.95 = 0.06675, 0.04 * 0.975 (sum 853/6000).
    ((0.4, 0.5, 1.0), 853 / 1020),
]


@pytest.mark.parametrize(("point", "expected"), SCORE_CASES)
def test_score_by_hand(point, expected):
    got = expertise_score(*point)
    assert type(got) is float
    assert got == pytest.approx(expected, abs=1e-15)
    assert expertise_score(*(np.float64(x) for x in point)) == pytest.approx(expected, abs=1e-15)


def test_score_arrays_broadcast_and_match_the_scalars():
    pts = np.array([p for p, _ in SCORE_CASES])
    expected = np.array([e for _, e in SCORE_CASES])
    got = expertise_score(pts[:, 0], pts[:, 1], pts[:, 2])
    assert got.shape == (len(SCORE_CASES),)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)
    # Shapes broadcast: robots x fields from a column, a row and a scalar.
    grid = expertise_score(np.array([[1.0], [0.0]]), np.array([[1.0, 0.5]]), 1.0)
    assert grid.shape == (2, 2)
    np.testing.assert_allclose(grid[0], [11 / 12, 11 / 12], atol=1e-15)  # GD GD GD, GD NM GD: A
    assert grid[1, 1] == pytest.approx(expertise_score(0.0, 0.5, 1.0), abs=1e-15)


def test_small_and_large_batches_agree():
    rng = np.random.default_rng(5)
    a, c, p = rng.uniform(-1, 1, 40), rng.uniform(0, 1, 40), rng.uniform(0, 1, 40)
    big = expertise_score(a, c, p)  # numpy path
    small = np.concatenate(
        [expertise_score(a[i : i + 8], c[i : i + 8], p[i : i + 8]) for i in range(0, 40, 8)]
    )
    np.testing.assert_allclose(small, big, rtol=0, atol=1e-12)
    assert small.tolist() == [
        expertise_score(*x) for x in zip(a.tolist(), c.tolist(), p.tolist(), strict=True)
    ]


def test_inputs_outside_their_universes_are_clamped():
    # evaluate clamps to the universes: avg to [-1, 1], cnt and pst to [0, 1].
    assert expertise_score(0.3, 0.2, -0.5) == expertise_score(
        0.3, 0.2, 0.0
    )  # pst < 0 when delta < 0
    assert expertise_score(2.0, 1.5, 7.0) == expertise_score(1.0, 1.0, 1.0)
    assert expertise_score(-3.0, -1.0, 0.0) == expertise_score(-1.0, 0.0, 0.0)
    got = expertise_score(np.array([2.0, -0.5]), np.array([1.5, 0.5]), np.array([1.0, -0.1]))
    assert got.tolist() == [expertise_score(1.0, 1.0, 1.0), expertise_score(-0.5, 0.5, 0.0)]


def test_the_rule_base_inputs_are_matched_by_name_not_position():
    rb = briq.load_rulebase("expertise_ch5")
    perm = (2, 0, 1)  # inputs (pst, avg, cnt)
    shuffled = dataclasses.replace(
        rb,
        inputs=tuple(rb.inputs[i] for i in perm),
        rules=tuple(
            dataclasses.replace(r, antecedent=tuple(r.antecedent[i] for i in perm))
            for r in rb.rules
        ),
    )
    assert [v.name for v in shuffled.inputs] == ["pst", "avg", "cnt"]
    for point, expected in SCORE_CASES:
        assert expertise_score(*point, rulebase=shuffled) == pytest.approx(expected, abs=1e-15)
    assert expertise_score(
        *SCORE_CASES[-1][0], rulebase=briq.compile_rulebase(shuffled)
    ) == pytest.approx(853 / 1020, abs=1e-15)


def test_a_rule_base_without_avg_cnt_pst_is_refused():
    with pytest.raises(
        ExpertiseError,
        match=re.escape(
            "rule base 'reward_ch4' must have three inputs named avg, cnt, pst (in any order), got 2: dd, de"
        ),
    ):
        expertise_score(0.1, 0.2, 0.3, rulebase=briq.load_rulebase("reward_ch4"))
    rb = briq.load_rulebase("expertise_ch5")
    renamed = dataclasses.replace(
        rb, inputs=(*rb.inputs[:2], dataclasses.replace(rb.inputs[2], name="pos"))
    )
    with pytest.raises(ExpertiseError, match=re.escape("got 3: avg, cnt, pos")):
        expertise_score(0.1, 0.2, 0.3, rulebase=renamed)


BAD_SCORES = [
    ((float("nan"), 0.5, 0.5), "input 'avg' must be finite, got nan"),
    ((np.array([0.1, np.nan]), 0.5, 0.5), "input 'avg' must be finite, got nan at index (1,)"),
    (
        (0.5, np.array([[0.1], [np.inf]]), 0.5),
        "input 'cnt' must be finite, got inf at index (1, 0)",
    ),
    ((0.5, "a", 0.5), "input 'cnt' must be real numbers (int or float), got <U1 \"a\""),
    ((np.zeros(2), np.zeros(3), 0.0), "input shapes do not match (avg: (2,), cnt: (3,), pst: ())"),
]


@pytest.mark.parametrize(("args", "message"), BAD_SCORES)
def test_bad_score_inputs_are_refused(args, message):
    with pytest.raises(ExpertiseError, match=re.escape(message)):
        expertise_score(*args)


# ----------------------------------------------------------------------------- sharing


def test_weights_by_hand():
    assert sharing_weights([[1.0, 0.0], [3.0, 0.0]]).tolist() == [[0.25, 0.5], [0.75, 0.5]]
    assert sharing_weights([[2.0], [0.0], [2.0]]).tolist() == [[0.5], [0.0], [0.5]]
    assert sharing_weights([[0.7, 0.0]]).tolist() == [[1.0, 1.0]]  # one robot: all its own
    # Extremes: the smallest subnormal and scores whose sum overflows still give 1/2.
    assert sharing_weights([[5e-324], [5e-324]]).tolist() == [[0.5], [0.5]]
    assert sharing_weights([[1e308], [1e308]]).tolist() == [[0.5], [0.5]]
    assert sharing_weights(np.array([[1, 3]]).T).tolist() == [[0.25], [0.75]]  # integers


Q2 = np.array([[[[1.0, 0.0]]], [[[0.0, 4.0]]]])  # 2 robots, 1 field, 1 state, 2 actions


@pytest.mark.parametrize(
    ("scores", "shared"),
    [
        ([[0.25], [0.75]], [0.25, 3.0]),  # 0.25 * (1, 0) + 0.75 * (0, 4)
        ([[1.0], [3.0]], [0.25, 3.0]),  # only the ratio counts
        ([[0.5], [0.0]], [1.0, 0.0]),  # a zero score takes no part
        ([[0.0], [0.0]], [0.5, 2.0]),  # S^l = 0: equal weights, the plain mean
    ],
)
def test_share_two_robots_by_hand(scores, shared):
    out = share_knowledge(Q2, scores)
    assert out.shape == Q2.shape
    assert out.dtype == np.float64
    assert out[0, 0, 0].tolist() == shared
    assert out[1, 0, 0].tolist() == shared


def test_share_per_field_with_three_robots():
    q = np.zeros((3, 2, 1, 1))
    q[:, 0, 0, 0] = [3.0, 6.0, 9.0]
    q[:, 1, 0, 0] = [1.0, 2.0, 4.0]
    scores = [[1.0, 0.0], [1.0, 0.0], [2.0, 0.0]]  # field 0: 1/4, 1/4, 1/2; field 1: 1/3 each
    out = share_knowledge(q, scores)
    assert out[:, 0, 0, 0].tolist() == [3 / 4 + 6 / 4 + 9 / 2] * 3
    np.testing.assert_allclose(out[:, 1, 0, 0], [7 / 3] * 3, rtol=0, atol=1e-15)


def test_share_returns_a_new_read_only_table_and_keeps_its_arguments():
    q = Q2.copy()
    scores = np.array([[0.25], [0.75]])
    out = share_knowledge(q, scores)
    assert not out.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        out[0, 0, 0, 0] = 1.0
    assert not np.shares_memory(out, q)
    np.testing.assert_array_equal(q, Q2)
    assert scores.tolist() == [[0.25], [0.75]]
    ro = Q2.copy()
    ro.setflags(write=False)
    np.testing.assert_array_equal(share_knowledge(ro, scores), out)  # read-only q is fine
    np.testing.assert_array_equal(share_knowledge(Q2.astype(int), scores), out)  # so are integers


def test_one_robot_keeps_its_table_exactly():
    q = np.arange(12.0).reshape(1, 2, 3, 2) / 7
    for s in ([[0.3, 0.0]], [[0.0, 0.0]]):
        np.testing.assert_array_equal(share_knowledge(q, s), q)


BAD_SHARES = [
    (
        np.zeros((2, 1, 2)),
        [[1.0], [1.0]],
        "q must be 4-D (robots, fields, states, actions), got shape (2, 1, 2)",
    ),
    (
        Q2,
        [[1.0, 1.0]],
        "scores shape (1, 2) does not match q's (robots, fields) (2, 1) (q shape (2, 1, 1, 2))",
    ),
    (
        Q2,
        [1.0, 1.0],
        "scores shape (2,) does not match q's (robots, fields) (2, 1) (q shape (2, 1, 1, 2))",
    ),
    (Q2, [[1.0], [-0.5]], "scores[1, 0] must be a finite number >= 0, got -0.5"),
    (Q2, [[np.nan], [0.5]], "scores[0, 0] must be a finite number >= 0, got nan"),
    (Q2, [[0.5], [np.inf]], "scores[1, 0] must be a finite number >= 0, got inf"),
    (Q2, [["a"], ["b"]], 'scores must be real numbers, got <U1 [["a"],["b"]]'),
    (
        np.where(np.arange(2) == 1, np.nan, Q2),
        [[1.0], [1.0]],
        "q[0, 0, 0, 1] must be finite, got nan",
    ),
    # robot 1 has weight 0, its inf is still refused (0 * inf is NaN in the sum)
    (
        np.array([[[[1.0, 0.0]]], [[[0.0, np.inf]]]]),
        [[1.0], [0.0]],
        "q[1, 0, 0, 1] must be finite, got inf",
    ),
    (Q2 > 0, [[1.0], [1.0]], "q must be real numbers, got bool"),
    (
        np.zeros((0, 1, 1, 1)),
        np.zeros((0, 1)),
        "scores must have at least one robot, got shape (0, 1)",
    ),
]


@pytest.mark.parametrize(("q", "scores", "message"), BAD_SHARES)
def test_bad_shares_are_refused(q, scores, message):
    with pytest.raises(ExpertiseError, match=re.escape(message)):
        share_knowledge(q, scores)


@pytest.mark.parametrize(
    ("scores", "message"),
    [
        ([1.0, 2.0], "scores must be 2-D (robots, fields), got shape (2,)"),
        ([[0.1], [-1e-300]], "scores[1, 0] must be a finite number >= 0, got -1e-300"),
        (np.zeros((0, 3)), "scores must have at least one robot, got shape (0, 3)"),
    ],
)
def test_bad_weights_are_refused(scores, message):
    with pytest.raises(ExpertiseError, match=re.escape(message)):
        sharing_weights(scores)


def test_sharing_round_by_hand():
    # Robot 0 earned (1, 1): (avg, cnt, pst) = (1, 1, 1), score 11/12. Robot 1 earned
    # nothing: (0, 0, 0), score 1/12. Shared: (11/12) (12, 0) + (1/12) (0, 12) = (11, 1).
    q = np.array([[[[12.0, 0.0]]], [[[0.0, 12.0]]]])
    shared, scores = sharing_round(q, [[[1.0, 1.0]], [[]]])
    np.testing.assert_allclose(scores, [[11 / 12], [1 / 12]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(shared, [[[[11.0, 1.0]]]] * 2, rtol=0, atol=1e-13)
    # The same with delta above every reward: both robots (1, 0, 0) → "GD BD BD -> D", equal.
    shared6, scores6 = sharing_round(q, [[[1.0, 1.0]], [[1.0]]], delta=1.0)
    assert (
        scores6[0, 0] == scores6[1, 0] == pytest.approx(expertise_score(1.0, 0.0, 0.0), abs=1e-15)
    )
    np.testing.assert_allclose(shared6[0, 0, 0], [6.0, 6.0], rtol=0, atol=1e-13)


def test_sharing_round_refuses_reward_lists_of_other_robots_or_fields():
    with pytest.raises(
        ExpertiseError,
        match=re.escape(
            "rewards_lists has 1 robots x 1 fields but q's (robots, fields) are (2, 1) (q shape (2, 1, 1, 2))"
        ),
    ):
        sharing_round(Q2, [[[0.5]]])


def test_public_names_are_exported():
    import briq.agents

    for name in (
        "ExpertiseError",
        "expertise_measures",
        "expertise_score",
        "measures_of",
        "scores_of",
        "share_knowledge",
        "sharing_round",
        "sharing_weights",
    ):
        assert getattr(briq, name) is getattr(briq.agents, name) is globals()[name]
        assert name in briq.__all__


def test_scores_of_is_measures_then_scores():
    lists = [[[0.5, -0.2, 0.0, 0.9], []], [[1.0], [0.2, -0.4]]]
    avg, cnt, pst = measures_of(lists)
    np.testing.assert_array_equal(scores_of(lists), expertise_score(avg, cnt, pst))
    assert scores_of(lists).shape == (2, 2) and scores_of(lists)[0, 1] == pytest.approx(1 / 12)


def test_huge_scores_beside_a_field_of_zeros_give_equal_weights_not_nan():
    # Found by the hostile probe: 1e308 in one field made 0/0 in another.
    w = sharing_weights([[1e308, 0.0, 1.0], [1e308, 0.0, 1.0]])
    assert w.tolist() == [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]]
