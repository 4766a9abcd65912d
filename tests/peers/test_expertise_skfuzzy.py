"""Differential: the expertise score (Table 5.2, eq. 5.19–5.21) against scikit-fuzzy.

The scikit-fuzzy model is built here from SPEC.md §1's numbers and Table 5.2 as the
SPEC prints it, not from briq's TOML: it checks ``expertise_score`` end to end (the
shipped data, the name mapping, the inference) independently of tests/reference.py.
"""

import numpy as np
import pytest

from briq.agents.expertise import expertise_measures, expertise_score
from tests.peers.conftest import require

fuzz = require("skfuzzy")

# Table 5.2 as SPEC.md §4 prints it: (avg, cnt, pst) with g/n/b = GD/NM/BD -> output.
TABLE_5_2 = """
ggg A  ggn A  ggb B  gng A  gnn B  gnb C  gbg B  gbn C  gbb D
ngg A  ngn B  ngb C  nng B  nnn C  nnb D  nbg C  nbn D  nbb E
bgg C  bgn C  bgb D  bng C  bnn D  bnb E  bbg D  bbn E  bbb E
"""
RULES = [(key, out) for key, out in zip(*[iter(TABLE_5_2.split())] * 2, strict=True)]

# Universes sampled every H: every breakpoint of SPEC.md §1 (multiples of 0.25) is a sample.
H = 1e-4
U_AVG = np.linspace(-1.0, 1.0, 20_001)
U_UNIT = np.linspace(0.0, 1.0, 10_001)
IN_SETS = {
    "avg": (
        U_AVG,
        {
            "b": fuzz.trapmf(U_AVG, [-1.0, -1.0, -0.5, 0.0]),  # L(-0.5, 0)
            "n": fuzz.trimf(U_AVG, [-0.5, 0.0, 0.5]),
            "g": fuzz.trapmf(U_AVG, [0.0, 0.5, 1.0, 1.0]),  # R(0, 0.5)
        },
    ),
}
for _name in ("cnt", "pst"):
    IN_SETS[_name] = (
        U_UNIT,
        {
            "b": fuzz.trapmf(U_UNIT, [0.0, 0.0, 0.25, 0.5]),  # L(0.25, 0.5)
            "n": fuzz.trimf(U_UNIT, [0.25, 0.5, 0.75]),
            "g": fuzz.trapmf(U_UNIT, [0.5, 0.75, 1.0, 1.0]),  # R(0.5, 0.75)
        },
    )
OUT_SETS = {
    name: fuzz.trimf(U_UNIT, [c - 0.25, c, c + 0.25])
    for name, c in zip("EDCBA", (0.0, 0.25, 0.5, 0.75, 1.0), strict=True)
}

# Tolerance. skfuzzy's centroid integrates the straight-line interpolant of the samples
# exactly, so the only error is in the grid cells that contain a kink of the aggregate
# off the grid: a clip point (a rule's level meeting an edge) or two clipped sets
# crossing. Edges have slope 0 or ±4, so in such a cell the interpolant is off by at
# most 8 H / 4 over a width H: area and moment (u <= 1) errors of at most 2 H^2 each,
# for at most 14 kinks (2 clip points per output set, 4 crossings). Some rule always
# fires at >= 0.5 (each input has a term >= 0.5 and the table has every combination),
# so the area is >= 3/32 (E or A clipped at 0.5, inside [0, 1]). The centroid is then
# off by at most 2 * 28 H^2 / (3/32 - 28 H^2) < 600 H^2 = 6e-6.
TOL = 600 * H * H


def skfuzzy_score(avg, cnt, pst, rules=RULES):
    mu = {
        name: {t: fuzz.interp_membership(u, m, x) for t, m in sets.items()}
        for (name, (u, sets)), x in zip(IN_SETS.items(), (avg, cnt, pst), strict=True)
    }
    agg = np.zeros_like(U_UNIT)
    for (a, c, p), out in rules:
        w = min(mu["avg"][a], mu["cnt"][c], mu["pst"][p])  # AND = min
        agg = np.fmax(agg, np.fmin(w, OUT_SETS[out]))  # clip, then max
    return float(fuzz.defuzz(U_UNIT, agg, "centroid"))


def _points():
    rng = np.random.default_rng(5_2015)
    uniform = np.column_stack(
        [rng.uniform(-1, 1, 30), rng.uniform(0, 1, 30), rng.uniform(0, 1, 30)]
    )
    # Measures of reward lists: cnt a fraction k/M, pst <= cnt, as sharing sees them.
    lists = [rng.uniform(-1, 1, rng.integers(0, 40)).tolist() for _ in range(14)]
    measured = np.array([expertise_measures(r) for r in lists])
    hand = np.array(
        [
            (1.0, 1.0, 1.0),
            (0.0, 0.0, 0.0),
            (0.5, 0.75, 0.375),
            (0.4, 0.5, 1.0),
            (0.25, 0.5, 0.5),
            (-0.25, 0.25, 0.75),
        ]
    )
    return np.vstack([uniform, measured, hand])


@pytest.mark.peer
def test_expertise_score_agrees_with_skfuzzy():
    pts = _points()
    assert len(pts) == 50
    assert len(RULES) == 27
    theirs = np.array([skfuzzy_score(*p) for p in pts.tolist()])
    batch = expertise_score(pts[:, 0], pts[:, 1], pts[:, 2])
    scalar = np.array([expertise_score(*p) for p in pts.tolist()])
    np.testing.assert_allclose(batch, theirs, rtol=0, atol=TOL)
    np.testing.assert_allclose(scalar, theirs, rtol=0, atol=TOL)
    # The bound is not idle: one consequent changed ("GD GD BD": B -> C) is far outside it.
    changed = [(k, "C" if k == "ggb" else out) for k, out in RULES]
    assert (
        abs(skfuzzy_score(0.5, 0.75, 0.375, changed) - expertise_score(0.5, 0.75, 0.375))
        > 1000 * TOL
    )
