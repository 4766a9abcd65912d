"""One test per fixed bug."""

import numpy as np

import briq
from briq import Rule, RuleBase, Term, Variable


def test_rounding_never_makes_a_rule_fire_outside_its_support():
    # Found by the pyfuzzylite differential test: the batched path once summed slope
    # segments, and 1 - 0.75 * (4/3) = 5.6e-17 made tri(0, 0.5, 1.25) "fire" at 1.5,
    # so the batch returned 0.25 where nothing fires (the default, 0).
    x = Variable("x0", (0.0, 2.0), (Term("T2", "triangle", (0.0, 0.5, 1.25)),))
    y = Variable("y", (0.0, 1.0), (Term("T0", "lshoulder", (0.0, 0.5)),))
    rb = RuleBase("gen", (x,), y, (Rule(("T2",), "T0"),), 0.0)
    u = np.array([1.25, 1.5, 1.9, 2.0])
    np.testing.assert_array_equal(briq.firing_strengths(rb, u), np.zeros((1, 4)))
    np.testing.assert_array_equal(briq.evaluate(rb, u), np.zeros(4))
    assert [briq.evaluate(rb, float(v)) for v in u] == [0.0] * 4


def test_an_output_whose_terms_have_no_area_returns_the_default():
    # Found by hypothesis: a spike triangle(0, 0, 0) compiles to no pieces at all, and
    # compiling crashed on max() of an empty sequence.
    x = Variable("x0", (0.0, 1.0), (Term("T0", "lshoulder", (0.0, 0.25)),))
    y = Variable("y", (-1.0, 1.0), (Term("T0", "triangle", (0.0, 0.0, 0.0)),))
    rb = RuleBase("spike", (x,), y, (Rule(("T0",), "T0"),), -1.0)
    assert briq.evaluate(rb, 0.0) == -1.0
    np.testing.assert_array_equal(briq.evaluate(rb, np.array([0.0, 0.5])), [-1.0, -1.0])
    assert briq.explain(rb, 0.0).empty is True
