"""FLL (fuzzylite) in and out, and loud refusals."""

import re

import pytest

import briq
from briq import FllError, from_fll, to_fll

FLL = """\
Engine: demo
InputVariable: x
  enabled: true
  range: 0.000 10.000
  lock-range: false
  term: low Ramp 5.000 0.000
  term: mid Triangle 2.000 5.000 8.000
  term: high Ramp 5.000 10.000
  term: odd Discrete 0.000 0.000 5.000 1.000 10.000 0.000
OutputVariable: y
  enabled: true
  range: 0.000 1.000
  lock-range: false
  aggregation: Maximum
  defuzzifier: Centroid 100
  default: 0.5
  lock-previous: false
  term: small Triangle 0.000 0.250 0.500
  term: large Trapezoid 0.500 0.750 1.000 1.000
RuleBlock: rules
  enabled: true
  conjunction: none
  disjunction: none
  implication: Minimum
  activation: General
  rule: if x is low then y is small
  rule: if x is high then y is large
"""


def test_reads_fll():
    rb = from_fll(FLL)
    x = rb.inputs[0]
    assert x.terms[0] == briq.Term("low", "lshoulder", (0.0, 5.0))
    assert x.terms[2] == briq.Term("high", "rshoulder", (5.0, 10.0))
    assert x.terms[3].shape == "points"
    assert rb.default == 0.5
    # x = 0: low = 1 only -> small (centroid 0.25)
    assert briq.evaluate(rb, 0.0) == pytest.approx(0.25, abs=1e-15)


def test_round_trip_of_the_shipped_rule_bases():
    for name in briq.SHIPPED:
        rb = briq.load_rulebase(name)
        back = from_fll(to_fll(rb))
        assert back.inputs == rb.inputs
        assert back.output == rb.output
        assert back.rules == rb.rules
        assert back.default == rb.default


REFUSALS = [
    (
        "implication: Minimum",
        "implication: AlgebraicProduct",
        "line 24: implication: AlgebraicProduct is not supported (Minimum)",
    ),
    (
        "aggregation: Maximum",
        "aggregation: AlgebraicSum",
        "line 14: aggregation: AlgebraicSum is not supported (Maximum)",
    ),
    (
        "defuzzifier: Centroid 100",
        "defuzzifier: Bisector 100",
        "line 15: defuzzifier: Bisector 100 is not supported (Centroid)",
    ),
    (
        "default: 0.5",
        "default: nan",
        "line 16: default: nan is not supported: give a number (briq never returns NaN)",
    ),
    (
        "if x is high then",
        "if x is high or x is mid then",
        "line 27: rule 'if x is high or x is mid then y is large': 'or' is not supported",
    ),
    (
        "if x is high then",
        "if x is very high then",
        "line 27: rule 'if x is very high then y is large': expected 'variable is term', got 'x is very high' (hedges are not supported)",
    ),
    (
        "then y is large",
        "then y is large with 0.5",
        "line 27: rule 'if x is high then y is large with 0.5': 'with' (a rule weight) is not supported",
    ),
    (
        "term: mid Triangle 2.000 5.000 8.000",
        "term: mid Gaussian 5.000 1.000",
        "line 7: term 'mid': term type 'Gaussian' is not supported",
    ),
    (
        "term: mid Triangle 2.000 5.000 8.000",
        "term: mid Triangle 2.000 5.000 8.000 0.5",
        "line 7: term 'mid': a height other than 1 is not supported",
    ),
    (
        "lock-previous: false",
        "lock-previous: true",
        "line 17: lock-previous: true is not supported",
    ),
    (
        "then y is large",
        "then z is large",
        "line 27: rule concludes 'z', which is not the output variable",
    ),
]


@pytest.mark.parametrize(("old", "new", "message"), REFUSALS)
def test_unrepresentable_constructs_are_refused_with_the_line(old, new, message):
    assert old in FLL
    with pytest.raises(FllError, match=re.escape(message)):
        from_fll(FLL.replace(old, new))


def test_degenerate_shoulders_are_written_as_discrete_points():
    rb = briq.RuleBase(
        "d",
        (briq.Variable("x", (0.0, 1.0), (briq.Term("lo", "lshoulder", (0.5, 0.5)),)),),
        briq.Variable("y", (0.0, 1.0), (briq.Term("a", "triangle", (0.0, 0.5, 1.0)),)),
        (briq.Rule(("lo",), "a"),),
        0.0,
    )
    text = to_fll(rb)
    assert "term: lo Discrete 0.5 1.0 0.5 0.0" in text
    back = from_fll(text)
    for x in (0.0, 0.5, 0.75):
        assert briq.evaluate(back, x) == briq.evaluate(rb, x)
