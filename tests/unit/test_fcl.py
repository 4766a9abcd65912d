"""FCL (IEC 61131-7) in and out: the subset briq represents, and loud refusals."""

import re

import pytest

import briq
from briq import FclError, from_fcl, to_fcl

TIPPER = """
(* The classic tipper, jFuzzyLogic style: dialect shapes, comments, ACCU in DEFUZZIFY *)
FUNCTION_BLOCK tipper

VAR_INPUT
    service : REAL;
    food : REAL;
END_VAR

VAR_OUTPUT
    tip : REAL;
END_VAR

FUZZIFY service
    TERM poor := (0, 1) (4, 0) ;
    TERM good := (1, 0) (4,1) (6,1) (9,0);
    TERM excellent := (6, 0) (9, 1);
END_FUZZIFY

FUZZIFY food
    TERM rancid := (0, 1) (1, 1) (3,0) ;
    TERM delicious := (7,0) (9,1);
END_FUZZIFY

DEFUZZIFY tip
    TERM cheap := trian 0 5 10;
    TERM average := trian 10 15 20;
    TERM generous := trape 20 25 27 30;
    METHOD : COG;        // center of gravity
    ACCU : MAX;
    DEFAULT := 0;
    RANGE := (0 .. 30);
END_DEFUZZIFY

RULEBLOCK No1
    AND : MIN;
    OR : MAX;
    ACT : MIN;
    RULE 1 : IF service IS poor AND food IS rancid THEN tip IS cheap;
    RULE 2 : IF service IS good THEN tip IS average;
    RULE 3 : IF service IS excellent AND food IS delicious THEN tip IS generous;
END_RULEBLOCK

END_FUNCTION_BLOCK
"""


def test_reads_a_jfuzzylogic_style_file():
    rb = from_fcl(TIPPER)
    assert rb.name == "tipper"
    assert [v.name for v in rb.inputs] == ["service", "food"]
    assert rb.inputs[0].universe == (0.0, 9.0)  # no RANGE: the span of the points
    assert rb.output.universe == (0.0, 30.0)
    assert rb.output.terms[0] == briq.Term("cheap", "triangle", (0.0, 5.0, 10.0))
    assert rb.output.terms[2] == briq.Term("generous", "trapezoid", (20.0, 25.0, 27.0, 30.0))
    assert rb.rules[1] == briq.Rule(("good", None), "average")  # food not in the rule
    # service = 5 (good = 1), food = 5 (neither): only rule 2 fires -> average's centre 15.
    assert briq.evaluate(rb, 5.0, 5.0) == pytest.approx(15.0, abs=1e-12)


def test_round_trip_of_the_shipped_rule_bases_is_exact():
    for name in briq.SHIPPED:
        rb = briq.load_rulebase(name)
        back = from_fcl(to_fcl(rb))
        assert back.rules == rb.rules
        assert back.default == rb.default
        for v, w in zip((*rb.inputs, rb.output), (*back.inputs, back.output), strict=True):
            assert v.universe == w.universe
            assert [t.points() for t in v.terms] == [t.points() for t in w.terms]


def test_written_fcl_is_the_standard_form():
    text = to_fcl(briq.load_rulebase("reward_ch4"))
    assert text.startswith("FUNCTION_BLOCK reward_ch4\n")
    assert "    TERM VB := (-50.0, 1.0) (-25.0, 0.0);\n" in text
    assert "    RANGE := (-1.0 .. 1.0);\n" in text
    assert "    RULE 1 : IF dd IS VG AND de IS VG THEN reward IS VG;\n" in text
    assert "    RULE 25 : IF dd IS VB AND de IS VB THEN reward IS NM;\n" in text
    for line in ("METHOD : COG;", "AND : MIN;", "ACT : MIN;", "ACCU : MAX;", "DEFAULT := 0.0;"):
        assert f"    {line}\n" in text
    assert text.endswith("END_RULEBLOCK\nEND_FUNCTION_BLOCK\n")


def _replace(old: str, new: str) -> str:
    assert old in TIPPER
    return TIPPER.replace(old, new)


REFUSALS = [
    (
        _replace("METHOD : COG;", "METHOD : MOM;"),
        "line 29: METHOD : MOM is not supported (briq implements METHOD : COG)",
    ),
    (
        _replace("AND : MIN;", "AND : PROD;"),
        "line 36: AND : PROD is not supported (briq implements AND : MIN)",
    ),
    (
        _replace("ACT : MIN;", "ACT : PROD;"),
        "line 38: ACT : PROD is not supported (briq implements ACT : MIN)",
    ),
    (
        _replace("ACCU : MAX;", "ACCU : BSUM;"),
        "line 30: ACCU : BSUM is not supported (briq implements ACCU : MAX)",
    ),
    (
        _replace("IF service IS good THEN", "IF service IS good OR food IS rancid THEN"),
        "line 40: rule 2: OR in a rule is not supported (write two rules)",
    ),
    (
        _replace("IF service IS good THEN", "IF service IS NOT good THEN"),
        "line 40: rule 2: NOT is not supported",
    ),
    (
        _replace("THEN tip IS average;", "THEN tip IS average WITH 0.5;"),
        "line 40: rule 2: WITH weights are not supported",
    ),
    (
        _replace("IF service IS good THEN", "IF service IS very good THEN"),
        "line 40: rule 2: hedge 'very' before 'good' is not supported",
    ),
    (
        _replace("DEFAULT := 0;", "DEFAULT := NC;"),
        "line 31: DEFAULT := NC (keep the last value) is not supported",
    ),
    (
        _replace("TERM cheap := trian 0 5 10;", "TERM cheap := 5;"),
        "line 26: term 'cheap': unsupported term definition a number (a singleton)",
    ),
    (
        _replace("TERM cheap := trian 0 5 10;", "TERM cheap := gauss 5 2;"),
        "line 26: term 'cheap': unsupported term definition 'gauss'",
    ),
    (
        _replace("IF service IS good THEN", "IF (service IS good) THEN"),
        "line 40: rule 2: parentheses in a condition are not supported",
    ),
    (
        _replace("food : REAL;", "food : INT;"),
        "line 7: variable 'food': only type REAL is supported, got 'INT'",
    ),
    (
        _replace("END_FUNCTION_BLOCK", ""),
        "expected a section or END_FUNCTION_BLOCK, got the end of the text",
    ),
    (
        _replace("(* The classic", "(* The classic (unclosed").replace(
            "style: dialect shapes, comments, ACCU in DEFUZZIFY *)", ""
        ),
        "line 2: comment '(*' is never closed",
    ),
    (_replace("tip IS generous", "tip IS lavish"), "rule 3: output 'tip' has no term 'lavish'"),
]


@pytest.mark.parametrize(("text", "message"), REFUSALS)
def test_unrepresentable_constructs_are_refused_with_the_line(text, message):
    with pytest.raises(FclError, match=re.escape(message)):
        from_fcl(text, source="tip.fcl")


def test_error_names_the_source():
    with pytest.raises(
        FclError, match=re.escape("tip.fcl: line 1: expected FUNCTION_BLOCK, got 'FUNCTION'")
    ):
        from_fcl("FUNCTION BLOCK x", source="tip.fcl")


def test_two_outputs_are_refused():
    text = _replace("    tip : REAL;\n", "    tip : REAL;\n    tip2 : REAL;\n")
    with pytest.raises(FclError, match=re.escape("briq needs exactly one output variable, got 2")):
        from_fcl(text)
