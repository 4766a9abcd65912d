"""Chapter 5's expertise and knowledge sharing (eq. 5.10–5.23, Algorithm 5), batched.

Robot k keeps one Q-table Q^{k,l} per "specific field" l (SPEC.md §4: a field is
the insect's current area). After an episode, Algorithm 5:

1. :func:`expertise_measures` (eq. 5.10–5.14): over the M^{k,l} rewards τ of robot
   k in field l, ``avg`` = mean τ, ``cnt`` = mean of 1[τ > δ], ``pst`` = mean of
   τ·1[τ > δ]; ``M = 0`` gives all three 0 (Algorithm 5's else branch).
   :func:`measures_of` takes ragged ``[robot][field] -> rewards`` lists; a
   :class:`RewardSums` summarises rewards in constant size (:func:`add_rewards`), and
   :func:`measures_with` gives the measures of a summary followed by lists, for
   measures over a whole run.
2. :func:`expertise_score` (eq. 5.19–5.21): S^{k,l} = the exact centroid of the
   shipped rule base ``expertise_ch5`` (Table 5.2) at (avg, cnt, pst).
3. :func:`share_knowledge` (eq. 5.22–5.23): S^l = Σ_k S^{k,l} and every robot's
   table becomes Σ_k (S^{k,l} / S^l) Q^{k,l} (:func:`sharing_weights`).

:func:`sharing_round` runs the three in one call. Every function is pure and works
on whole robots × fields batches at once: arrays in, new arrays out, arguments
unchanged.

>>> q = np.array([[[[1.0, 0.0]]], [[[0.0, 4.0]]]])   # 2 robots, 1 field, 1 state, 2 actions
>>> share_knowledge(q, [[0.25], [0.75]]).tolist()
[[[[0.25, 3.0]]], [[[0.25, 3.0]]]]
"""

from __future__ import annotations

import itertools
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import overload

import numpy as np
import numpy.typing as npt

from briq.codec import show
from briq.fuzzy.inference import CompiledRuleBase, InferenceError, compile_rulebase, evaluate
from briq.fuzzy.loading import load_rulebase
from briq.fuzzy.rulebase import RuleBase

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

MEASURES = ("avg", "cnt", "pst")
"""The expertise rule base's input names (Table 5.2), matched by name, in any order."""

_FLOAT_MAX = float(np.finfo(np.float64).max)
_SMALL_BATCH = 16
"""Batches of at most this many scores go through ``evaluate``'s scalar path.

On the benchmark's machine ``evaluate``'s numpy path costs a fixed ~0.3 ms however
few its inputs and its scalar path ~20 µs per point: below this size the scalar
path is faster. Both are ``briq.fuzzy.inference``'s own (equal to 1e-12,
tests/property); this only picks one.
"""


class ExpertiseError(ValueError):
    """Rewards, measures, scores or Q-tables that expertise and sharing cannot take."""


# ----------------------------------------------------------------------------- measures


def _where(name: str, index: Sequence[int], nested: bool) -> str:
    if nested:
        return name + "".join(f"[{i}]" for i in index)
    return f"{name}[{', '.join(map(str, index))}]"


def _check_delta(delta: object) -> float:
    if isinstance(delta, bool | np.bool_) or not isinstance(delta, numbers.Real):
        raise ExpertiseError(f"delta must be a finite real number, got {show(delta)}")
    d = float(delta)
    if not math.isfinite(d):
        raise ExpertiseError(f"delta must be finite, got {d!r}")
    return d


def _measures(
    r: FloatArray,
    counts: npt.NDArray[np.intp] | int,
    mask: BoolArray | None,
    delta: float,
    name: str,
    nested: bool,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The one implementation of eq. 5.10–5.14 along the last axis: check, then three sums.

    ``r`` holds 0 wherever ``mask`` is False (padding adds nothing to a sum and passes
    the range check); ``counts`` is M per row.
    """
    ok = np.abs(r) <= 1.0  # False for NaN and ±inf too
    if not ok.all():
        idx = tuple(int(i) for i in np.unravel_index(int(np.argmin(ok)), r.shape))
        raise ExpertiseError(
            f"{_where(name, idx, nested)} must be a finite reward in [-1, 1] "
            f"(the thesis: -1 <= tau <= 1), got {float(r[idx])!r}"
        )
    above = r > delta
    if mask is not None and delta < 0.0:
        above &= mask  # padding's 0 is above a negative δ
    # M = 0: every sum is 0, and 0 / max(M, 1) = 0 (Algorithm 5's else branch).
    n = np.maximum(counts, 1.0)
    avg = r.sum(axis=-1) / n
    cnt = above.sum(axis=-1) / n
    pst = np.where(above, r, 0.0).sum(axis=-1) / n
    return avg, cnt, pst


@overload
def expertise_measures(
    rewards: Sequence[float], delta: float = 0.0, *, mask: npt.ArrayLike | None = None
) -> tuple[float, float, float]: ...
@overload
def expertise_measures(
    rewards: npt.ArrayLike, delta: float = 0.0, *, mask: npt.ArrayLike | None = None
) -> tuple[float, float, float] | tuple[FloatArray, FloatArray, FloatArray]: ...
def expertise_measures(
    rewards: npt.ArrayLike, delta: float = 0.0, *, mask: npt.ArrayLike | None = None
) -> tuple[float, float, float] | tuple[FloatArray, FloatArray, FloatArray]:
    """(avg, cnt, pst) of the rewards along the last axis (eq. 5.10–5.14).

    Over the M rewards τ_1…τ_M: avg = (1/M) Σ τ_i (eq. 5.10), pst = (1/M) Σ τ_i·1[τ_i > δ]
    (eq. 5.12), cnt = (1/M) Σ 1[τ_i > δ] (eq. 5.14). M = 0 gives (0, 0, 0): Algorithm 5's
    else branch (SPEC.md §4), so a field a robot never acted in scores like the
    point (0, 0, 0) does.

    Each measure is bounded: avg ∈ [−1, 1], cnt ∈ [0, 1] and δ·cnt ≤ pst ≤ cnt. With
    δ < 0, pst can be negative (rewards in (δ, 0] count as "positive"): outside pst's
    universe [0, 1], where :func:`expertise_score` clamps it to 0.

    Args:
        rewards: shape (..., M), numbers; a 1-D sequence is one robot in one field.
        delta: the threshold δ of "positive" (default 0, SPEC.md §4); any finite number.
        mask: optional booleans of the same shape: True marks a real reward, False
            padding (ragged batches, see :func:`measures_of`). Padding is ignored,
            whatever it holds (NaN included); an all-False row has M = 0.

    Returns:
        Three Python floats for 1-D rewards, else three new float64 arrays of shape
        ``rewards.shape[:-1]``.

    Raises:
        ExpertiseError: rewards that are not real numbers, NaN, ±inf or outside
            [−1, 1] (naming the index and value); a non-finite δ; a mask of another
            shape or not boolean.

    >>> expertise_measures([0.5, -0.2, 0.0, 0.9])
    (0.3, 0.5, 0.35)
    """
    d = _check_delta(delta)
    try:
        raw = np.asarray(rewards)
    except (ValueError, TypeError, OverflowError) as exc:
        raise ExpertiseError(
            f"rewards must be a rectangular array of numbers (use mask, or measures_of for "
            f"ragged lists), got {show(rewards)} ({exc})"
        ) from None
    if raw.ndim == 0:
        raise ExpertiseError(f"rewards must have a last axis of M rewards, got {show(rewards)}")
    if raw.dtype.kind not in "iuf" and raw.size:
        raise ExpertiseError(f"rewards must be real numbers, got {raw.dtype} {show(rewards)}")
    r = raw.astype(np.float64, copy=False)
    if mask is None:
        avg, cnt, pst = _measures(r, r.shape[-1], None, d, "rewards", nested=False)
    else:
        mk = np.asarray(mask)
        if mk.dtype != np.bool_:
            raise ExpertiseError(f"mask must be booleans, got {mk.dtype} {show(mask)}")
        if mk.shape != r.shape:
            raise ExpertiseError(f"mask shape {mk.shape} does not match rewards shape {r.shape}")
        padded = np.where(mk, r, 0.0)  # padding, whatever it holds, reads as 0
        avg, cnt, pst = _measures(padded, mk.sum(axis=-1), mk, d, "rewards", nested=False)
    if r.ndim == 1:
        return float(avg), float(cnt), float(pst)
    return avg, cnt, pst


def measures_of(
    lists: Sequence[Sequence[Sequence[float]]], delta: float = 0.0
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(avg, cnt, pst), each shaped (robots, fields), of ragged ``lists[k][l]`` rewards.

    The lists are padded into one (robots, fields, max M) array with a mask and go
    through :func:`expertise_measures`' one implementation. Every robot must list the
    same number of fields; a field's list may be empty (M = 0 → zeros). Rewards are
    read with ``float()`` in one pass (``numpy.fromiter``, the fast way from Python
    lists): what ``float()`` takes (a bool, a numeric string) is read as its number,
    None as NaN (then refused); errors name ``lists[k][l][i]``.

    >>> avg, cnt, pst = measures_of([[[0.5, -0.5], []], [[1.0], [0.2, 0.4, -0.3]]])
    >>> cnt.tolist()
    [[0.5, 0.0], [1.0, 0.6666666666666666]]
    """
    d = _check_delta(delta)
    try:
        rows = [list(row) for row in lists]
    except TypeError as exc:
        raise ExpertiseError(
            f"lists must be a sequence (robots) of sequences (fields) of reward sequences, "
            f"got {show(lists)} ({exc})"
        ) from None
    n_fields = len(rows[0]) if rows else 0
    cells: list[Sequence[float]] = []
    for k, row in enumerate(rows):
        if len(row) != n_fields:
            raise ExpertiseError(
                f"lists[{k}] has {len(row)} fields and lists[0] has {n_fields}: "
                "every robot needs the same fields"
            )
        for ell, cell in enumerate(row):
            if isinstance(cell, str | bytes) or not hasattr(cell, "__len__"):
                raise ExpertiseError(
                    f"lists[{k}][{ell}] must be a sequence of rewards, got {show(cell)}"
                )
            cells.append(cell)
    try:
        lengths = [len(c) for c in cells]
        flat = np.fromiter(
            itertools.chain.from_iterable(cells), dtype=np.float64, count=sum(lengths)
        )
    except (ValueError, TypeError, OverflowError):
        raise _bad_reward(cells, n_fields) from None
    counts = np.array(lengths, dtype=np.intp).reshape(len(rows), n_fields)
    mask = np.arange(max(lengths, default=0)) < counts[..., None]
    padded = np.zeros(mask.shape)
    padded[mask] = flat  # row-major order: lists[k][l][i] lands at [k, l, i]
    return _measures(padded, counts, mask, d, "lists", nested=True)


Sum2 = tuple[float, float]
"""A sum kept as (hi, lo): hi + lo is the exact sum to about 2^-106 relative, hi that
rounded to a float (a double-double)."""


@dataclass(frozen=True, slots=True)
class RewardSums:
    """Rewards summarised per (robot, field) in constant size: what eq. 5.10–5.14 need.

    For robot k in field l, over its M rewards τ: ``count[k][l]`` = M, ``total[k][l]`` =
    Σ τ, ``above[k][l]`` = Σ 1[τ > δ] and ``positive[k][l]`` = Σ τ·1[τ > δ], the sums as
    :data:`Sum2` pairs (exact to about 2^-106, so a run of any length loses nothing to
    rounding); ``delta`` is the δ they were counted with. :func:`add_rewards` folds
    reward lists in, :func:`measures_with` gives the measures of the summary followed by
    more lists. A summary is as large after a million rewards as after one.
    """

    delta: float
    count: tuple[tuple[int, ...], ...]
    total: tuple[tuple[Sum2, ...], ...]
    above: tuple[tuple[int, ...], ...]
    positive: tuple[tuple[Sum2, ...], ...]

    @property
    def shape(self) -> tuple[int, int]:
        """(robots, fields)."""
        return len(self.count), len(self.count[0]) if self.count else 0


def empty_sums(n_robots: int, n_fields: int, delta: float = 0.0) -> RewardSums:
    """A summary of no reward for ``n_robots`` x ``n_fields`` (every M = 0)."""
    d = _check_delta(delta)
    zeros = tuple((0,) * n_fields for _ in range(n_robots))
    pairs = tuple(((0.0, 0.0),) * n_fields for _ in range(n_robots))
    return RewardSums(d, zeros, pairs, zeros, pairs)


def _fold(pair: Sum2, values: Sequence[float]) -> Sum2:
    """(hi, lo) of the exact sum of ``pair`` and ``values`` (``math.fsum`` twice)."""
    parts = [pair[0], pair[1], *values]
    hi = math.fsum(parts)
    parts.append(-hi)
    return hi, math.fsum(parts)  # the exact remainder, rounded once


def _cells(sums: RewardSums, lists: Sequence[Sequence[Sequence[float]]]) -> list[list[list[float]]]:
    """``lists`` (checked by :func:`measures_of` first) as floats, of the summary's shape."""
    cells = [[[float(v) for v in cell] for cell in row] for row in lists]
    shape = (len(cells), len(cells[0]) if cells else 0)
    if shape != sums.shape:
        raise ExpertiseError(
            f"lists has {shape[0]} robots x {shape[1]} fields, the summary {sums.shape[0]} x "
            f"{sums.shape[1]}"
        )
    return cells


def add_rewards(sums: RewardSums, lists: Sequence[Sequence[Sequence[float]]]) -> RewardSums:
    """The summary with robot k's rewards ``lists[k][l]`` in field l added (eq. 5.10–5.14).

    ``lists`` must be shaped as the summary (robots x fields) and hold rewards in
    [−1, 1] (:func:`measures_of`'s checks and errors). The result's measures
    (:func:`measures_with`) are those of every reward summarised and added, in any
    order, to about 1e-16.

    >>> s = add_rewards(empty_sums(1, 2), [[[0.5, -0.25], []]])
    >>> s.count, s.total[0][0], s.above, s.positive[0][0]
    (((2, 0),), (0.25, 0.0), ((1, 0),), (0.5, 0.0))
    """
    measures_of(lists, sums.delta)  # every reward checked, errors naming lists[k][l][i]
    cells = _cells(sums, lists)
    d = sums.delta
    count, total, above, positive = [], [], [], []
    for k, row in enumerate(cells):
        count.append(tuple(m + len(c) for m, c in zip(sums.count[k], row, strict=True)))
        total.append(tuple(_fold(t, c) for t, c in zip(sums.total[k], row, strict=True)))
        ups = [[v for v in c if v > d] for c in row]
        above.append(tuple(n + len(u) for n, u in zip(sums.above[k], ups, strict=True)))
        positive.append(tuple(_fold(p, u) for p, u in zip(sums.positive[k], ups, strict=True)))
    return RewardSums(d, tuple(count), tuple(total), tuple(above), tuple(positive))


def measures_with(
    sums: RewardSums, lists: Sequence[Sequence[Sequence[float]]]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(avg, cnt, pst), shaped (robots, fields), of the rewards summarised then ``lists``.

    The measures of eq. 5.10–5.14 over every reward of ``sums`` and of ``lists[k][l]``
    (with the summary's δ). Where the summary holds no reward of (k, l) they are
    :func:`measures_of`'s, float for float; elsewhere avg and pst divide the exact sums
    rounded once (equal to :func:`measures_of` over all the rewards to about 1e-15: it
    sums them pairwise), and cnt, a count over M, is the same float.

    >>> s = add_rewards(empty_sums(1, 1), [[[0.5, -0.2]]])
    >>> [float(x[0, 0]) for x in measures_with(s, [[[0.0, 0.9]]])]
    [0.3, 0.5, 0.35]
    """
    avg, cnt, pst = measures_of(lists, sums.delta)
    cells = _cells(sums, lists)
    d = sums.delta
    for k, row in enumerate(cells):
        for ell, c in enumerate(row):
            m0 = sums.count[k][ell]
            if m0 == 0:
                continue
            n = m0 + len(c)
            ups = [v for v in c if v > d]
            avg[k, ell] = math.fsum([*sums.total[k][ell], *c]) / n
            cnt[k, ell] = (sums.above[k][ell] + len(ups)) / n
            pst[k, ell] = math.fsum([*sums.positive[k][ell], *ups]) / n
    return avg, cnt, pst


def _bad_reward(cells: Sequence[Sequence[object]], n_fields: int) -> ExpertiseError:
    """The error for the first reward that is not a number (the slow path, on failure)."""
    for c, cell in enumerate(cells):
        for i, v in enumerate(cell):
            try:
                float(v)  # type: ignore[arg-type]
            except (ValueError, TypeError, OverflowError):
                k, ell = divmod(c, max(n_fields, 1))
                return ExpertiseError(f"lists[{k}][{ell}][{i}] must be a number, got {show(v)}")
    return ExpertiseError("lists must hold sequences of numbers whose lengths do not change")


# ----------------------------------------------------------------------------- score


def _expertise_rulebase(rulebase: RuleBase | CompiledRuleBase | None) -> CompiledRuleBase:
    crb = compile_rulebase(load_rulebase("expertise_ch5") if rulebase is None else rulebase)
    names = tuple(v.name for v in crb.spec.inputs)
    if len(names) != 3 or set(names) != set(MEASURES):
        raise ExpertiseError(
            f"rule base {crb.spec.name!r} must have three inputs named avg, cnt, pst "
            f"(in any order), got {len(names)}: {', '.join(names)}"
        )
    return crb


@overload
def expertise_score(
    avg: float,
    cnt: float,
    pst: float,
    rulebase: RuleBase | CompiledRuleBase | None = None,
) -> float: ...
@overload
def expertise_score(
    avg: npt.ArrayLike,
    cnt: npt.ArrayLike,
    pst: npt.ArrayLike,
    rulebase: RuleBase | CompiledRuleBase | None = None,
) -> float | FloatArray: ...
def expertise_score(
    avg: npt.ArrayLike,
    cnt: npt.ArrayLike,
    pst: npt.ArrayLike,
    rulebase: RuleBase | CompiledRuleBase | None = None,
) -> float | FloatArray:
    """The expertise S^{k,l}: the exact centroid of Table 5.2 at (avg, cnt, pst) (eq. 5.19–5.21).

    Mamdani max–min over the 27 rules of ``expertise_ch5`` and the exact centroid of
    :func:`briq.fuzzy.evaluate`. With the shipped rule base the score lies in (0, 1]:
    some rule always fires and the output sets are integrated over [0, 1] only
    (SPEC.md §1), so it is never the rule base's empty default; (0, 0, 0), a field
    without rewards, scores 1/12 (rule "NM BD BD → E").

    Inputs are matched to the rule base's inputs by name (``avg``, ``cnt``, ``pst``),
    whatever their order there. Inputs outside their universes (avg ∈ [−1, 1], cnt
    and pst ∈ [0, 1]) are clamped to them, as ``evaluate`` does: a negative pst (δ < 0)
    scores as pst = 0. NaN or ±inf are refused.

    Args:
        avg, cnt, pst: scalars, or arrays of broadcastable shapes (e.g. robots × fields).
        rulebase: another rule base with inputs named avg, cnt and pst; default
            ``expertise_ch5``.

    Returns:
        A float for scalar inputs, else a new float64 array of the broadcast shape.

    Raises:
        ExpertiseError: a rule base without exactly the inputs avg, cnt, pst;
            non-finite or non-numeric inputs, or shapes that do not broadcast
            (``evaluate``'s message, naming the input and index).

    >>> expertise_score(1.0, 1.0, 1.0)  # rule GD GD GD -> A: A's rising edge on [0.75, 1]
    0.9166666666666666
    """
    crb = _expertise_rulebase(rulebase)
    given = {"avg": avg, "cnt": cnt, "pst": pst}
    xs = [given[v.name] for v in crb.spec.inputs]
    try:
        small = _small_batch(crb, xs)
        return small if small is not None else evaluate(crb, *xs)
    except InferenceError as exc:
        raise ExpertiseError(str(exc)) from None


def _small_batch(crb: CompiledRuleBase, xs: Sequence[npt.ArrayLike]) -> FloatArray | None:
    """``evaluate``'s scalar path over a small float batch; None to let evaluate decide.

    Only equal-shaped float64 arrays of 1 to ``_SMALL_BATCH`` elements qualify; for
    anything else, and for a value ``evaluate`` refuses, None hands the whole batch to
    ``evaluate``'s numpy path, which answers or names the input and index.
    """
    first = xs[0]
    if not isinstance(first, np.ndarray) or not 0 < first.size <= _SMALL_BATCH:
        return None
    shape = first.shape
    for x in xs:
        if not isinstance(x, np.ndarray) or x.dtype != np.float64 or x.shape != shape:
            return None
    cols = [x.ravel().tolist() for x in xs if isinstance(x, np.ndarray)]
    try:
        out = [evaluate(crb, *p) for p in zip(*cols, strict=True)]
    except InferenceError:
        return None
    return np.array(out, dtype=np.float64).reshape(shape)


# ----------------------------------------------------------------------------- sharing


def _as_numbers(name: str, x: npt.ArrayLike, what: str) -> npt.NDArray[np.generic]:
    try:
        raw = np.asarray(x)
    except (ValueError, TypeError, OverflowError) as exc:
        raise ExpertiseError(
            f"{name} must be a {what} array of numbers, got {show(x)} ({exc})"
        ) from None
    if raw.dtype.kind not in "iuf":
        raise ExpertiseError(f"{name} must be real numbers, got {raw.dtype} {show(x)}")
    return raw


def _weights(raw: npt.NDArray[np.generic]) -> FloatArray:
    """eq. 5.22–5.23's S^{k,l} / S^l, scores checked first; equal weights where S^l = 0.

    ``raw``: a 2-D numeric array (robots, fields). Scores must be finite and ≥ 0, with
    at least one robot.
    """
    n_r = raw.shape[0]
    if n_r == 0:
        raise ExpertiseError(f"scores must have at least one robot, got shape {raw.shape}")
    s = raw.astype(np.float64, copy=False)
    if s.size == 0:
        return s.copy()
    lo, hi = s.min(), s.max()
    if not (lo >= 0.0 and hi < np.inf):  # False for any NaN
        bad = ~((s >= 0.0) & (s < np.inf))
        k, ell = np.unravel_index(int(np.argmax(bad)), s.shape)
        raise ExpertiseError(
            f"scores[{int(k)}, {int(ell)}] must be a finite number >= 0, got {float(s[k, ell])!r}"
        )
    if hi > _FLOAT_MAX / n_r:
        top = s.max(axis=0)  # S^l would overflow: scale each field by its largest score
        s = s / np.where(top > 0.0, top, 1.0)  # (a field of zeros stays zeros: equal weights)
    total = s.sum(axis=0)
    if total.min() > 0.0:
        fast: FloatArray = s / total
        return fast
    zero = total == 0.0
    w: FloatArray = s / np.where(zero, 1.0, total)
    w[:, zero] = 1.0 / n_r  # S^l = 0: every robot weighs the same (SPEC.md §4)
    return w


def sharing_weights(scores: npt.ArrayLike) -> FloatArray:
    """Each robot's share S^{k,l} / S^l of field l's sum S^l = Σ_k S^{k,l} (eq. 5.22–5.23).

    A field where every score is 0 (S^l = 0) gets equal weights 1/robots (SPEC.md §4;
    the thesis divides by S^l without saying). Each column is ≥ 0 and sums to 1 (up
    to rounding).

    Args:
        scores: shape (robots, fields), finite and ≥ 0, at least one robot.

    Returns:
        A new float64 array of the scores' shape.

    Raises:
        ExpertiseError: scores not 2-D, no robot, negative, NaN or ±inf (index named).

    >>> sharing_weights([[1.0, 0.0], [3.0, 0.0]]).tolist()
    [[0.25, 0.5], [0.75, 0.5]]
    """
    raw = _as_numbers("scores", scores, "(robots, fields)")
    if raw.ndim != 2:
        raise ExpertiseError(f"scores must be 2-D (robots, fields), got shape {raw.shape}")
    return _weights(raw)


def _check_q(q: npt.ArrayLike) -> FloatArray:
    raw = _as_numbers("q", q, "(robots, fields, states, actions)")
    if raw.ndim != 4:
        raise ExpertiseError(
            f"q must be 4-D (robots, fields, states, actions), got shape {raw.shape}"
        )
    return raw.astype(np.float64, copy=False)


def share_knowledge(q: npt.ArrayLike, scores: npt.ArrayLike) -> FloatArray:
    """Every robot's Q^{k,l} replaced by the field's expertise-weighted mean (eq. 5.22–5.23).

    Per field l: Q^l = Σ_k (S^{k,l} / S^l) Q^{k,l}, with the weights of
    :func:`sharing_weights` (equal weights where S^l = 0), and every robot k takes Q^l
    (Algorithm 5). Each entry is a convex combination of the robots' entries.

    Args:
        q: shape (robots, fields, states, actions), finite numbers.
        scores: shape (robots, fields), finite and ≥ 0.

    Returns:
        A new read-only float64 array of q's shape, with ``result[k, l]`` the same for
        every robot k: one (fields, states, actions) table broadcast over the robots,
        so every robot's row is the same memory (copy it for writeable tables). The
        arguments are not changed.

    Raises:
        ExpertiseError: q not 4-D, scores' shape other than q's (robots, fields) (both
            shapes named), negative or non-finite scores, non-finite q (index named).
    """
    qf = _check_q(q)
    raw = _as_numbers("scores", scores, "(robots, fields)")
    if raw.shape != qf.shape[:2]:
        raise ExpertiseError(
            f"scores shape {raw.shape} does not match q's (robots, fields) {qf.shape[:2]} "
            f"(q shape {qf.shape})"
        )
    w = _weights(raw)
    n_r, n_f, n_s, n_a = qf.shape
    # (fields, 1, robots) @ (fields, robots, states * actions): one weighted sum per field.
    with np.errstate(invalid="ignore", over="ignore"):  # a NaN or inf in q: refused below
        shared = np.matmul(w.T[:, None, :], qf.reshape(n_r, n_f, n_s * n_a).transpose(1, 0, 2))
    # A NaN or ±inf in a table of weight > 0 reaches the sum; a table of weight 0 may
    # be skipped by the BLAS (0 * inf), so those are checked apart.
    if not np.isfinite(shared).all() or (
        w.size and w.min() == 0.0 and not np.isfinite(qf[w == 0.0]).all()
    ):
        _raise_non_finite(qf)
    out: FloatArray = np.broadcast_to(shared.reshape(1, n_f, n_s, n_a), qf.shape)
    return out  # broadcast_to's view is read-only


def _raise_non_finite(q: FloatArray) -> None:
    bad = ~np.isfinite(q)
    if bad.any():
        idx = tuple(int(i) for i in np.unravel_index(int(np.flatnonzero(bad)[0]), q.shape))
        raise ExpertiseError(f"q[{', '.join(map(str, idx))}] must be finite, got {float(q[idx])!r}")
    raise ExpertiseError(  # pragma: no cover - a convex combination of finite floats
        "the shared table overflowed: q's entries are too close to the largest float"
    )


def sharing_round(
    q: npt.ArrayLike,
    rewards_lists: Sequence[Sequence[Sequence[float]]],
    delta: float = 0.0,
    rulebase: RuleBase | CompiledRuleBase | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Algorithm 5 in one call: measures → scores → shared tables. (shared_q, scores).

    ``rewards_lists[k][l]`` holds robot k's rewards in field l during the episode
    (:func:`measures_of`, eq. 5.10–5.14); the scores S^{k,l} are
    :func:`expertise_score` (eq. 5.19–5.21), shaped (robots, fields); the tables are
    :func:`share_knowledge` (eq. 5.22–5.23).

    Raises:
        ExpertiseError: as its three steps, and reward lists whose (robots, fields)
            are not q's.
    """
    qf = _check_q(q)
    scores = scores_of(rewards_lists, delta, rulebase)
    if scores.shape != qf.shape[:2]:
        raise ExpertiseError(
            f"rewards_lists has {scores.shape[0]} robots x {scores.shape[1]} fields but q's "
            f"(robots, fields) are {qf.shape[:2]} (q shape {qf.shape})"
        )
    return share_knowledge(qf, scores), scores


def scores_of(
    rewards_lists: Sequence[Sequence[Sequence[float]]],
    delta: float = 0.0,
    rulebase: RuleBase | CompiledRuleBase | None = None,
) -> FloatArray:
    """Every robot's score per field from its rewards: :func:`measures_of` (eq. 5.10–5.14)
    then :func:`expertise_score` (eq. 5.19–5.21), shaped (robots, fields)."""
    avg, cnt, pst = measures_of(rewards_lists, delta)
    return np.asarray(expertise_score(avg, cnt, pst, rulebase), dtype=np.float64)
