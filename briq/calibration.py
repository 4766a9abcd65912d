"""The pure core of issue #24's calibration: priors, held-in statistics, distance (groundwork).

The calibration (docs/calibration.md) identifies the simulator's beetle and maze from
the thesis' held-in data only (``briq/data/heldin.toml``): Table 3.1, the untrained
episodes 1–8 of Tables 4.3–4.4, the failed episodes' lengths as quantiles, the seconds
per iteration, and the reliability sentences read as a constraint on one puff. This
module holds what that needs and nothing that runs an inference library:

- :class:`Priors` (``briq/data/calibration_priors.toml``): each parameter's dotted key
  (``insect.c_half``, ``robot.react_s``, ``maze.band_mm``, …), bounds, prior shape and
  source; :func:`validate` reports every problem at once; :func:`split_values` turns a
  drawn point into :class:`~briq.sim.model.SimParams` and a
  :class:`~briq.geometry.maze.MazeGeometry`.
- :func:`heldin_statistics`: the held-in summary statistics (:data:`STATISTICS`) of
  simulated episodes; :func:`observed_statistics`: the same names from the thesis'
  data, each a :class:`Target` (a value, or a bound for the one-puff constraint);
  :func:`puff_probe`: the one-puff response probabilities of the insect model.
- :func:`robust_scales` and :func:`distance`: the distance between a simulated set of
  statistics and the thesis', each statistic scaled by its robust spread over prior
  predictive runs.
- :func:`simulate`: one evaluation at a point (an operator run on ``open_ch3``, both
  chapter-4 learners on the maze variant, the probe), seeded, as a sampler calls it.

Pure: no I/O beyond :mod:`briq.data`'s loader of shipped data, numpy only, no global
state; randomness comes in as a seed or a ``numpy.random.Generator``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from types import MappingProxyType
from typing import Any, Final

import numpy as np

from briq.codec import is_finite_number, show
from briq.data import Kind, load
from briq.geometry.arena import Arena
from briq.geometry.maze import GEOMETRY_KEYS, MazeGeometry, maze_ch4, maze_ch5, maze_problems
from briq.sim.model import (
    FOLLOW,
    REST,
    WALK,
    Insect,
    Puff,
    Robot,
    SimError,
    SimParams,
    insect_step,
    interior_walls,
    sim_params_from_dict,
    spray_point,
)

MODES = ("ch4", "ch4-simple")
"""Chapter 4's two experiments (Tables 4.3 and 4.4), as briq names their modes."""
QUANTILES = (0.10, 0.25, 0.50, 0.75, 0.90)
"""The failed episodes' iteration quantiles kept (heldin.toml's ``failures.quantiles``)."""
QUANTILE_METHOD: Final = "inverted_cdf"
"""Quantiles are observed values (numpy's ``inverted_cdf``), for the thesis and the simulator
alike: an interpolated quantile of the thesis' failures would hint at their number."""
FIRST = 8
"""The untrained phase: episodes 1–8 of each chapter-4 experiment."""

_PCT = {0.10: "q10", 0.25: "q25", 0.50: "q50", 0.75: "q75", 0.90: "q90"}


def _statistic_names() -> tuple[str, ...]:
    names = ["ch3.success_rate", "ch3.lap_q10_s", "ch3.lap_q50_s", "ch3.lap_q90_s"]
    for m in MODES:
        names += [f"{m}.first8_success_rate"]
        names += [f"{m}.first8_iterations_{q}" for q in ("q25", "q50", "q75")]
    for m in MODES:
        names += [f"{m}.failure_iterations_{_PCT[q]}" for q in QUANTILES]
        names += [f"{m}.failure_share_short", f"{m}.failure_share_at_limit"]
    names += [f"{m}.s_per_iteration" for m in MODES]
    names += ["probe.head_follow_p", "probe.rear_follow_p"]
    return tuple(names)


STATISTICS = _statistic_names()
"""Every held-in statistic the simulator can produce (:func:`heldin_statistics`), by name."""

MISSING_TERM = 10.0
"""A statistic's scaled deviation is capped here, and a statistic the run could not give
(no failure, no operator success) counts this much: ten robust spreads (our choice)."""


class CalibrationError(ValueError):
    """Priors, held-in data or statistics that cannot be used; says which and why."""


# ----------------------------------------------------------------------------- priors


PRIOR_SHAPES = ("uniform", "log-uniform")


@dataclass(frozen=True, slots=True)
class Prior:
    """One calibrated parameter: a dotted key, its shipped default, bounds, shape and source."""

    name: str
    default: float
    low: float
    high: float
    shape: str
    source: str


@dataclass(frozen=True, slots=True)
class Priors:
    """The parameter space and the statistics a calibration uses."""

    params: tuple[Prior, ...]
    statistics: tuple[str, ...]

    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)


def priors_from_dict(d: Any, source: str = "priors") -> Priors:
    """The priors of a ``calibration_priors.toml``-shaped mapping (types checked here,
    meaning checked by :func:`validate`); a :class:`CalibrationError` lists every problem."""
    if not isinstance(d, Mapping):
        raise CalibrationError(f"{source}: expected a table, got {show(d)}")
    problems: list[str] = []
    head = d.get("calibration", {})
    stats = head.get("statistics", []) if isinstance(head, Mapping) else None
    if not (isinstance(stats, list) and all(isinstance(s, str) for s in stats)):
        problems.append("calibration.statistics: expected a list of names")
        stats = []
    params = []
    for name, entry in d.items():
        if name == "calibration":
            continue
        if not isinstance(entry, Mapping):
            problems.append(f"{name}: expected a table, got {show(entry)}")
            continue
        unknown = sorted(set(entry) - {"default", "low", "high", "prior", "source"})
        if unknown:
            problems.append(f"{name}: unknown field(s) {', '.join(unknown)}")
        nums: dict[str, float] = {}
        for k in ("default", "low", "high"):
            v: Any = entry.get(k)
            if not is_finite_number(v):
                problems.append(f"{name}.{k}: expected a finite number, got {show(v)}")
            else:
                nums[k] = float(v)
        shape, text = entry.get("prior"), entry.get("source")
        if not isinstance(shape, str):
            problems.append(f"{name}.prior: expected one of {', '.join(PRIOR_SHAPES)}")
        if not (isinstance(text, str) and text.strip()):
            problems.append(f"{name}.source: every bound needs its source (a non-empty string)")
        if len(nums) == 3 and isinstance(shape, str) and isinstance(text, str):
            params.append(Prior(name, nums["default"], nums["low"], nums["high"], shape, text))
    if problems:
        raise CalibrationError(f"{source}: " + "; ".join(problems))
    return Priors(tuple(params), tuple(stats))


def _priors_error(source: str, problem: str) -> CalibrationError:
    return CalibrationError(f"{source}: {problem}")


PRIORS: Kind[Priors] = Kind(
    "calibration priors", "briq.data", ("calibration_priors",), (".toml", ".json"),
    priors_from_dict, _priors_error,
)  # fmt: skip
"""The priors as shipped-or-file data (:func:`briq.data.load`)."""


def load_priors(name_or_path: str = "calibration_priors") -> Priors:
    """The shipped priors, or a file's; unchecked (call :func:`validate`)."""
    return load(PRIORS, name_or_path)


def _sim_keys() -> dict[str, frozenset[str]]:
    """The simulator's dotted keys by group ('' for the top-level ones)."""
    base = SimParams()
    out = {
        g: frozenset(f.name for f in fields(getattr(base, g))) for g in ("insect", "odor", "robot")
    }
    out[""] = frozenset(f.name for f in fields(SimParams)) - {"insect", "odor", "robot"}
    return out


def unknown_parameter(name: str) -> str | None:
    """Why ``name`` is no parameter a calibration can set (None when it is one)."""
    group, _, field = name.rpartition(".")
    if group == "maze":
        return None if field in GEOMETRY_KEYS else (
            f"{name}: unknown maze parameter (known: {', '.join(GEOMETRY_KEYS)})"
        )  # fmt: skip
    keys = _sim_keys()
    if group not in keys or field not in keys[group]:
        return f"{name}: unknown parameter (not a field of SimParams, nor maze.<{'|'.join(GEOMETRY_KEYS)}>)"
    if group == "" and field in ("n_insects", "episodes_per_day", "n_robots", "swap_unreactive"):
        return f"{name}: a count or switch of the protocol, not a continuous parameter"
    return None


def split_values(
    values: Mapping[str, float], base: SimParams | None = None
) -> tuple[SimParams, MazeGeometry]:
    """A point of the parameter space as the simulator's parameters and the maze's geometry.

    Raises:
        CalibrationError: an unknown key, or values the simulator refuses (naming them).
    """
    problems = [u for u in (unknown_parameter(k) for k in values) if u]
    if problems:
        raise CalibrationError("; ".join(problems))
    nested: dict[str, Any] = {}
    maze: dict[str, float] = {}
    for k, v in values.items():
        group, _, field = k.rpartition(".")
        if group == "maze":
            maze[field] = float(v)
        elif group:
            nested.setdefault(group, {})[field] = v
        else:
            nested[field] = v
    try:
        params = sim_params_from_dict(nested, base)
    except SimError as exc:
        raise CalibrationError(str(exc)) from None
    return params, replace(MazeGeometry(), **maze)


def shipped_value(value: float) -> float:
    """A point estimate's value as the simulator's default: three significant digits.

    >>> shipped_value(1315.148873616579), shipped_value(0.002283943364024965)
    (1320.0, 0.00228)
    """
    return float(f"{value:.3g}")


def ships(point: Mapping[str, float]) -> bool:
    """Whether the simulator's defaults (``SimParams()``, ``MazeGeometry()``) are ``point``,
    each value to :func:`shipped_value`'s digits."""
    rounded = {k: shipped_value(v) for k, v in point.items()}
    return split_values(rounded) == (SimParams(), MazeGeometry())


def _corners(priors: Sequence[Prior]) -> Iterable[dict[str, float]]:
    n = len(priors)
    for k in range(2**n):
        yield {p.name: (p.high if k >> i & 1 else p.low) for i, p in enumerate(priors)}


def validate(priors: Priors) -> list[str]:
    """Every problem of ``priors`` at once (empty when none), each naming the parameter.

    Checked: a known parameter (a field of :class:`~briq.sim.model.SimParams`, as
    ``sim_params_from_dict`` names it, or ``maze.<field>``), given once; ``low < high``;
    the default inside the bounds; a log-uniform prior on positive bounds; each bound
    accepted by the simulator with the other parameters at their defaults; bounds that
    contradict one another: the maze at every corner of its parameters' box (start in
    the band, band over the goal, …) and the simulator at its two all-low / all-high
    corners; and every statistic a name of :data:`STATISTICS`.
    """
    p: list[str] = []
    seen: set[str] = set()
    good: list[Prior] = []
    for q in priors.params:
        if q.name in seen:
            p.append(f"{q.name}: given twice")
            continue
        seen.add(q.name)
        bad = unknown_parameter(q.name)
        if bad:
            p.append(bad)
            continue
        ok = True
        if q.shape not in PRIOR_SHAPES:
            p.append(f"{q.name}: prior must be one of {', '.join(PRIOR_SHAPES)}, got {q.shape!r}")
            ok = False
        if not q.low < q.high:
            p.append(f"{q.name}: bounds out of order, low {q.low!r} is not below high {q.high!r}")
            ok = False
        elif not q.low <= q.default <= q.high:
            p.append(f"{q.name}: default {q.default!r} outside its bounds [{q.low!r}, {q.high!r}]")
        if q.shape == "log-uniform" and q.low <= 0.0:
            p.append(f"{q.name}: a log-uniform prior needs positive bounds, got low {q.low!r}")
            ok = False
        if ok:
            good.append(q)
    sim = [q for q in good if not q.name.startswith("maze.")]
    maze = [q for q in good if q.name.startswith("maze.")]
    for q in sim:
        for end, v in (("low", q.low), ("high", q.high)):
            try:
                split_values({q.name: v})
            except CalibrationError as exc:
                p.append(f"{q.name}: its {end} bound {v!r} is refused by the simulator: {exc}")
    if len(sim) > 1:
        for end in ("low", "high"):
            corner = {q.name: getattr(q, end) for q in sim}
            try:
                split_values(corner)
            except CalibrationError as exc:
                p.append(
                    f"the simulator's bounds contradict one another, all at their {end}: {exc}"
                )
    found: dict[str, dict[str, float]] = {}
    for corner in _corners(maze):
        geometry = replace(
            MazeGeometry(), **{k.removeprefix("maze."): v for k, v in corner.items()}
        )
        for problem in maze_problems(geometry):
            found.setdefault(problem, corner)
    for problem, corner in found.items():
        at = ", ".join(f"{k} = {v:g}" for k, v in corner.items())
        p.append(f"the maze's bounds contradict one another (at {at}): {problem}")
    for s in priors.statistics:
        if s not in STATISTICS:
            p.append(
                f"statistic {s!r}: the simulator cannot produce it (known: {', '.join(STATISTICS)})"
            )
    return p


# ----------------------------------------------------------------------------- statistics


@dataclass(frozen=True, slots=True)
class Episode:
    """What a statistic reads of an episode: its outcome, iterations and lap (None: unknown)."""

    outcome: str
    iterations: int | None = None
    lap_s: float | None = None


def episodes_of(records: Iterable[Any]) -> tuple[Episode, ...]:
    """:class:`~briq.sim.episode.EpisodeRecord` objects (or plain dicts of ``--json``)
    as :class:`Episode` values."""
    out = []
    for r in records:
        if isinstance(r, Mapping):
            outcome, its, lap = r["outcome"], r["iterations"], r["lap_s"]
        else:
            outcome, its, lap = r.result, r.iterations, r.lap_s
        out.append(Episode(str(outcome), int(its), float(lap)))
    return tuple(out)


def quantile(values: Sequence[float], q: float) -> float | None:
    """The ``q`` quantile of ``values`` by :data:`QUANTILE_METHOD` (an observed value);
    None for no values.

    >>> quantile([11, 13, 20, 31, 57], 0.5)
    20.0
    >>> quantile([], 0.5) is None
    True
    """
    if not values:
        return None
    return float(np.percentile(np.asarray(values, dtype=float), 100.0 * q, method=QUANTILE_METHOD))


def _share(flags: Sequence[bool]) -> float | None:
    return sum(flags) / len(flags) if flags else None


def operator_statistics(episodes: Sequence[Episode]) -> dict[str, float | None]:
    """Table 3.1's statistics of operator episodes: success rate, successes' lap quantiles."""
    laps = [e.lap_s for e in episodes if e.outcome == "success" and e.lap_s is not None]
    return {
        "ch3.success_rate": _share([e.outcome == "success" for e in episodes]),
        "ch3.lap_q10_s": quantile(laps, 0.10),
        "ch3.lap_q50_s": quantile(laps, 0.50),
        "ch3.lap_q90_s": quantile(laps, 0.90),
    }


def first_statistics(mode: str, runs: Sequence[Sequence[Episode]]) -> dict[str, float | None]:
    """The untrained phase's statistics: episodes 1–8 of every run of ``mode``, pooled."""
    first = [e for run in runs for e in run[:FIRST]]
    its = [float(e.iterations) for e in first if e.iterations is not None]
    return {
        f"{mode}.first8_success_rate": _share([e.outcome == "success" for e in first]),
        f"{mode}.first8_iterations_q25": quantile(its, 0.25),
        f"{mode}.first8_iterations_q50": quantile(its, 0.50),
        f"{mode}.first8_iterations_q75": quantile(its, 0.75),
    }


def failure_statistics(
    mode: str,
    runs: Sequence[Sequence[Episode]],
    *,
    max_episode_s: float,
    short_iterations: int = 15,
) -> dict[str, float | None]:
    """The failed episodes' lengths over every episode of every run of ``mode``, pooled:
    their iterations' :data:`QUANTILES`, the share within ``short_iterations`` and the share
    that lasted to the episode limit (a lap of at least ``max_episode_s``). Their number
    is not a statistic (it would give the success rate away)."""
    failed = [e for run in runs for e in run if e.outcome != "success"]
    its = [float(e.iterations) for e in failed if e.iterations is not None]
    out: dict[str, float | None] = {
        f"{mode}.failure_iterations_{_PCT[q]}": quantile(its, q) for q in QUANTILES
    }
    out[f"{mode}.failure_share_short"] = _share([v <= short_iterations for v in its])
    laps = [e.lap_s for e in failed if e.lap_s is not None]
    out[f"{mode}.failure_share_at_limit"] = _share([v >= max_episode_s for v in laps])
    return out


def pace_statistic(mode: str, runs: Sequence[Sequence[Episode]]) -> dict[str, float | None]:
    """Seconds per iteration of ``mode``: all laps over all iterations (Tables 4.3–4.4's totals)."""
    eps = [e for run in runs for e in run if e.iterations is not None and e.lap_s is not None]
    n = sum(e.iterations or 0 for e in eps)
    return {f"{mode}.s_per_iteration": sum(e.lap_s or 0.0 for e in eps) / n if n else None}


def heldin_statistics(
    operator: Sequence[Episode],
    learners: Mapping[str, Sequence[Sequence[Episode]]],
    probe: Mapping[str, float],
    *,
    max_episode_s: float = 1500.0,
    short_iterations: int = 15,
) -> dict[str, float | None]:
    """Every statistic of :data:`STATISTICS` from simulated episodes.

    Args:
        operator: chapter 3's scripted operator on ``open_ch3`` under chapter 3's
            protocol (Table 3.1: 10 episodes per run).
        learners: for each of :data:`MODES`, runs of an untrained chapter-4 learner,
            each its episodes in order (the thesis': 32); episodes 1–8 make the
            untrained phase, all of them the failure lengths and the pace.
        probe: :func:`puff_probe`'s ``probe.head_follow_p`` and ``probe.rear_follow_p``.

    Returns:
        name -> value, None where the run gives none (no success to time, no failure).
    """
    missing = [m for m in MODES if m not in learners]
    if missing:
        raise CalibrationError(f"learners: no runs of mode {', '.join(missing)}")
    out = operator_statistics(operator)
    for m in MODES:
        out |= first_statistics(m, learners[m])
    for m in MODES:
        out |= failure_statistics(
            m, learners[m], max_episode_s=max_episode_s, short_iterations=short_iterations
        )
    for m in MODES:
        out |= pace_statistic(m, learners[m])
    for k in ("probe.head_follow_p", "probe.rear_follow_p"):
        out[k] = float(probe[k]) if k in probe else None
    return {k: out[k] for k in STATISTICS}


# ----------------------------------------------------------------------------- the thesis'


@dataclass(frozen=True, slots=True)
class Target:
    """An observed statistic: ``value`` to match (``kind`` "point"), or a bound the
    simulator must keep (``"at_least"``, ``"at_most"``: the one-puff constraint, ours)."""

    value: float
    kind: str = "point"


TARGET_KINDS = ("point", "at_least", "at_most")


def _thesis_episodes(table: Mapping[str, Any]) -> tuple[Episode, ...]:
    return tuple(
        Episode(str(e["outcome"]), e.get("iterations"), e.get("lap_s")) for e in table["episodes"]
    )


def observed_statistics(heldin: Mapping[str, Any]) -> dict[str, Target]:
    """The thesis' held-in statistics (``briq/data/heldin.toml``'s content), by the names of
    :data:`STATISTICS`, each computed as :func:`heldin_statistics` computes the simulator's
    where the episodes are kept (Table 3.1, episodes 1–8) and read off the file where only
    the summary is (failure quantiles and shares, seconds per iteration)."""
    try:
        out: dict[str, float | None] = operator_statistics(_thesis_episodes(heldin["table_3_1"]))
        tables = {"ch4": heldin["table_4_3"], "ch4-simple": heldin["table_4_4"]}
        for m in MODES:
            out |= first_statistics(m, [_thesis_episodes(tables[m])])
        fail = heldin["failures"]
        if tuple(fail["quantiles"]) != QUANTILES or fail["quantile_method"] != QUANTILE_METHOD:
            raise CalibrationError(
                f"held-in failures: expected quantiles {QUANTILES} by {QUANTILE_METHOD}, got "
                f"{fail['quantiles']} by {fail['quantile_method']}"
            )
        for m in MODES:
            f = fail[m]
            for q, v in zip(QUANTILES, f["iterations_quantiles"], strict=True):
                out[f"{m}.failure_iterations_{_PCT[q]}"] = float(v)
            out[f"{m}.failure_share_short"] = float(f["share_within_short"])
            out[f"{m}.failure_share_at_limit"] = float(f["share_at_limit"])
            out[f"{m}.s_per_iteration"] = float(
                heldin["seconds_per_iteration"][m]["s_per_iteration"]
            )
        rel = heldin["reliability"]
        targets = {k: Target(v) for k, v in out.items() if v is not None}
        targets["probe.head_follow_p"] = Target(float(rel["head_follow_min"]), "at_least")
        targets["probe.rear_follow_p"] = Target(float(rel["rear_follow_max"]), "at_most")
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, CalibrationError):
            raise
        raise CalibrationError(f"held-in data: missing or ill-typed {exc}") from None
    missing = [s for s in STATISTICS if s not in targets]
    if missing:
        raise CalibrationError(f"held-in data gives no {', '.join(missing)}")
    return {k: targets[k] for k in STATISTICS}


def _heldin_from_dict(d: Any, source: str) -> dict[str, Any]:
    if not isinstance(d, dict):
        raise CalibrationError(f"{source}: expected a table")
    return d


HELDIN: Kind[dict[str, Any]] = Kind(
    "held-in data", "briq.data", ("heldin",), (".toml", ".json"), _heldin_from_dict, _priors_error
)
"""The thesis' held-in data as shipped-or-file data (:func:`briq.data.load`)."""


def load_heldin(name_or_path: str = "heldin") -> dict[str, Any]:
    """The shipped held-in data (``briq/data/heldin.toml``), or a file's."""
    return load(HELDIN, name_or_path)


# ----------------------------------------------------------------------------- distance


def _scale_floors() -> Mapping[str, float]:
    table_3_1 = 10  # Table 3.1's trials (lines 1411-1433; heldin.toml's, a test checks)
    out = {"ch3.success_rate": 1.0 / table_3_1}
    out |= {f"{m}.first8_success_rate": 1.0 / FIRST for m in MODES}
    return MappingProxyType(out)


SCALE_FLOORS: Final = _scale_floors()
"""The smallest scale of a share of the thesis' episodes: one episode's worth, 1/n of the
thesis' n (Table 3.1's 10 trials; the 8 untrained episodes of each chapter-4 table), the
least difference its data can show. Without it a share the prior's worlds almost never
move is weighed by their rare exceptions: the first shipped run (263128b) gave the
fuzzy learner's untrained success (0 in all 100 pilot runs) a scale of ``inf``, weight
0, and the simple one's (6 runs of 100 above 0) 0.030, a quarter of the binomial spread
of a share of 8 at the thesis' 1 in 8 (0.117).
The failure shares get none: their n is the number of failures, held out."""


def robust_scales(
    samples: Sequence[Mapping[str, float | None]], floors: Mapping[str, float] | None = None
) -> dict[str, float]:
    """Each statistic's robust spread over ``samples`` (prior predictive runs): the median
    absolute deviation × 1.4826 (the standard deviation for normal data), or, when that
    is 0, the interquartile range / 1.349, or, when that is 0 too, the standard deviation;
    never below its ``floors`` entry (:data:`SCALE_FLOORS` in a calibration; a floored
    statistic no sample gives gets its floor). A statistic constant over the samples (or
    given by fewer than two) and without a floor gets ``inf``: it cannot tell parameters
    apart, and :func:`distance` weighs it 0.

    Raises:
        CalibrationError: a floor that is not a finite positive number, naming it.

    >>> robust_scales([{"a": 1.0}, {"a": 2.0}, {"a": 3.0}])["a"]
    1.4826
    >>> robust_scales([{"a": 0.0}, {"a": 0.0}], {"a": 0.125})["a"]
    0.125
    """
    floors = {} if floors is None else floors
    for k, f in floors.items():
        if not (is_finite_number(f) and f > 0.0):
            raise CalibrationError(
                f"the scale floor of {k} must be a positive number, got {show(f)}"
            )
    names = sorted({k for s in samples for k in s} | set(floors))
    out = {}
    for k in names:
        v = np.asarray([s[k] for s in samples if s.get(k) is not None], dtype=float)
        spread = 0.0
        if v.size >= 2 and np.ptp(v) > 0.0:  # equal values: numpy's std can still be 1e-16
            spread = 1.4826 * float(np.median(np.abs(v - np.median(v))))
            if spread == 0.0:
                q1, q3 = np.percentile(v, [25.0, 75.0])
                spread = float(q3 - q1) / 1.349
            if spread == 0.0:
                spread = float(np.std(v))
        spread = max(spread, floors.get(k, 0.0))
        out[k] = spread if spread > 0.0 else math.inf
    return out


def deviation(sim: float | None, target: Target, scale: float) -> float:
    """One statistic's scaled deviation, capped at :data:`MISSING_TERM`: ``|sim − value| /
    scale`` for a point, ``max(0, value − sim) / scale`` for "at_least", ``max(0, sim −
    value) / scale`` for "at_most"; a statistic the run could not give counts the cap.

    >>> deviation(3.0, Target(1.0), 2.0), deviation(0.9, Target(0.8, "at_least"), 0.1)
    (1.0, 0.0)
    """
    if target.kind not in TARGET_KINDS:
        raise CalibrationError(
            f"target kind must be one of {', '.join(TARGET_KINDS)}, got {target.kind!r}"
        )
    if not scale > 0.0:
        raise CalibrationError(f"a scale must be positive, got {scale!r}")
    if sim is None or not math.isfinite(sim):
        return MISSING_TERM
    if math.isinf(scale):
        return 0.0
    gap = {"point": abs(sim - target.value), "at_least": target.value - sim,
           "at_most": sim - target.value}[target.kind]  # fmt: skip
    return min(max(gap, 0.0) / scale, MISSING_TERM)


def distance(
    sim: Mapping[str, float | None],
    observed: Mapping[str, Target],
    scales: Mapping[str, float],
    names: Sequence[str] | None = None,
) -> float:
    """The distance between simulated and observed statistics: the root mean square of
    their scaled deviations (:func:`deviation`) over ``names`` (default: every observed one).

    The scale of each is :func:`robust_scales` over prior predictive runs, so that each
    statistic counts in units of how much it varies across the prior, whatever its unit
    (seconds, iterations, a rate). The root mean square keeps the distance's size
    independent of how many statistics are used.

    Raises:
        CalibrationError: a name without an observed value or without a scale.
    """
    use = list(observed) if names is None else list(names)
    bad = [n for n in use if n not in observed or n not in scales]
    if bad or not use:
        raise CalibrationError(
            f"distance: no observed value or scale for {', '.join(bad) or 'any statistic'}"
        )
    terms = [deviation(sim.get(n), observed[n], scales[n]) for n in use]
    return math.sqrt(sum(t * t for t in terms) / len(terms))


# ----------------------------------------------------------------------------- the probe


def puff_probe(
    params: SimParams,
    arena: Arena,
    rng: np.random.Generator,
    *,
    trials: int = 200,
    standoff_mm: float = 230.0,
) -> dict[str, float]:
    """How often ONE puff starts a following bout, at the head and at the rear.

    ``trials`` times per side: an insect at the centre of ``arena`` (``open_ch3``: no wall
    near), facing a uniform random direction, resting in even trials and walking in
    odd ones, its reactivity drawn as chapter 4 draws it (the insect's and the day's
    log-normal factors; unreactive days swapped, as that protocol does); the robot
    ``standoff_mm`` away straight ahead of it ("head") or straight behind ("rear")
    sprays once (:func:`~briq.sim.model.spray_point`), and the insect is stepped for
    the reaction window, ``robot.react_s``. A trial counts when the insect is following
    at some step of it. The thesis' sentences (lines 3001–3007) bound these; the
    numbers 0.8 and 0.3 are ours (``briq/data/heldin.toml``).

    Returns:
        ``{"probe.head_follow_p": ..., "probe.rear_follow_p": ...}``.
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise CalibrationError(f"trials must be a positive integer, got {show(trials)}")
    ip = params.insect
    walls = interior_walls(arena)
    cx, cy = arena.size_mm[0] / 2.0, arena.size_mm[1] / 2.0
    steps = max(1, round(params.robot.react_s / ip.dt_s))
    out = {}
    for side, turn in (("head", 0.0), ("rear", 180.0)):
        hits = 0
        for i in range(trials):
            react = math.exp(rng.normal(0.0, ip.reactivity_sd_insect)) * math.exp(
                rng.normal(0.0, ip.reactivity_sd_day)
            )
            heading = float(rng.uniform(0.0, 360.0))
            insect = Insect(cx, cy, heading, (REST, WALK)[i % 2], 0.0, react, 0.0, 0.0)
            a = math.radians(heading + turn)
            robot = Robot(cx + standoff_mm * math.cos(a), cy + standoff_mm * math.sin(a), 0.0)
            px, py = spray_point(robot, insect, params, walls)
            puffs = (Puff(px, py, 0.0, params.odor.amount),)
            for _ in range(steps):
                insect = insect_step(insect, puffs, arena, params, rng, walls, (robot.x, robot.y))
                if insect.mode == FOLLOW:
                    hits += 1
                    break
        out[f"probe.{side}_follow_p"] = hits / trials
    return out


# ----------------------------------------------------------------------------- one evaluation


def particle_seed(values: Mapping[str, float], root: int) -> int:
    """The seed of one evaluation: a function of the run's ``root`` seed and the point.

    pyabc's parallel samplers reseed numpy's global generator from the OS in every
    worker, so their draws cannot seed a simulation reproducibly; this seed is the
    first 128 bits of the SHA-256 of ``root`` and the point's keys and float bits
    instead (an int for :func:`simulate`): the same point of the same run always
    simulates the same episodes, on any sampler or executor.

    >>> particle_seed({"insect.c_half": 0.3}, 0) == particle_seed({"insect.c_half": 0.3}, 0)
    True
    >>> particle_seed({"insect.c_half": 0.3}, 0) == particle_seed({"insect.c_half": 0.3}, 1)
    False
    """
    import hashlib
    import struct

    if isinstance(root, bool) or not isinstance(root, int) or root < 0:
        raise CalibrationError(f"root must be a non-negative integer, got {show(root)}")
    h = hashlib.sha256(str(root).encode("ascii") + b"|")
    for k in sorted(values):
        h.update(k.encode("utf-8") + b"=" + struct.pack("<d", float(values[k])) + b";")
    return int.from_bytes(h.digest()[:16], "little")


def _shipped_learner(mode: str, arena: Arena, **task: Any) -> Any:
    """``mode``'s shipped learner configuration (SPEC.md's: nothing calibrated) with its
    task on ``arena`` and ``task``'s other fields."""
    from briq.chapters import THESIS as CHAPTERS
    from briq.protocol.chapter import Setup

    c = CHAPTERS[mode].configure(mode, Setup())
    return replace(c, task=replace(c.task, arena=arena, **task))


def simulate(
    values: Mapping[str, float],
    seed: int,
    *,
    base: SimParams | None = None,
    runs: int = 1,
    episodes: int = 32,
    operator_episodes: int = 10,
    probe_trials: int = 200,
    open_arena: Arena | None = None,
) -> dict[str, float | None]:
    """The held-in statistics at one point of the parameter space: one evaluation.

    ``runs`` seeds (children of ``seed``, as ``briq experiment`` spawns them; a sampler
    passes :func:`particle_seed`) of: chapter 3's operator on ``open_ch3`` under chapter
    3's protocol (``operator_episodes``, Table 3.1's 10), both chapter-4 learners,
    untrained at the start, on the maze variant of ``values`` (``episodes``, the
    thesis' 32), and the probe (its own child of ``seed``). The learners are the
    shipped ones (SPEC.md: α, Γ, ε, schedules, rewards and rule bases unchanged); only
    the simulator and the maze come from ``values``. The operator and the learners
    draw from the same seed's children, on different arenas and agents.
    """
    from briq import experiments
    from briq.geometry.arena import load_arena

    params, geometry = split_values(values, base)
    maze = maze_ch4(geometry)
    arena = load_arena("open_ch3") if open_arena is None else open_arena
    ops = experiments.policy_experiment(
        ("operator",), arena, experiments.ch3_params(params),
        seeds=runs, episodes=operator_episodes, seed=seed,
    )  # fmt: skip
    configs = {m: _shipped_learner(m, maze) for m in MODES}
    learned = experiments.experiment(configs, params, seeds=runs, episodes=episodes, seed=seed)
    probe_rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2**31,)))
    probe = puff_probe(params, arena, probe_rng, trials=probe_trials)
    return heldin_statistics(
        [e for r in ops for e in episodes_of(r.by_mode["operator"])],
        {m: [episodes_of(r.by_mode[m]) for r in learned] for m in MODES},
        probe,
        max_episode_s=params.max_episode_s,
    )


# ----------------------------------------------------------------------------- coordinates and the posterior


def coordinate(prior: Prior, value: float) -> float:
    """``value`` in the coordinate the inference samples ``prior`` in: the value itself for
    a uniform prior, its natural logarithm for a log-uniform one (so that a perturbation
    kernel moves a rate from 0.003 to 0.1 in even steps; the prior is then uniform on
    [ln low, ln high], the same distribution).

    >>> coordinate(Prior("x", 1.0, 0.1, 10.0, "log-uniform", "s"), 1.0)
    0.0
    """
    return math.log(value) if prior.shape == "log-uniform" else float(value)


def value_of(prior: Prior, coord: float) -> float:
    """The inverse of :func:`coordinate`, clipped into ``[low, high]`` (``exp`` of a bound's
    logarithm can miss it by an ulp)."""
    v = math.exp(coord) if prior.shape == "log-uniform" else float(coord)
    return min(max(v, prior.low), prior.high)


def values_of(priors: Priors, coords: Mapping[str, float]) -> dict[str, float]:
    """A point in sampling coordinates (:func:`coordinate`) as parameter values, by name."""
    return {p.name: value_of(p, float(coords[p.name])) for p in priors.params}


def draw_prior(priors: Priors, rng: np.random.Generator) -> dict[str, float]:
    """One point from the priors (uniform in each parameter's coordinate), as values."""
    return values_of(
        priors,
        {p.name: float(rng.uniform(coordinate(p, p.low), coordinate(p, p.high)))
         for p in priors.params},
    )  # fmt: skip


def weighted_quantile(values: Sequence[float], weights: Sequence[float], q: float) -> float:
    """The ``q``-quantile of a weighted sample: the smallest value whose cumulative
    normalised weight reaches ``q`` (``inverted_cdf`` with weights; equal weights give
    numpy's ``inverted_cdf``).

    >>> weighted_quantile([3.0, 1.0, 2.0], [1.0, 1.0, 2.0], 0.5)
    2.0
    """
    v = np.asarray(values, dtype=float)
    w = np.asarray(weights, dtype=float)
    if v.shape != w.shape or v.size == 0:
        raise CalibrationError(f"weighted_quantile: {v.size} values and {w.size} weights")
    if not (np.all(np.isfinite(w)) and np.all(w >= 0.0) and w.sum() > 0.0):
        raise CalibrationError("weighted_quantile: weights must be finite, >= 0, not all 0")
    if not 0.0 <= q <= 1.0:
        raise CalibrationError(f"weighted_quantile: q must be in [0, 1], got {q!r}")
    order = np.argsort(v, kind="stable")
    cum = np.cumsum(w[order]) / w.sum()
    return float(v[order][min(int(np.searchsorted(cum, q - 1e-12)), v.size - 1)])


@dataclass(frozen=True, slots=True)
class Posterior:
    """A weighted sample of parameter values: ``points[i]`` (name -> value) with weight
    ``weights[i]`` (normalised to sum 1)."""

    names: tuple[str, ...]
    points: tuple[dict[str, float], ...]
    weights: tuple[float, ...]

    def ess(self) -> float:
        """Kish's effective sample size, 1 / Σ w²."""
        return 1.0 / sum(w * w for w in self.weights)

    def quantile(self, name: str, q: float) -> float:
        return weighted_quantile([p[name] for p in self.points], self.weights, q)

    def point_estimate(self) -> dict[str, float]:
        """Each parameter's weighted marginal median: the simulator's defaults after a
        calibration (inside the priors' box, so a valid maze: :func:`validate` checks the
        box's corners)."""
        return {n: self.quantile(n, 0.5) for n in self.names}

    def draw(self, rng: np.random.Generator, k: int) -> list[dict[str, float]]:
        """``k`` points drawn with replacement by weight (posterior-predictive runs)."""
        idx = rng.choice(len(self.points), size=k, replace=True, p=np.asarray(self.weights))
        return [dict(self.points[i]) for i in idx]


def posterior_from_dict(d: Any, source: str = "posterior") -> Posterior:
    """A :class:`Posterior` from its JSON form ``{"names", "points", "weights"}``
    (``briq calibrate``'s ``posterior.json``), every field checked."""
    if not isinstance(d, Mapping):
        raise CalibrationError(f"{source}: expected a table, got {show(d)}")
    names, points, weights = d.get("names"), d.get("points"), d.get("weights")
    if not (isinstance(names, list) and names and all(isinstance(n, str) for n in names)):
        raise CalibrationError(f"{source}.names: expected a non-empty list of names")
    if not (isinstance(points, list) and isinstance(weights, list) and points
            and len(points) == len(weights)):  # fmt: skip
        raise CalibrationError(f"{source}: points and weights must be lists of one length > 0")
    pts = []
    for i, p in enumerate(points):
        if not (isinstance(p, Mapping) and set(p) == set(names)
                and all(is_finite_number(p[n]) for n in names)):  # fmt: skip
            raise CalibrationError(f"{source}.points[{i}]: expected a finite value for each name")
        pts.append({n: float(p[n]) for n in names})
    if not all(is_finite_number(w) and w >= 0 for w in weights) or sum(weights) <= 0:
        raise CalibrationError(f"{source}.weights: expected finite numbers >= 0, not all 0")
    total = float(sum(weights))
    return Posterior(tuple(names), tuple(pts), tuple(float(w) / total for w in weights))


def posterior_to_dict(post: Posterior) -> dict[str, Any]:
    """The JSON form :func:`posterior_from_dict` reads."""
    return {"names": list(post.names), "points": [dict(p) for p in post.points],
            "weights": list(post.weights)}  # fmt: skip


# ----------------------------------------------------------------------------- predictions


SIMPLE_THRESHOLDS_MM = {"mm": 25.0, "cm": 250.0}
"""Algorithm 3's "25" (lines 1891–1895, no unit) read as mm (briq's default) and as cm."""


def _rates(records: Sequence[Any], n_insects: int) -> tuple[float, list[float]]:
    wins = [r.result == "success" for r in records]
    per = []
    for k in range(n_insects):
        mine = [w for w, r in zip(wins, records, strict=True) if r.insect == k]
        per.append(sum(mine) / len(mine) if mine else math.nan)
    return sum(wins) / len(wins), per


def predict(
    values: Mapping[str, float], seed: int, *, base: SimParams | None = None,
    simple_threshold_mm: float = 25.0,
) -> dict[str, float]:  # fmt: skip
    """The held-out results at one point of the parameter space, as one run of the
    thesis' experiments: Table 4.2 (Exp. 1 ``ch4`` and Exp. 2 ``ch4-simple``, 32 episodes
    each on the point's maze, their difference, Table 4.3's per-insect rates) and Table
    5.3 (Exp. B ``ch5`` and A ``ch5-noshare``, 30 episodes each on ``arena_ch5`` with
    the point's maze, under chapter 5's preset of the point's insect and robot).
    ``simple_threshold_mm`` is Algorithm 3's threshold (:data:`SIMPLE_THRESHOLDS_MM`).
    Nothing here reads the thesis' held-out numbers; `briq calibrate predict` puts them
    beside.
    """
    from briq.sim.model import ch5_sim_params

    params, geometry = split_values(values, base)
    maze = maze_ch4(geometry)
    c4 = {
        "ch4": _shipped_learner("ch4", maze),
        "ch4-simple": _shipped_learner(
            "ch4-simple", maze, simple_threshold=float(simple_threshold_mm)
        ),
    }
    out = _one_run(c4, params, 32, seed, *MODES)
    bed = maze_ch5(geometry)  # arena_ch5: the same test bed with a second robot
    c5 = {m: _shipped_learner(m, bed) for m in ("ch5", "ch5-noshare")}
    return out | _one_run(c5, ch5_sim_params(params), 30, seed, "ch5", "ch5-noshare")


def _one_run(
    configs: Mapping[str, Any], params: SimParams, episodes: int, seed: int,
    treatment: str, control: str,
) -> dict[str, float]:  # fmt: skip
    """One thesis-sized run of a comparison: each mode's success rate and per-insect
    rates, and the treatment's lead over the control."""
    from briq import experiments

    (run,) = experiments.experiment(dict(configs), params, seeds=1, episodes=episodes, seed=seed)
    out: dict[str, float] = {}
    for m in configs:
        rate, per = _rates(run.by_mode[m], params.n_insects)
        out[f"{m}.success_rate"] = rate
        out |= {f"{m}.insect_{k + 1}_rate": v for k, v in enumerate(per)}
    out[f"{treatment}.difference"] = (
        out[f"{treatment}.success_rate"] - out[f"{control}.success_rate"]
    )
    return out


def thesis_heldout(thesis: Mapping[str, Mapping[str, Any]]) -> dict[str, float]:
    """The thesis' held-out numbers under :func:`predict`'s names, from ``briq/data/thesis.toml``'s
    content (``briq.experiments.THESIS``): read only to print them beside the predictions."""
    out: dict[str, float] = {}
    for m in ("ch4", "ch4-simple", "ch5", "ch5-noshare"):
        t = thesis[m]
        out[f"{m}.success_rate"] = t["successes"] / t["episodes"]
        out |= {f"{m}.insect_{k + 1}_rate": float(v) for k, v in enumerate(t["per_insect"])}
    out["ch4.difference"] = out["ch4.success_rate"] - out["ch4-simple.success_rate"]
    out["ch5.difference"] = out["ch5.success_rate"] - out["ch5-noshare.success_rate"]
    return out


def interval_lines(
    title: str, rows: Sequence[tuple[str, Sequence[float], float | None, float | None]],
    level: float = 0.9,
) -> list[str]:  # fmt: skip
    """A table of statistics: each ``(name, samples, thesis, extra)`` as its median and central
    ``level`` interval over the finite samples beside the thesis' value (``extra``: a value
    shown in a last column, e.g. the shipped defaults', or None)."""
    lo, hi = (1.0 - level) / 2.0, 1.0 - (1.0 - level) / 2.0
    head = (
        f"{'statistic':36}  {'median':>9}  {f'{level:.0%} interval':>21}  {'thesis':>9}  {'in':>3}"
    )
    out = [title, head]
    for name, samples, thesis, _ in rows:
        v = [s for s in samples if s is not None and math.isfinite(s)]
        if not v:
            out.append(f"{name:36}  {'-':>9}  {'(no value)':>21}  {_fmt(thesis):>9}  {'-':>3}")
            continue
        w = [1.0] * len(v)
        a, m, b = (weighted_quantile(v, w, q) for q in (lo, 0.5, hi))
        inside = "-" if thesis is None else ("yes" if a <= thesis <= b else "no")
        out.append(
            f"{name:36}  {_fmt(m):>9}  {f'[{_fmt(a)}, {_fmt(b)}]':>21}  {_fmt(thesis):>9}  {inside:>3}"
        )
    return out


def _fmt(v: float | None) -> str:
    if v is None:
        return "-"
    return f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"
