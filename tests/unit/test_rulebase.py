"""Rule-base specs: validation lists every problem; files get errors naming file and place."""

import json
import re

import pytest

import briq
from briq import (
    Rule,
    RuleBase,
    RuleBaseError,
    Term,
    Variable,
    rulebase_from_dict,
    rulebase_to_dict,
    validate,
)


def _good():
    x = Variable(
        "x", (0.0, 1.0), (Term("lo", "lshoulder", (0.2, 0.6)), Term("hi", "rshoulder", (0.4, 0.8)))
    )
    y = Variable(
        "y",
        (0.0, 1.0),
        (Term("a", "triangle", (0.0, 0.25, 0.5)), Term("b", "trapezoid", (0.4, 0.6, 0.8, 1.0))),
    )
    return RuleBase("t", (x,), y, (Rule(("lo",), "a"), Rule(("hi",), "b")), 0.5)


def test_a_valid_spec_has_no_problems_and_is_hashable():
    rb = _good()
    assert validate(rb) == []
    assert hash(rb) == hash(_good())
    assert rb == _good()


def test_validate_reports_every_problem_at_once():
    x = Variable(
        "x",
        (0.0, 1.0),
        (
            Term("lo", "lshoulder", (0.6, 0.2)),  # out of order
            Term("lo", "triangle", (0.1, 0.2)),  # duplicate name, wrong count
            Term("far", "triangle", (5.0, 6.0, 7.0)),  # outside the universe
            Term("odd", "blob", (1.0,)),  # unknown shape
        ),
    )
    y = Variable(
        "x", (1.0, 0.0), (Term("a", "triangle", (0.0, 0.5, 1.0)),)
    )  # duplicate var, bad universe
    rb = RuleBase(
        "bad",
        (x,),
        y,
        (Rule(("nope",), "a"), Rule(("lo", "lo"), "a"), Rule(("lo",), "zzz")),
        float("nan"),
    )
    problems = validate(rb)
    expected = [
        "input 0 'x' term 'lo': parameters must be in non-decreasing order, got (0.6, 0.2)",
        "input 0 'x': duplicate term name 'lo'",
        "input 0 'x' term 'lo': triangle expects 3 parameters, got 2: (0.1, 0.2)",
        "input 0 'x' term 'far': is zero everywhere on the universe [0.0, 1.0]",
        "input 0 'x' term 'odd': unknown shape 'blob' (expected one of lshoulder, rshoulder, triangle, trapezoid, points)",
        "output 'x': universe must be two finite numbers lo < hi, got [1.0,0.0]",
        "duplicate variable name 'x'",
        "default must be a finite number, got nan",
        "rule 1: input 'x' has no term 'nope' (expected one of lo, lo, far, odd)",
        "rule 2: has 2 antecedent terms but the rule base has 1 inputs",
        "rule 3: output 'x' has no term 'zzz' (expected one of a)",
    ]
    assert problems == expected


def test_points_terms_are_validated():
    v = Variable("x", (0.0, 1.0), (Term("p", "points", (0.0, 0.0, 0.5, 1.5, 1.0)),))
    rb = RuleBase("p", (v,), _good().output, (Rule(("p",), "a"),), 0.0)
    assert validate(rb) == [
        "input 0 'x' term 'p': points expects pairs x, mu (at least one), got 5 numbers"
    ]
    v = Variable("x", (0.0, 1.0), (Term("p", "points", (0.0, 0.0, 0.5, 1.5)),))
    rb = RuleBase("p", (v,), _good().output, (Rule(("p",), "a"),), 0.0)
    assert validate(rb) == ["input 0 'x' term 'p': membership values must lie in [0, 1], got 1.5"]


def test_dict_round_trip():
    rb = _good()
    assert rulebase_from_dict(rulebase_to_dict(rb)) == rb
    for name in briq.SHIPPED:
        shipped = briq.load_rulebase(name)
        assert rulebase_from_dict(json.loads(json.dumps(rulebase_to_dict(shipped)))) == shipped


def test_from_dict_names_missing_and_unknown_fields():
    d = rulebase_to_dict(_good())
    del d["output"]["universe"]
    d["inputs"][0]["terms"][0]["parms"] = [1]
    d["defualt"] = 1
    with pytest.raises(RuleBaseError) as info:
        rulebase_from_dict(d, source="mine.json")
    msg = str(info.value)
    assert msg.startswith("mine.json: 3 problems:")
    assert "rule base: unknown field 'defualt'" in msg
    assert "inputs[0] 'x'.terms[0]: unknown field 'parms' (expected name, params, shape)" in msg
    assert "output 'y': missing field 'universe'" in msg


def test_load_rulebase_errors_name_the_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text('name = "x"\ninputs = [\n', encoding="utf-8")
    with pytest.raises(RuleBaseError, match=re.escape(f"{p}: not valid TOML")):
        briq.load_rulebase(p)
    j = tmp_path / "nan.json"
    j.write_text('{"name": "x", "default": NaN}', encoding="utf-8")
    with pytest.raises(
        RuleBaseError, match=re.escape(f"{j}: NaN is not allowed (expected a finite number)")
    ):
        briq.load_rulebase(j)
    j.write_text('{"name": "x", "name": "y"}', encoding="utf-8")
    with pytest.raises(RuleBaseError, match=re.escape(f'{j}: duplicate key "name"')):
        briq.load_rulebase(j)
    j.write_text('{"name": "x",', encoding="utf-8")
    with pytest.raises(
        RuleBaseError,
        match=re.escape(f"{j}: not JSON: Expecting property name enclosed in double quotes"),
    ):
        briq.load_rulebase(j)
    with pytest.raises(
        RuleBaseError, match=re.escape("missing.fcl: cannot read: No such file or directory")
    ):
        briq.load_rulebase("missing.fcl")
    with pytest.raises(RuleBaseError, match="not a shipped rule base"):
        briq.load_rulebase("reward_ch9")


def test_load_user_files_in_every_format(tmp_path):
    rb = briq.load_rulebase("reward_ch5")
    (tmp_path / "r.json").write_text(json.dumps(rulebase_to_dict(rb)), encoding="utf-8")
    (tmp_path / "r.fcl").write_text(briq.to_fcl(rb), encoding="utf-8")
    (tmp_path / "r.fll").write_text(briq.to_fll(rb), encoding="utf-8")
    assert briq.load_rulebase(tmp_path / "r.json") == rb
    for suffix in ("fcl", "fll"):
        other = briq.load_rulebase(tmp_path / f"r.{suffix}")
        assert other.rules == rb.rules
        assert briq.evaluate(other, 30.0, -40.0) == briq.evaluate(rb, 30.0, -40.0)


def test_more_than_max_overlap_output_terms_above_zero_together_are_refused():
    # The exact centroid compiles each overlap into its 2^k subsets: 13 together would
    # take seconds, 30 for ever. Side by side, 30 are fine.
    import copy

    from briq.fuzzy.rulebase import MAX_OVERLAP, rulebase_from_dict, rulebase_to_dict

    base = rulebase_to_dict(briq.load_rulebase("reward_ch4"))

    def with_terms(params):
        d = copy.deepcopy(base)
        d["output"]["terms"] = [
            {"name": f"T{i}", "shape": "triangle", "params": p} for i, p in enumerate(params)
        ]
        d["rules"] = [[r[0], r[1], f"T{k % len(params)}"] for k, r in enumerate(d["rules"])]
        return d

    n = MAX_OVERLAP + 1
    stacked = [[-1.0, -0.9 + 1.8 * i / n, 1.0] for i in range(n)]
    with pytest.raises(briq.RuleBaseError, match=f"more than {MAX_OVERLAP} terms overlap \\({n} "):
        rulebase_from_dict(with_terms(stacked))
    rulebase_from_dict(with_terms(stacked[:MAX_OVERLAP]))
    side = [[-1 + 2 * i / 30, -1 + 2 * (i + 0.5) / 30, -1 + 2 * (i + 1) / 30] for i in range(30)]
    briq.compile_rulebase(rulebase_from_dict(with_terms(side)))
