"""A slow, exact reference for Mamdani max–min + centroid, in rational arithmetic.

Deliberately a *different* algorithm from briq's: it does not use inclusion–
exclusion. It collects every breakpoint of the aggregate (the terms' points, the
clip points, every pairwise crossing of the clipped terms inside each interval),
then integrates the aggregate, linear between consecutive breakpoints, with
``fractions.Fraction``: the result is the exact centroid of the float inputs.
"""

from __future__ import annotations

import itertools
from fractions import Fraction as F

from briq.fuzzy.rulebase import RuleBase


def mu_left(points, x):
    """Left-continuous value of a point list at x (constant beyond the ends)."""
    if x <= points[0][0]:
        return points[0][1]
    for (x0, y0), (x1, y1) in itertools.pairwise(points):
        if x0 < x <= x1:
            return y1 if x == x1 else y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    return points[-1][1]


def _pts(term):
    return [(F(x), F(y)) for x, y in term.points()]


def levels(rb: RuleBase, inputs):
    """Clip level of each output term, exactly, after clamping the inputs."""
    mus = []
    for v, x in zip(rb.inputs, inputs, strict=True):
        x = min(max(F(x), F(v.universe[0])), F(v.universe[1]))
        mus.append({t.name: mu_left(_pts(t), x) for t in v.terms})
    out = {t.name: F(0) for t in rb.output.terms}
    for r in rb.rules:
        w = min(mus[i][t] for i, t in enumerate(r.antecedent) if t is not None)
        out[r.consequent] = max(out[r.consequent], w)
    return out


def _line_on(points, a, b):
    """The term as a line y0 + s (u - a) on the open interval (a, b)."""
    t1, t2 = a + (b - a) / 3, a + 2 * (b - a) / 3
    y1, y2 = mu_left(points, t1), mu_left(points, t2)
    s = (y2 - y1) / (t2 - t1)
    return y1 - s * (t1 - a), s


def aggregate_breakpoints(rb: RuleBase, inputs):
    """[(x, g(x+)), (x', g(x'-)), ...]: the aggregate as linear segments, exactly."""
    lv = levels(rb, inputs)
    terms = [(lv[t.name], _pts(t)) for t in rb.output.terms]
    lo, hi = F(rb.output.universe[0]), F(rb.output.universe[1])
    cuts = sorted({lo, hi} | {x for _, p in terms for x, _ in p if lo < x < hi})
    segs = []
    for a, b in itertools.pairwise(cuts):
        fns = []  # each clipped term on (a, b) is min(L, line): two linear functions
        for L, p in terms:
            y0, s = _line_on(p, a, b)
            fns.append((L, y0, s))
        lines = [(L, F(0)) for L, _, _ in fns] + [(y0, s) for _, y0, s in fns]
        xs = {a, b}
        for (ya, sa), (yb, sb) in itertools.combinations(lines, 2):
            if sa != sb:
                xc = a + (yb - ya) / (sa - sb)
                if a < xc < b:
                    xs.add(xc)
        xs = sorted(xs)

        def g(u, fns=fns, a=a):
            return max(min(L, y0 + s * (u - a)) for L, y0, s in fns)

        for p, q in itertools.pairwise(xs):
            t1, t2 = p + (q - p) / 3, p + 2 * (q - p) / 3
            g1, g2 = g(t1), g(t2)
            s = (g2 - g1) / (t2 - t1)
            segs.append(((p, g1 - s * (t1 - p)), (q, g2 + s * (q - t2))))
    return segs


def exact_centroid(rb: RuleBase, inputs):
    """The exact centroid as a Fraction, or None when the aggregate is empty."""
    num = den = F(0)
    for (x0, y0), (x1, y1) in aggregate_breakpoints(rb, inputs):
        h = x1 - x0
        den += h * (y0 + y1) / 2
        num += h * (y0 * (2 * x0 + x1) + y1 * (x0 + 2 * x1)) / 6
    if den == 0:
        return None
    return num / den


def reference_evaluate(rb: RuleBase, inputs) -> float:
    c = exact_centroid(rb, inputs)
    return float(rb.default) if c is None else float(c)
