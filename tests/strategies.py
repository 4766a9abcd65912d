"""Hypothesis strategies: generated, valid rule bases and inputs for them."""

from __future__ import annotations

import itertools

from hypothesis import assume
from hypothesis import strategies as st

from briq.fuzzy.rulebase import Rule, RuleBase, Term, Variable, validate

# Dyadic grid values keep generated breakpoints exact and often coincident (edges!).
grid = st.integers(-40, 40).map(lambda k: k / 4.0)


gap = st.integers(2, 12).map(lambda k: k / 4.0)


@st.composite
def _xs(draw, k: int, smooth: bool, lo: float, hi: float):
    """k sorted breakpoints near [lo, hi]; smooth: at least 0.5 apart (no vertical edge)."""
    near = st.integers(int(4 * lo) - 2, int(4 * hi) + 2).map(lambda k: k / 4.0)
    if not smooth:
        return sorted(draw(st.lists(near, min_size=k, max_size=k)))
    x = draw(near)
    out = [x]
    for _ in range(k - 1):
        x += draw(gap)
        out.append(x)
    return out


@st.composite
def terms(draw, name: str, lo: float, hi: float, smooth: bool = False):
    shape = draw(st.sampled_from(["lshoulder", "rshoulder", "triangle", "trapezoid", "points"]))
    n = {"lshoulder": 2, "rshoulder": 2, "triangle": 3, "trapezoid": 4}.get(shape)
    if n is None:
        k = draw(st.integers(1, 5))
        xs = draw(_xs(k, smooth, lo, hi))
        mus = draw(st.lists(st.sampled_from([0.0, 0.25, 0.5, 0.75, 1.0]), min_size=k, max_size=k))
        params = tuple(v for pair in zip(xs, mus, strict=True) for v in pair)
    else:
        params = tuple(draw(_xs(n, smooth, lo, hi)))
    return Term(name, shape, params)


@st.composite
def variables(draw, name: str, smooth: bool = False):
    lo = draw(st.integers(-10, 5).map(float))
    hi = lo + draw(st.integers(1, 10).map(float))
    n = draw(st.integers(1, 4))
    ts = tuple(draw(terms(f"T{j}", lo, hi, smooth)) for j in range(n))
    return Variable(name, (lo, hi), ts)


@st.composite
def rulebases(draw, max_inputs: int = 3, smooth: bool = False, dont_care: bool = True):
    n_in = draw(st.integers(1, max_inputs))
    ins = tuple(draw(variables(f"x{i}", smooth)) for i in range(n_in))
    out = draw(variables("y", smooth))
    combos = list(itertools.product(*[[t.name for t in v.terms] for v in ins]))
    chosen = draw(st.lists(st.sampled_from(combos), min_size=1, max_size=min(12, len(combos) * 2)))
    rules = []
    for c in chosen:
        ante = tuple(
            None if dont_care and len(c) > 1 and draw(st.booleans()) and k == 0 else t
            for k, t in enumerate(c)
        )
        rules.append(Rule(ante, draw(st.sampled_from([t.name for t in out.terms]))))
    default = draw(st.sampled_from([out.universe[0], 0.5 * (out.universe[0] + out.universe[1])]))
    rb = RuleBase("gen", ins, out, tuple(rules), default)
    assume(not validate(rb))
    return rb


@st.composite
def inputs_for(draw, rb: RuleBase):
    """One input per variable, mostly inside its universe, sometimes on a grid point or outside."""
    xs = []
    for v in rb.inputs:
        lo, hi = v.universe
        xs.append(
            draw(
                st.one_of(
                    grid,
                    st.floats(lo - 1.0, hi + 1.0, allow_nan=False),
                )
            )
        )
    return tuple(xs)
