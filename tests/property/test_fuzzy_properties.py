"""Properties of the fuzzy core that a wrong implementation cannot pass."""

import math

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

import briq
from briq import Rule, RuleBase, Term, Variable
from briq.testing.strategies import grid, inputs_for, rulebases
from tests.reference import exact_centroid, levels, reference_evaluate

finite = st.floats(-1e6, 1e6, allow_nan=False)
params3 = st.lists(grid, min_size=3, max_size=3).map(sorted)


@given(u=st.floats(allow_nan=False), p=st.lists(grid, min_size=4, max_size=4).map(sorted))
def test_memberships_lie_in_unit_interval_and_match_their_point_lists(u, p):
    a, b, c, d = p
    for shape, params, value in (
        ("lshoulder", (a, b), briq.l_shoulder(u, a, b)),
        ("rshoulder", (a, b), briq.r_shoulder(u, a, b)),
        ("triangle", (a, b, c), briq.triangle(u, a, b, c)),
        ("trapezoid", (a, b, c, d), briq.trapezoid(u, a, b, c, d)),
    ):
        assert 0.0 <= value <= 1.0
        # Differential: the closed form equals the FCL point list of the same term.
        assert abs(value - briq.evaluate_points(Term("t", shape, params).points(), u)) <= 1e-15


@given(p=params3, u=st.lists(finite, min_size=1, max_size=20))
def test_membership_arrays_equal_scalar_calls(p, u):
    arr = briq.triangle(np.array(u), *p)
    assert arr.tolist() == [briq.triangle(x, *p) for x in u]


@given(p=params3, u=finite)
def test_trapezoid_with_equal_shoulders_is_the_triangle(p, u):
    a, b, c = p
    assert briq.trapezoid(u, a, b, b, c) == briq.triangle(u, a, b, c)


@given(data=st.data())
def test_output_lies_in_the_output_universe_or_is_the_default(data):
    rb = data.draw(rulebases())
    xs = data.draw(inputs_for(rb))
    out = briq.evaluate(rb, *xs)
    lo, hi = rb.output.universe
    assert lo <= out <= hi
    e = briq.explain(rb, *xs)
    assert e.output == out
    assert e.empty == (exact_centroid(rb, xs) is None)
    if e.empty:
        assert out == rb.default


@given(data=st.data())
def test_batched_equals_the_scalar_loop(data):
    rb = data.draw(rulebases())
    rows = data.draw(st.lists(inputs_for(rb), min_size=1, max_size=30))
    cols = [np.array(c) for c in zip(*rows, strict=True)]
    batch = briq.evaluate(rb, *cols)
    loop = np.array([briq.evaluate(rb, *r) for r in rows])
    width = rb.output.universe[1] - rb.output.universe[0]
    np.testing.assert_allclose(batch, loop, rtol=0, atol=1e-12 * width)
    w = briq.firing_strengths(rb, *cols)
    for k, r in enumerate(rows):
        np.testing.assert_array_equal(w[:, k], briq.explain(rb, *r).strengths)


@given(data=st.data())
def test_sampled_centroid_converges_to_the_exact_one(data):
    rb = data.draw(rulebases(smooth=True))
    xs = data.draw(inputs_for(rb))
    lv = levels(rb, xs)
    assume(max(lv.values()) >= 0.1)
    exact = briq.evaluate(rb, *xs)
    width = rb.output.universe[1] - rb.output.universe[0]
    # No vertical edges: the midpoint rule's error shrinks like 1/n^2.
    assert abs(briq.evaluate(rb, *xs, resolution=1000) - exact) <= 1e-3 * width
    assert abs(briq.evaluate(rb, *xs, resolution=100_000) - exact) <= 1e-7 * width


@given(data=st.data())
def test_rule_order_does_not_matter(data):
    rb = data.draw(rulebases())
    assume(len(rb.rules) >= 2)
    i, j = data.draw(
        st.tuples(st.integers(0, len(rb.rules) - 1), st.integers(0, len(rb.rules) - 1))
    )
    rules = list(rb.rules)
    rules[i], rules[j] = rules[j], rules[i]
    swapped = RuleBase(rb.name, rb.inputs, rb.output, tuple(rules), rb.default)
    xs = data.draw(inputs_for(rb))
    assert briq.evaluate(swapped, *xs) == briq.evaluate(rb, *xs)


@given(
    centre=st.integers(-20, 20).map(lambda k: k / 4),
    half=st.integers(1, 8).map(lambda k: k / 4),
    n_terms=st.integers(1, 4),
    xs=st.lists(st.floats(-2, 2), min_size=3, max_size=3),
)
def test_identical_symmetric_output_terms_give_the_centre(centre, half, n_terms, xs):
    x = Variable(
        "x",
        (-1.0, 1.0),
        (Term("a", "triangle", (-1.0, -0.5, 0.5)), Term("b", "rshoulder", (0.0, 1.0))),
    )
    y = Variable(
        "y",
        (centre - 5.0, centre + 5.0),
        tuple(
            Term(f"t{j}", "triangle", (centre - half, centre, centre + half))
            for j in range(n_terms)
        ),
    )
    rules = tuple(Rule((n,), f"t{k % n_terms}") for k, n in enumerate(["a", "b", "a"]))
    rb = RuleBase("sym", (x,), y, rules, centre - 5.0)
    for v in xs:
        out = briq.evaluate(rb, v)
        if not briq.explain(rb, v).empty:
            assert math.isclose(out, centre, abs_tol=1e-12)


@given(data=st.data())
def test_fcl_and_fll_round_trips_evaluate_identically(data):
    rb = data.draw(rulebases())
    xs = data.draw(inputs_for(rb))
    out = briq.evaluate(rb, *xs)
    assert briq.evaluate(briq.from_fcl(briq.to_fcl(rb)), *xs) == out
    assert briq.evaluate(briq.from_fll(briq.to_fll(rb)), *xs) == out
    assert briq.rulebase_from_dict(briq.rulebase_to_dict(rb)) == rb


@given(data=st.data(), smooth=st.booleans())
def test_scalar_path_equals_the_batch_path_and_both_the_reference(data, smooth):
    rb = data.draw(rulebases(smooth=smooth))
    xs = tuple(float(x) for x in data.draw(inputs_for(rb)))
    width = rb.output.universe[1] - rb.output.universe[0]
    scalar = briq.evaluate(rb, *xs)  # finite Python floats: the scalar path
    batch = briq.evaluate(rb, *(np.array([x]) for x in xs))[0]  # arrays: the numpy path
    # Two orders of the same closed forms: 2.3e-15 x width at most over 60 000 examples
    # (measured); 1e-13 leaves room without letting a wrong piece or level through.
    assert abs(scalar - batch) <= 1e-13 * width
    # A true clip level below ~1e-16 (an input within rounding of a term's zero) is
    # rounded to 0 by design (see _Fuzzifier), where the rational reference still sees a
    # sliver of aggregate with its own centroid: about 0.1 % of the drawn examples.
    assume(not any(0 < v < 1e-12 for v in levels(rb, xs).values()))
    want = reference_evaluate(rb, xs)
    assert abs(scalar - want) <= 1e-12 * width
    assert abs(batch - want) <= 1e-12 * width
