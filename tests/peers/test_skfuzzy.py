"""Differential: scikit-fuzzy's defuzz(..., 'centroid') on the same aggregate.

skfuzzy integrates the piecewise-linear interpolant of its samples exactly, so on
the aggregate's own breakpoints it must give the exact centroid too.
"""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import briq
from briq.testing.strategies import inputs_for, rulebases
from tests.peers.conftest import require
from tests.reference import aggregate_breakpoints, exact_centroid

skfuzzy = require("skfuzzy")


def _sampled_at_breakpoints(rb, xs):
    x, y = [], []
    for (x0, y0), (x1, y1) in aggregate_breakpoints(rb, xs):
        x += [float(x0), float(x1)]
        y += [float(y0), float(y1)]
    return np.array(x), np.array(y)


@pytest.mark.peer
@pytest.mark.parametrize(
    ("name", "xs"),
    [
        ("reward_ch4", (30.0, -40.0)),
        ("reward_ch5", (-12.0, 41.0)),
        ("expertise_ch5", (0.3, 0.6, 0.2)),
    ],
)
def test_shipped_examples_agree_with_skfuzzy(name, xs):
    rb = briq.load_rulebase(name)
    x, y = _sampled_at_breakpoints(rb, xs)
    assert briq.evaluate(rb, *xs) == pytest.approx(skfuzzy.defuzz(x, y, "centroid"), abs=1e-12)


@pytest.mark.peer
@given(data=st.data())
def test_generated_aggregates_agree_with_skfuzzy(data):
    rb = data.draw(rulebases())
    xs = data.draw(inputs_for(rb))
    assume(exact_centroid(rb, xs) is not None)  # skfuzzy has no answer for an empty aggregate
    x, y = _sampled_at_breakpoints(rb, xs)
    # skfuzzy divides the moment by max(area, eps): below eps its centroid is not one
    # (a sliver clipped at 5.6e-45 gave -1.3e-29 for a true -0.5).
    area = float(np.sum((x[1::2] - x[::2]) * (y[::2] + y[1::2]) / 2))
    assume(area >= np.finfo(float).eps)
    width = rb.output.universe[1] - rb.output.universe[0]
    assert abs(briq.evaluate(rb, *xs) - skfuzzy.defuzz(x, y, "centroid")) <= 1e-12 * width


@pytest.mark.peer
def test_skfuzzy_dense_universe_converges_to_briq():
    rb = briq.load_rulebase("reward_ch4")
    lv = dict(briq.explain(rb, 30.0, -40.0).levels)
    u = np.linspace(-1, 1, 200_001)
    agg = np.zeros_like(u)
    for t in rb.output.terms:
        agg = np.fmax(agg, np.fmin(lv[t.name], skfuzzy.trimf(u, list(t.params))))
    assert skfuzzy.defuzz(u, agg, "centroid") == pytest.approx(-241 / 410, abs=1e-9)
