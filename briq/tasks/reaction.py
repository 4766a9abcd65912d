"""The insect's reaction to an action and the reward it earns (eq. 4.1–4.2, 5.2–5.3, Alg. 3)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from briq.arguments import float_array, integer, point, real
from briq.codec import show
from briq.fuzzy.inference import CompiledRuleBase, evaluate
from briq.fuzzy.loading import load_rulebase
from briq.fuzzy.rulebase import RuleBase

FloatArray = npt.NDArray[np.float64]
Point = tuple[float, float]


class ReactionError(ValueError):
    """Positions or thresholds that a reaction cannot be computed from."""


def _dist(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.asarray(np.hypot(a[..., 0] - b[..., 0], a[..., 1] - b[..., 1]), dtype=np.float64)


def _pts(name: str, p: npt.ArrayLike) -> FloatArray:
    arr = float_array(p, ReactionError, f"{name} must be an (x, y) pair or an array of them")
    if arr.shape[-1:] != (2,):
        raise ReactionError(
            f"{name} must be an (x, y) pair or an array of them, got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise ReactionError(f"{name} must be finite, got {p!r}")
    return arr


def distance_changes(
    insect_start: npt.ArrayLike,
    insect_end: npt.ArrayLike,
    goal_start: npt.ArrayLike,
    goal_end: npt.ArrayLike,
    robot_start: npt.ArrayLike,
    robot_end: npt.ArrayLike | None = None,
) -> tuple[float | FloatArray, float | FloatArray]:
    """(Δd, Δe) of one action, from the poses at its start t_s and end t_e.

    (x, y) pairs give floats; arrays of shape (..., 2) give arrays.

    Δd = |p_b(t_s) − p_goal(t_s)| − |p_b(t_e) − p_goal(t_e)|: positive when the insect
    came nearer its goal (eq. 4.1 and 5.2).

    Δe, with ``robot_end=None`` (eq. 4.2, chapter 4, which uses the robot's start
    position twice): |p_k(t_s) − p_b(t_s)| − |p_k(t_s) − p_b(t_e)|, positive when the
    insect came nearer the robot's spraying position. With ``robot_end`` (eq. 5.3):
    |q_b(t_s) − q_k(t_s)| − |q_b(t_e) − q_k(t_e)|.

    Positions are (x, y) pairs (floats out) or arrays of shape (..., 2) (arrays out),
    broadcast together: one insect and k robot positions give Δd a float, Δe k values.

    >>> distance_changes((0, 0), (30, 0), (100, 0), (100, 0), (50, 0))
    (30.0, 30.0)
    """
    scalar = _scalar_changes(insect_start, insect_end, goal_start, goal_end, robot_start, robot_end)
    if scalar is not None:
        return scalar
    bs, be = _pts("insect_start", insect_start), _pts("insect_end", insect_end)
    gs, ge = _pts("goal_start", goal_start), _pts("goal_end", goal_end)
    ks = _pts("robot_start", robot_start)
    ke = ks if robot_end is None else _pts("robot_end", robot_end)
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            dd = _dist(bs, gs) - _dist(be, ge)
            de = _dist(ks, bs) - _dist(ke, be)
    except ValueError:
        shapes = ", ".join(
            f"{n} {a.shape}"
            for n, a in zip(_NAMES, (bs, be, gs, ge, ks, ke), strict=True)
            if n != "robot_end" or robot_end is not None
        )
        raise ReactionError(f"the positions' shapes do not broadcast together: {shapes}") from None
    if dd.ndim == 0 and de.ndim == 0:
        return _finite_changes(float(dd), float(de))
    if not (np.isfinite(dd).all() and np.isfinite(de).all()):
        i = int(np.flatnonzero(~(np.isfinite(dd) & np.isfinite(de)))[0])
        raise ReactionError(f"distances overflow at flat index {i}: positions too far apart")
    return dd, de


_NAMES = ("insect_start", "insect_end", "goal_start", "goal_end", "robot_start", "robot_end")


def _scalar_changes(
    bs: object, be: object, gs: object, ge: object, ks: object, ke: object
) -> tuple[float, float] | None:
    """The hot path of a controller: (x, y) tuples of finite floats, no numpy.

    Anything else (arrays, ints, non-finite values) returns None and takes the
    checked numpy path, which names the problem.
    """
    if ke is None:
        ke = ks
    pts = (bs, be, gs, ge, ks, ke)
    if set(map(type, pts)) != {tuple} or set(map(len, pts)) != {2}:  # type: ignore[arg-type]
        return None
    flat = (*bs, *be, *gs, *ge, *ks, *ke)  # type: ignore[misc]
    if set(map(type, flat)) != {float} or not all(map(math.isfinite, flat)):
        return None
    bsx, bsy, bex, bey, gsx, gsy, gex, gey, ksx, ksy, kex, key = flat
    dd = math.hypot(bsx - gsx, bsy - gsy) - math.hypot(bex - gex, bey - gey)
    de = math.hypot(ksx - bsx, ksy - bsy) - math.hypot(kex - bex, key - bey)
    return _finite_changes(dd, de)


def _finite_changes(dd: float, de: float) -> tuple[float, float]:
    """(Δd, Δe), or a ReactionError when finite positions are too far apart for floats."""
    if not (math.isfinite(dd) and math.isfinite(de)):
        raise ReactionError(
            f"distances overflow: positions so far apart that (dd, de) = ({dd!r}, {de!r})"
        )
    return dd, de


def simple_reward(dd: float, de: float, threshold: float = 25.0) -> float:
    """Algorithm 3 (Exp. 2): +1 / −1 / 0 from Δd when the insect followed the odor.

    If Δe > threshold: +1 if Δd > threshold, −1 if Δd < −threshold, else 0 (the
    branch the printed algorithm leaves out, SPEC.md §3); otherwise 0.

    >>> simple_reward(30.0, 30.0), simple_reward(-30.0, 30.0), simple_reward(30.0, 10.0)
    (1.0, -1.0, 0.0)
    """
    for n, v in (("dd", dd), ("de", de), ("threshold", threshold)):
        real(n, v, ReactionError)
    if de > threshold:
        if dd > threshold:
            return 1.0
        if dd < -threshold:
            return -1.0
    return 0.0


def fuzzy_reward(
    dd: float, de: float, rulebase: RuleBase | CompiledRuleBase | None = None
) -> float:
    """The fuzzy reward τ of Table 4.1 (eq. 4.3–4.8): the exact centroid for (Δd, Δe).

    ``rulebase`` defaults to the shipped ``reward_ch4``.

    >>> round(fuzzy_reward(30.0, -40.0), 12)
    -0.587804878049
    """
    rb = load_rulebase("reward_ch4") if rulebase is None else rulebase
    return evaluate(rb, real("dd", dd, ReactionError), real("de", de, ReactionError))


STANDOFF_MM = 230.0
"""The action points' distance from the insect: chapter 5's d1, read for chapter 4 too (SPEC.md §3)."""

_UNIT8 = tuple(
    (math.cos(math.radians(45.0 * k)), math.sin(math.radians(45.0 * k))) for k in range(8)
)


def action_point(
    insect_xy: tuple[float, float], action: int, standoff_mm: float = STANDOFF_MM
) -> tuple[float, float]:
    """The target of action 0…7 (sector ``action + 1``): ``action_points(insect_xy)[action]``."""
    if not (isinstance(action, int) and not isinstance(action, bool) and 0 <= action < 8):
        raise ReactionError(f"action must be an integer in 0..7, got {show(action)}")
    c, s = _UNIT8[action]
    try:
        x, y = insect_xy[0] + standoff_mm * c, insect_xy[1] + standoff_mm * s
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError
    except (TypeError, ValueError, IndexError, KeyError):
        raise ReactionError(
            f"insect_xy must be an (x, y) pair of finite numbers and standoff_mm a finite "
            f"number, got {show(insect_xy)} and {show(standoff_mm)}"
        ) from None
    return x, y


def action_points(
    insect_xy: tuple[float, float], n: int = 8, standoff_mm: float = STANDOFF_MM
) -> tuple[tuple[float, float], ...]:
    """The n action points around the insect: action k−1 at the centre of sector k.

    For n = 8 these are the thesis' eight points at 0°, 45°, …, 315° (the centres of
    the sectors of SPEC.md §3) at ``standoff_mm`` from the insect. Other n spread the
    points evenly from 0°.

    >>> [tuple(round(v, 6) for v in p) for p in action_points((0.0, 0.0))[:3]]
    [(230.0, 0.0), (162.63456, 162.63456), (0.0, 230.0)]
    """
    n = integer("n", n, ReactionError)
    if n < 1:
        raise ReactionError(f"n must be a positive integer, got {n!r}")
    real("standoff_mm", standoff_mm, ReactionError, finite=False)
    if not (math.isfinite(standoff_mm) and standoff_mm > 0):
        raise ReactionError(f"standoff_mm must be positive, got {standoff_mm!r}")
    x, y = point("insect_xy", insect_xy, ReactionError)
    if n == 8:
        return tuple((x + standoff_mm * c, y + standoff_mm * s) for c, s in _UNIT8)
    return tuple(
        (
            x + standoff_mm * math.cos(2 * math.pi * k / n),
            y + standoff_mm * math.sin(2 * math.pi * k / n),
        )
        for k in range(n)
    )
