"""The three shipped rule bases hold the thesis' tables cell by cell (SPEC.md §1)."""

import pytest

import briq

ORDER = ["VG", "GD", "NM", "BD", "VB"]
TABLE_4_1 = {
    "VG": "VG GD NM BD VB",
    "GD": "GD NM NM BD VB",
    "NM": "VB BD NM NM NM",
    "BD": "BD BD NM NM NM",
    "VB": "VB BD NM NM NM",
}
TABLE_5_1 = {
    "VG": "A B C D E",
    "GD": "B C C D E",
    "NM": "C C C C C",
    "BD": "E D C C C",
    "VB": "E D C C C",
}
TABLE_5_2 = (
    "ggg A  ggn A  ggb B  gng A  gnn B  gnb C  gbg B  gbn C  gbb D "
    "ngg A  ngn B  ngb C  nng B  nnn C  nnb D  nbg C  nbn D  nbb E "
    "bgg C  bgn C  bgb D  bng C  bnn D  bnb E  bbg D  bbn E  bbb E"
)


def _rule_map(rb):
    out = {}
    for r in rb.rules:
        assert r.antecedent not in out, f"duplicate antecedent {r.antecedent}"
        out[r.antecedent] = r.consequent
    return out


def _cells_2d(table):
    return [
        ((dd, de), out)
        for dd, row in table.items()
        for de, out in zip(ORDER, row.split(), strict=True)
    ]


@pytest.mark.parametrize(("cell", "expected"), _cells_2d(TABLE_4_1))
def test_table_4_1(cell, expected):
    assert _rule_map(briq.load_rulebase("reward_ch4"))[cell] == expected


@pytest.mark.parametrize(("cell", "expected"), _cells_2d(TABLE_5_1))
def test_table_5_1(cell, expected):
    assert _rule_map(briq.load_rulebase("reward_ch5"))[cell] == expected


_G = {"g": "GD", "n": "NM", "b": "BD"}
_T52 = TABLE_5_2.split()


@pytest.mark.parametrize(
    ("cell", "expected"),
    [(tuple(_G[c] for c in k), o) for k, o in zip(_T52[0::2], _T52[1::2], strict=True)],
)
def test_table_5_2(cell, expected):
    assert _rule_map(briq.load_rulebase("expertise_ch5"))[cell] == expected


@pytest.mark.parametrize(
    ("name", "n_rules"), [("reward_ch4", 25), ("reward_ch5", 25), ("expertise_ch5", 27)]
)
def test_rule_counts_and_input_order(name, n_rules):
    rb = briq.load_rulebase(name)
    assert len(rb.rules) == n_rules
    expected_inputs = ("avg", "cnt", "pst") if name == "expertise_ch5" else ("dd", "de")
    assert tuple(v.name for v in rb.inputs) == expected_inputs
    assert briq.validate(rb) == []


def test_default_membership_functions_are_those_of_spec_section_1():
    rb = briq.load_rulebase("reward_ch4")
    dist = {t.name: (t.shape, t.params) for t in rb.inputs[0].terms}
    assert dist == {
        "VB": ("lshoulder", (-50.0, -25.0)),
        "BD": ("triangle", (-50.0, -25.0, 0.0)),
        "NM": ("triangle", (-25.0, 0.0, 25.0)),
        "GD": ("triangle", (0.0, 25.0, 50.0)),
        "VG": ("rshoulder", (25.0, 50.0)),
    }
    assert rb.inputs[0].universe == rb.inputs[1].universe == (-100.0, 100.0)
    assert rb.output.universe == (-1.0, 1.0)
    out = {t.name: t.params for t in rb.output.terms}
    assert out == {
        "VB": (-1.5, -1.0, -0.5),
        "BD": (-1.0, -0.5, 0.0),
        "NM": (-0.5, 0.0, 0.5),
        "GD": (0.0, 0.5, 1.0),
        "VG": (0.5, 1.0, 1.5),
    }
    ex = briq.load_rulebase("expertise_ch5")
    assert {t.name: t.params for t in ex.output.terms} == {
        "E": (-0.25, 0.0, 0.25),
        "D": (0.0, 0.25, 0.5),
        "C": (0.25, 0.5, 0.75),
        "B": (0.5, 0.75, 1.0),
        "A": (0.75, 1.0, 1.25),
    }
    assert {t.name: (t.shape, t.params) for t in ex.inputs[0].terms} == {
        "BD": ("lshoulder", (-0.5, 0.0)),
        "NM": ("triangle", (-0.5, 0.0, 0.5)),
        "GD": ("rshoulder", (0.0, 0.5)),
    }
    for v in ex.inputs[1:]:
        assert v.universe == (0.0, 1.0)
        assert {t.name: (t.shape, t.params) for t in v.terms} == {
            "BD": ("lshoulder", (0.25, 0.5)),
            "NM": ("triangle", (0.25, 0.5, 0.75)),
            "GD": ("rshoulder", (0.5, 0.75)),
        }
