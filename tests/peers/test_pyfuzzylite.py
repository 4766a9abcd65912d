"""Differential: briq's exact centroid against pyfuzzylite's Centroid(10000) on the same FLL."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import briq
from briq.testing.strategies import rulebases
from tests.peers.conftest import require

fl = require("fuzzylite")


def _engine(rb):
    return fl.FllImporter().from_string(briq.to_fll(rb))


def _fuzzylite(engine, xs):
    for iv, x in zip(engine.input_variables, xs, strict=True):
        iv.value = np.asarray(x, dtype=float)
    engine.process()
    return np.atleast_1d(np.asarray(engine.output_variables[0].value, dtype=float))


@pytest.mark.peer
@pytest.mark.parametrize("name", briq.SHIPPED)
def test_shipped_rule_bases_agree_with_pyfuzzylite(name):
    rb = briq.load_rulebase(name)
    rng = np.random.default_rng(20150101)
    xs = [rng.uniform(v.universe[0], v.universe[1], 400) for v in rb.inputs]
    theirs = _fuzzylite(_engine(rb), xs)
    ours = briq.evaluate(rb, *xs)
    # pyfuzzylite integrates by the midpoint rule: ~3e-8 here (measured), far inside 1e-6.
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-6)


@pytest.mark.peer
@settings(max_examples=300, deadline=None)
@given(rb=rulebases(smooth=True), seed=st.integers(0, 2**32 - 1))
def test_generated_rule_bases_agree_with_pyfuzzylite(rb, seed):
    rng = np.random.default_rng(seed)
    xs = [rng.uniform(v.universe[0], v.universe[1], 8) for v in rb.inputs]
    theirs = _fuzzylite(_engine(rb), xs)
    width = rb.output.universe[1] - rb.output.universe[0]
    # Same function: fuzzylite's Centroid(10000) is the midpoint rule that briq's
    # resolution=10000 reproduces, so the two agree to rounding.
    sampled = briq.evaluate(rb, *xs, resolution=10_000)
    np.testing.assert_allclose(sampled, theirs, rtol=0, atol=1e-12 * width)
    # Exact against sampled: the midpoint error grows as the aggregate's area shrinks
    # (measured: 1e-5 for a clip level of 0.003 on a 0.5-wide term in a universe of 8),
    # so 1e-6 is asserted where some rule fires at 0.1 or more.
    ours = briq.evaluate(rb, *xs)
    strong = briq.firing_strengths(rb, *xs).max(axis=0) >= 0.1
    np.testing.assert_allclose(ours[strong], theirs[strong], rtol=0, atol=1e-6 * width)
