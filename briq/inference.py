"""Mamdani max–min inference with an exact centroid (eq. 2.6, 2.10–2.12, 4.6–4.8).

Rule k fires with ``w_k = min_i μ_i(x_i)`` (AND = min, eq. 2.10); its output set
is clipped at ``w_k`` (implication = min, eq. 2.11); the aggregate is the
pointwise max over the rules (eq. 2.11); the crisp output is the centroid
``∫u μ(u) du / ∫μ(u) du`` over the output universe (eq. 2.12).

**Exact centroid.** The aggregate ``max_j min(L_j, μ_j(u))`` (``L_j`` the largest
strength of the rules concluding term j) is piecewise linear. On each elementary
interval between the output terms' breakpoints every μ_j is a line ``f_j``, and by
inclusion–exclusion ``max_j c_j = Σ_{T≠∅} (−1)^{|T|+1} min_{j∈T} c_j``, where
``min_{j∈T} c_j = min(min_{j∈T} L_j, min_{j∈T} f_j)``. The lower envelope
``min_{j∈T} f_j`` does not depend on the inputs, so it is split into linear
*pieces* once, at compile time; at run time each piece needs one clip point,
where the line meets the level. Both integrals then have closed forms: no
sampling, no sorting, and the same arithmetic for one input or a million.

**Inputs** outside a universe are clamped to it (a sensor that overshoots the
universe counts as its edge); NaN or ±inf raise :class:`InferenceError`.

**Empty aggregate.** When no rule fires (all ``w_k = 0``) the centroid does not
exist: :func:`evaluate` returns the rule base's declared ``default`` and
:func:`explain` reports ``empty=True``. Never NaN.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import overload

import numpy as np
import numpy.typing as npt

from briq.rulebase import RuleBase, Term, check

FloatArray = npt.NDArray[np.float64]
_CHUNK = 8192
_FLAT_INV_SLOPE = 1e300  # a flat piece as an almost vertical clip: see _piece_integrals


class InferenceError(ValueError):
    """Inputs that inference cannot take: wrong count, NaN, ±inf, unequal shapes."""


def _left_value(pts: Sequence[tuple[float, float]], x: float) -> float:
    """μ(x) of a point list, left-continuous (the value just left of a vertical edge)."""
    xs = [p[0] for p in pts]
    i = bisect.bisect_left(xs, x)
    if i == 0:
        return pts[0][1]
    if i == len(pts):
        return pts[-1][1]
    (x0, y0), (x1, y1) = pts[i - 1], pts[i]
    if x == x1:
        return y1
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


def _right_value(pts: Sequence[tuple[float, float]], x: float) -> float:
    """The limit of μ from the right at x."""
    xs = [p[0] for p in pts]
    i = bisect.bisect_right(xs, x)
    if i == 0:
        return pts[0][1]
    if i == len(pts):
        return pts[-1][1]
    (x0, y0), (x1, y1) = pts[i - 1], pts[i]
    if x == x0:
        return y0
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


def evaluate_points(pts: Sequence[tuple[float, float]], u: float) -> float:
    """μ(u) of an FCL point list: linear between points, constant beyond, left-continuous."""
    return _left_value(pts, float(u))


class _Fuzzifier:
    """One input variable compiled to interval tables: μ_j(u) = y0[j,m] + s[j,m](u − x0[m])."""

    __slots__ = ("active", "hi", "lo", "n_terms", "s", "x0", "x0_list", "xs", "xs_list", "y0")

    def __init__(self, terms: Sequence[Term], universe: tuple[float, float]) -> None:
        self.lo, self.hi = float(universe[0]), float(universe[1])
        pts = [[(float(x), float(y)) for x, y in t.points()] for t in terms]
        xs = sorted({x for p in pts for x, _ in p})
        self.n_terms = len(terms)
        n_int = len(xs) + 1
        y0 = np.zeros((len(terms), n_int))
        s = np.zeros((len(terms), n_int))
        x0 = np.zeros(n_int)
        for j, p in enumerate(pts):
            y0[j, 0] = p[0][1]
            y0[j, -1] = p[-1][1]
            for m in range(1, len(xs)):
                a, b = xs[m - 1], xs[m]
                ya, yb = _right_value(p, a), _left_value(p, b)
                x0[m] = a
                y0[j, m] = ya
                s[j, m] = (yb - ya) / (b - a)
        self.xs = np.asarray(xs)
        self.y0, self.s, self.x0 = y0, s, x0
        for arr in (self.xs, self.y0, self.s, self.x0):
            arr.setflags(write=False)
        self.xs_list = xs
        self.x0_list = x0.tolist()
        self.active = [
            [(j, float(y0[j, m]), float(s[j, m])) for j in range(len(terms)) if y0[j, m] or s[j, m]]
            for m in range(n_int)
        ]

    def scalar(self, u: float) -> list[float]:
        u = min(max(u, self.lo), self.hi)
        m = bisect.bisect_left(self.xs_list, u)
        mu = [0.0] * self.n_terms
        dx = u - self.x0_list[m]
        for j, y, sl in self.active[m]:
            mu[j] = min(max(y + sl * dx, 0.0), 1.0)
        return mu

    def batch(self, u: FloatArray) -> FloatArray:
        u = np.clip(u, self.lo, self.hi)
        m = np.searchsorted(self.xs, u, side="left")
        mu = self.y0[:, m] + self.s[:, m] * (u - self.x0[m])
        return np.clip(mu, 0.0, 1.0, out=mu)


def _lines_min_pieces(
    lines: Sequence[tuple[float, float]], x0: float, x1: float
) -> list[tuple[float, float, float, float]]:
    """Split min_j (y_j + s_j (u − x0)) on [x0, x1] into pieces (x0', x1', y0', s)."""
    cuts = {x0, x1}
    for (ya, sa), (yb, sb) in itertools.combinations(lines, 2):
        if sa != sb:
            xc = x0 + (yb - ya) / (sa - sb)
            if x0 < xc < x1:
                cuts.add(xc)
    pts = sorted(cuts)
    out = []
    for a, b in itertools.pairwise(pts):
        mid = 0.5 * (a + b) - x0
        y, sl = min(lines, key=lambda ln: ln[0] + ln[1] * mid)
        out.append((a, b, y + sl * (a - x0), sl))
    return out


class CompiledRuleBase:
    """A validated rule base compiled to read-only float64 tables for the hot path.

    Build it with :func:`compile_rulebase`; pass it wherever a :class:`RuleBase` is
    accepted to skip the compile cache look-up.
    """

    __slots__ = (
        "default",
        "fuzzifiers",
        "has_dont_care",
        "out_hi",
        "out_lo",
        "p_momsign",
        "p_sign",
        "p_subset",
        "p_w",
        "p_x0",
        "p_invb",
        "p_b",
        "p_y0",
        "piece_list",
        "rule_ante",
        "rule_by_key",
        "rule_out",
        "shift",
        "spec",
        "subsets",
        "n_out",
    )

    def __init__(self, rb: RuleBase) -> None:
        check(rb)
        self.spec = rb
        self.default = float(rb.default)
        self.fuzzifiers = tuple(_Fuzzifier(v.terms, v.universe) for v in rb.inputs)
        self.has_dont_care = tuple(
            any(r.antecedent[i] is None for r in rb.rules) for i in range(len(rb.inputs))
        )
        ante = np.array(
            [
                [
                    v.term_index(t) if t is not None else len(v.terms)
                    for v, t in zip(rb.inputs, r.antecedent, strict=True)
                ]
                for r in rb.rules
            ],
            dtype=np.intp,
        ).reshape(len(rb.rules), len(rb.inputs))
        self.rule_ante = ante
        self.rule_out = np.array([rb.output.term_index(r.consequent) for r in rb.rules], dtype=np.intp)
        by_key: dict[tuple[int, ...], list[tuple[int, int]]] = {}
        for k, row in enumerate(ante.tolist()):
            key = tuple(-1 if t == len(v.terms) else t for t, v in zip(row, rb.inputs, strict=True))
            by_key.setdefault(key, []).append((k, int(self.rule_out[k])))
        self.rule_by_key = by_key
        self.n_out = len(rb.output.terms)
        self._compile_output(rb)
        for arr in (self.rule_ante, self.rule_out):
            arr.setflags(write=False)

    def _compile_output(self, rb: RuleBase) -> None:
        lo, hi = float(rb.output.universe[0]), float(rb.output.universe[1])
        self.out_lo, self.out_hi = lo, hi
        self.shift = 0.5 * (lo + hi)
        fz = _Fuzzifier(rb.output.terms, (lo, hi))
        cuts = sorted({lo, hi, *(x for x in fz.xs_list if lo < x < hi)})
        subsets: dict[tuple[int, ...], int] = {}
        pieces: list[tuple[int, float, float, float, float, int]] = []
        for a, b in itertools.pairwise(cuts):
            m = bisect.bisect_left(fz.xs_list, b)  # the interval (a, b] of the table
            lines = {j: (y + sl * (a - fz.x0_list[m]), sl) for j, y, sl in fz.active[m]}
            for r in range(1, len(lines) + 1):
                for subset in itertools.combinations(sorted(lines), r):
                    sign = 1 if r % 2 else -1
                    sid = subsets.setdefault(subset, len(subsets))
                    for pa, pb, y, sl in _lines_min_pieces([lines[j] for j in subset], a, b):
                        pieces.append((sid, pa - self.shift, pb - self.shift, y, sl, sign))
        self.subsets = tuple(subsets)
        # Canonical form: slope >= 0 (a falling piece is mirrored, u -> -u, moment negated).
        sid_l, x0_l, w_l, y0_l, b_l, sign_l, ms_l = [], [], [], [], [], [], []
        for sid, pa, pb, y, sl, sign in pieces:
            if sl < 0:
                pa, pb, y, sl, ms = -pb, -pa, y + sl * (pb - pa), -sl, -1
            else:
                ms = 1
            sid_l.append(sid)
            x0_l.append(pa)
            w_l.append(pb - pa)
            y0_l.append(y)
            b_l.append(sl)
            sign_l.append(sign)
            ms_l.append(ms)
        self.p_subset = np.array(sid_l, dtype=np.intp)
        self.p_x0 = np.array(x0_l)
        self.p_w = np.array(w_l)
        self.p_y0 = np.array(y0_l)
        self.p_b = np.array(b_l)
        self.p_invb = np.array([1.0 / v if v > 0 else _FLAT_INV_SLOPE for v in b_l])
        self.p_sign = np.array(sign_l, dtype=np.float64)
        self.p_momsign = np.array([s * m for s, m in zip(sign_l, ms_l, strict=True)], dtype=np.float64)
        for arr in (self.p_subset, self.p_x0, self.p_w, self.p_y0, self.p_b, self.p_invb,
                    self.p_sign, self.p_momsign):
            arr.setflags(write=False)
        self.piece_list = [
            (self.subsets[s], x0, w, y0, b, ib, sg, ms)
            for s, x0, w, y0, b, ib, sg, ms in zip(
                sid_l, x0_l, w_l, y0_l, b_l, self.p_invb.tolist(), sign_l,
                self.p_momsign.tolist(), strict=True,
            )
        ]

    # ------------------------------------------------------------------ scalar path

    def scalar_levels(self, xs: Sequence[float]) -> tuple[list[list[float]], list[float]]:
        mus = [f.scalar(x) for f, x in zip(self.fuzzifiers, xs, strict=True)]
        levels = [0.0] * self.n_out
        choices = []
        for mu, dc in zip(mus, self.has_dont_care, strict=True):
            nz = [(j, v) for j, v in enumerate(mu) if v > 0.0]
            if dc:
                nz.append((-1, 1.0))
            choices.append(nz)
        by_key = self.rule_by_key
        for combo in itertools.product(*choices):
            hit = by_key.get(tuple(j for j, _ in combo))
            if hit:
                w = min(v for _, v in combo)
                for _, o in hit:
                    if w > levels[o]:
                        levels[o] = w
        return mus, levels

    def scalar_centroid(self, levels: Sequence[float]) -> tuple[float, bool]:
        if max(levels) <= 0.0:
            return self.default, True
        sub_level: dict[tuple[int, ...], float] = {}
        den = num = 0.0
        for subset, x0, w, y0, b, ib, sg, ms in self.piece_list:
            lv = sub_level.get(subset)
            if lv is None:
                lv = sub_level[subset] = min(levels[j] for j in subset)
            if lv <= 0.0:
                continue
            h = min(max((lv - y0) * ib, 0.0), w)
            a_line = h * (y0 + 0.5 * b * h)
            m_line = x0 * a_line + h * h * (0.5 * y0 + b * h / 3.0)
            r = w - h
            a_flat = lv * r
            m_flat = a_flat * (x0 + w - 0.5 * r)
            den += sg * (a_line + a_flat)
            num += ms * (m_line + m_flat)
        if not den > 0.0:
            return self.default, True
        return min(max(self.shift + num / den, self.out_lo), self.out_hi), False

    # ------------------------------------------------------------------ batched path

    def batch_strengths(self, xs: Sequence[FloatArray]) -> FloatArray:
        w: FloatArray | None = None
        for i, (f, x) in enumerate(zip(self.fuzzifiers, xs, strict=True)):
            mu = f.batch(x)
            if self.has_dont_care[i]:
                mu = np.vstack([mu, np.ones((1, mu.shape[1]))])
            sel = mu[self.rule_ante[:, i]]
            w = sel if w is None else np.minimum(w, sel, out=w)
        if w is None:  # unreachable: validation requires at least one input
            raise InferenceError("rule base has no inputs")
        return w

    def batch_levels(self, w: FloatArray) -> FloatArray:
        levels = np.zeros((self.n_out, w.shape[1]))
        for j in range(self.n_out):
            idx = np.flatnonzero(self.rule_out == j)
            if idx.size:
                levels[j] = w[idx].max(axis=0)
        return levels

    def batch_centroid(self, levels: FloatArray) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
        sub = np.empty((len(self.subsets), levels.shape[1]))
        for s, subset in enumerate(self.subsets):
            sub[s] = levels[subset[0]] if len(subset) == 1 else levels[list(subset)].min(axis=0)
        lv = sub[self.p_subset]
        x0, w = self.p_x0[:, None], self.p_w[:, None]
        y0, b = self.p_y0[:, None], self.p_b[:, None]
        h = np.clip((lv - y0) * self.p_invb[:, None], 0.0, w)
        a_line = h * (y0 + 0.5 * b * h)
        m_line = x0 * a_line + h * h * (0.5 * y0 + b * h / 3.0)
        r = w - h
        a_flat = lv * r
        m_flat = a_flat * (x0 + w - 0.5 * r)
        den = self.p_sign @ (a_line + a_flat)
        num = self.p_momsign @ (m_line + m_flat)
        empty = ~(den > 0.0) | (levels.max(axis=0) <= 0.0)
        safe = np.where(empty, 1.0, den)
        out = np.clip(self.shift + num / safe, self.out_lo, self.out_hi)
        out[empty] = self.default
        return out, empty

    def sampled_centroid(self, levels: FloatArray, resolution: int) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
        lo, hi = self.out_lo, self.out_hi
        dx = (hi - lo) / resolution
        u = lo + (np.arange(resolution) + 0.5) * dx
        mu = _Fuzzifier(self.spec.output.terms, (lo, hi)).batch(u)  # (J, n)
        agg = np.max(np.minimum(levels[:, :, None], mu[:, None, :]), axis=0)  # (N, n)
        den = agg.sum(axis=1)
        empty = ~(den > 0.0)
        out = np.where(empty, self.default, (agg @ u) / np.where(empty, 1.0, den))
        return np.clip(out, lo, hi), empty


@lru_cache(maxsize=64)
def _compile_cached(rb: RuleBase) -> CompiledRuleBase:
    return CompiledRuleBase(rb)


def compile_rulebase(rb: RuleBase | CompiledRuleBase) -> CompiledRuleBase:
    """Validate and compile a rule base (memoised on the frozen spec)."""
    if isinstance(rb, CompiledRuleBase):
        return rb
    return _compile_cached(rb)


def _prepare(
    crb: CompiledRuleBase, inputs: Sequence[npt.ArrayLike]
) -> tuple[list[float] | None, list[FloatArray], tuple[int, ...]]:
    names = [v.name for v in crb.spec.inputs]
    if len(inputs) != len(names):
        raise InferenceError(
            f"rule base {crb.spec.name!r} takes {len(names)} inputs ({', '.join(names)}), "
            f"got {len(inputs)}"
        )
    if all(isinstance(x, float | int) and not isinstance(x, bool) for x in inputs):
        vals = [float(x) for x in inputs]  # type: ignore[arg-type]
        for n, v in zip(names, vals, strict=True):
            if not np.isfinite(v):
                raise InferenceError(f"input {n!r} must be finite, got {v!r}")
        return vals, [], ()
    try:
        arrs = np.broadcast_arrays(*[np.asarray(x, dtype=np.float64) for x in inputs])
    except ValueError as exc:
        shapes = ", ".join(f"{n}: {np.shape(x)}" for n, x in zip(names, inputs, strict=True))
        raise InferenceError(f"input shapes do not match ({shapes})") from exc
    shape = arrs[0].shape
    if shape == ():
        vals = [float(a) for a in arrs]
        for n, v in zip(names, vals, strict=True):
            if not np.isfinite(v):
                raise InferenceError(f"input {n!r} must be finite, got {v!r}")
        return vals, [], ()
    flat = [np.ascontiguousarray(a).reshape(-1) for a in arrs]
    for n, a in zip(names, flat, strict=True):
        bad = ~np.isfinite(a)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            idx = np.unravel_index(i, shape)
            raise InferenceError(
                f"input {n!r} must be finite, got {float(a[i])!r} at index {tuple(int(k) for k in idx)}"
            )
    return None, flat, shape


@overload
def evaluate(rb: RuleBase | CompiledRuleBase, *inputs: float, resolution: int | None = None) -> float: ...
@overload
def evaluate(
    rb: RuleBase | CompiledRuleBase, *inputs: npt.ArrayLike, resolution: int | None = None
) -> float | FloatArray: ...
def evaluate(
    rb: RuleBase | CompiledRuleBase, *inputs: npt.ArrayLike, resolution: int | None = None
) -> float | FloatArray:
    """Crisp output of the rule base: scalars in → float out, arrays in → array out.

    Args:
        rb: the rule base (or its compiled form).
        *inputs: one value (or equal-shaped/broadcastable arrays) per input variable,
            in the rule base's input order; clamped to each universe.
        resolution: ``None`` (default) for the exact centroid; an integer n for the
            midpoint-rule centroid over n samples of the output universe (what
            fuzzylite's ``Centroid(n)`` computes), for comparison.

    Returns the rule base's ``default`` where no rule fires.

    >>> from briq import load_rulebase
    >>> round(evaluate(load_rulebase("reward_ch4"), 0.0, 0.0), 12)
    0.0
    """
    crb = compile_rulebase(rb)
    if resolution is not None and (isinstance(resolution, bool) or not isinstance(resolution, int)
                                   or resolution < 1):
        raise InferenceError(f"resolution must be a positive integer or None, got {resolution!r}")
    scalars, flat, shape = _prepare(crb, inputs)
    if scalars is not None:
        if resolution is None:
            _, levels = crb.scalar_levels(scalars)
            return crb.scalar_centroid(levels)[0]
        flat = [np.array([v]) for v in scalars]
        shape = ()
    n = flat[0].size
    out = np.empty(n)
    step = _CHUNK if resolution is None else max(1, 2**20 // resolution)
    for i in range(0, n, step):
        part = [a[i : i + step] for a in flat]
        levels = crb.batch_levels(crb.batch_strengths(part))
        if resolution is None:
            out[i : i + step] = crb.batch_centroid(levels)[0]
        else:
            out[i : i + step] = crb.sampled_centroid(levels, resolution)[0]
    if shape == ():
        return float(out[0])
    return out.reshape(shape)


def firing_strengths(rb: RuleBase | CompiledRuleBase, *inputs: npt.ArrayLike) -> FloatArray:
    """Per-rule strengths w_k (eq. 2.10): shape (n_rules,) for scalars, (n_rules, *shape) batched."""
    crb = compile_rulebase(rb)
    scalars, flat, shape = _prepare(crb, inputs)
    if scalars is not None:
        flat = [np.array([v]) for v in scalars]
        return crb.batch_strengths(flat)[:, 0].copy()
    return crb.batch_strengths(flat).reshape((len(crb.spec.rules), *shape))


@dataclass(frozen=True, slots=True)
class Explanation:
    """Why an output came out: every intermediate value of one evaluation.

    Attributes:
        inputs: the inputs after clamping to their universes.
        memberships: per input variable, (term, μ) for each of its terms.
        strengths: w_k of every rule, in rule order.
        fired: indices (0-based) of the rules with w_k > 0.
        levels: (output term, clip level L_j) for each output term.
        output: the crisp output (the default when ``empty``).
        empty: True when no rule fired and the default was returned.
    """

    inputs: tuple[float, ...]
    memberships: tuple[tuple[tuple[str, float], ...], ...]
    strengths: tuple[float, ...]
    fired: tuple[int, ...]
    levels: tuple[tuple[str, float], ...]
    output: float
    empty: bool


def explain(rb: RuleBase | CompiledRuleBase, *inputs: float) -> Explanation:
    """Evaluate scalar inputs and return every intermediate value (see :class:`Explanation`)."""
    crb = compile_rulebase(rb)
    scalars, _, _ = _prepare(crb, inputs)
    if scalars is None:
        raise InferenceError("explain takes one scalar per input; use firing_strengths for arrays")
    spec = crb.spec
    mus, levels = crb.scalar_levels(scalars)
    strengths = []
    for r in spec.rules:
        w = 1.0
        for i, (v, t) in enumerate(zip(spec.inputs, r.antecedent, strict=True)):
            if t is not None:
                w = min(w, mus[i][v.term_index(t)])
        strengths.append(w)
    out, empty = crb.scalar_centroid(levels)
    return Explanation(
        inputs=tuple(min(max(x, f.lo), f.hi) for x, f in zip(scalars, crb.fuzzifiers, strict=True)),
        memberships=tuple(
            tuple(zip(v.term_names(), mu, strict=True)) for v, mu in zip(spec.inputs, mus, strict=True)
        ),
        strengths=tuple(strengths),
        fired=tuple(k for k, w in enumerate(strengths) if w > 0.0),
        levels=tuple(zip(spec.output.term_names(), levels, strict=True)),
        output=out,
        empty=empty,
    )
