"""What one robot's learner (:mod:`briq.agents.tabular`) and a team (:mod:`briq.agents.team`) share.

The checks of their schedules, the schedules of a config file, the episode tallies,
and the readers of a saved state's fields: one home each, so that a robot and a
team refuse the same bad value with the same message.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from briq.codec import is_finite_number, show
from briq.geometry.arena import Arena
from briq.rl.schedules import Schedule, Schedules
from briq.tasks.observation import RESULTS, Snapshot

SCHEDULED = ("alpha", "gamma", "epsilon")
COUNTS = ("successes", "failures", "aborted", "total_iterations")


class LearnerError(ValueError):
    """A config, a saved state or a call the learner cannot take; says what and why."""


def refuse(problems: list[str]) -> None:
    """Raise one :class:`LearnerError` naming every problem, if there is any."""
    if problems:
        raise LearnerError("; ".join(problems))


@dataclass(frozen=True, slots=True, eq=False, kw_only=True)
class Progress:
    """Where a learner or a team stands in its episodes, and how they ended.

    The counters of the episode under way (``outcome`` is set when a step ended it, and
    cleared by its end) and the tallies over every episode ended: what
    :func:`briq.agents.agent.observe` counts, :func:`briq.agents.agent.close` resets and
    tallies, and a saved state holds (:func:`progress_dict`, :func:`progress_from`).
    Keyword-only, so that a learner's own fields come first in its constructor.
    """

    episode: int = 0
    iteration: int = 0
    area: int = 1
    episode_start_t: float | None = None
    outcome: str | None = None
    successes: int = 0
    failures: int = 0
    aborted: int = 0
    total_iterations: int = 0


def schedule_problems(schedules: Schedules) -> list[str]:
    """Every schedule that leaves [0, 1] (α, Γ, ε are rates)."""
    p = []
    for name in SCHEDULED:
        s: Schedule = getattr(schedules, name)
        if not (0.0 <= s.floor <= s.start <= 1.0):
            p.append(f"schedule {name} must stay within [0, 1], got {s!r}")
    return p


def tallied(counts: Progress, result: str) -> dict[str, int]:
    """The tallies after an episode that ended in ``result``."""
    if result not in RESULTS:
        raise LearnerError(f"result must be one of {', '.join(RESULTS)}, got {result!r}")
    return {
        "successes": counts.successes + (result == "success"),
        "failures": counts.failures + (result == "failure"),
        "aborted": counts.aborted + (result == "aborted"),
    }


# ----------------------------------------------------------------------------- config files


def unknown_keys(d: Any, keys: tuple[str, ...], whose: str = "") -> list[str]:
    """A problem for every key of a config file (dict form) that is not one of ``keys``.

    Raises :class:`LearnerError` when ``d`` is not an object. ``whose`` follows the
    key in the message (``" for a team"``).
    """
    if not isinstance(d, dict):
        raise LearnerError(f"config must be an object/table, got {type(d).__name__}")
    return [
        f"unknown config key {k!r}{whose} (expected {', '.join(sorted(keys))})"
        for k in d
        if k not in keys
    ]


def schedule_from(where: str, v: Any, problems: list[str]) -> Schedule | None:
    """A config file's schedule: a number (a constant) or ``{start, delta, floor}``.

    Without ``floor`` a schedule with a ``delta`` decays to 0 and one without stays at
    ``start``. A bad value is added to ``problems`` (None returned).
    """
    if is_finite_number(v):
        return Schedule.constant(float(v))
    if isinstance(v, dict):
        unknown = set(v) - {"start", "delta", "floor"}
        if unknown:
            problems.append(
                f"{where}: unknown field(s) {', '.join(sorted(unknown))} (expected start, delta, floor)"
            )
            return None
        if "start" not in v or not all(is_finite_number(x) for x in v.values()):
            problems.append(f"{where}: expected {{start, delta, floor}} numbers, got {v!r}")
            return None
        start = float(v["start"])
        try:
            return Schedule(
                start,
                float(v.get("delta", 0.0)),
                float(v.get("floor", start if not v.get("delta") else 0.0)),
            )
        except ValueError as exc:
            problems.append(f"{where}: {exc}")
            return None
    problems.append(f"{where}: expected a number or {{start, delta, floor}}, got {v!r}")
    return None


def schedules_from(d: dict[str, Any], base: Schedules, problems: list[str]) -> Schedules:
    """``base`` with the ``alpha``, ``gamma``, ``epsilon`` a config file sets."""
    sch = {}
    for name in SCHEDULED:
        sch[name] = getattr(base, name)
        if name in d:
            s = schedule_from(name, d[name], problems)
            if s is not None:
                sch[name] = s
    return Schedules(sch["alpha"], sch["gamma"], sch["epsilon"])


# ----------------------------------------------------------------------------- saved states


def snapshot_dict(s: Snapshot) -> dict[str, Any]:
    """A snapshot as JSON-ready data (``others`` only when there are other robots)."""
    out: dict[str, Any] = {"t": s.t, "insect": list(s.insect), "robot": list(s.robot)}
    if s.others:
        out["others"] = [list(xy) for xy in s.others]
    return out


def real(v: Any) -> float:
    """A JSON number as a float; anything else (a string, a bool, 1e400) is a TypeError."""
    if not is_finite_number(v):
        raise TypeError(v)
    return float(v)


def index(v: Any) -> int:
    """A JSON integer; 5.9, "5" or true is a TypeError (never truncated)."""
    if type(v) is not int:
        raise TypeError(v)
    return v


def reals(v: Any, n: int) -> tuple[float, ...]:
    """``n`` JSON numbers as floats, or a TypeError."""
    if not isinstance(v, list) or len(v) != n:
        raise TypeError(v)
    return tuple(real(x) for x in v)


def snapshot_from(at: Any) -> Snapshot:
    """The snapshot :func:`snapshot_dict` wrote; a malformed one raises KeyError, TypeError
    or ValueError (the caller names the field)."""
    ins, rob = reals(at["insect"], 3), reals(at["robot"], 2)
    others = at.get("others", [])
    if not isinstance(others, list):
        raise TypeError(others)
    oth = tuple(reals(xy, 2) for xy in others)
    return Snapshot(
        real(at["t"]), (ins[0], ins[1], ins[2]), (rob[0], rob[1]),
        tuple((xy[0], xy[1]) for xy in oth),
    )  # fmt: skip


def q_from(raw: Any, shape: tuple[int, ...], problems: list[str]) -> npt.NDArray[np.float64]:
    """A saved Q-table (nested lists) of ``shape`` as a read-only array; on a problem, zeros
    and the problem named: not nested lists, the first entry that is not a finite number
    (by its index: ``q[i][j]...``; numpy would take "1.5" and true), or another shape."""
    zero = np.zeros(shape)
    zero.setflags(write=False)
    dims = " x ".join(map(str, shape))

    def lists(v: Any, depth: int) -> bool:
        return depth == len(shape) or (
            isinstance(v, list) and bool(v) and all(lists(x, depth + 1) for x in v)
        )

    def first_bad(v: Any, at: tuple[int, ...]) -> tuple[tuple[int, ...], Any] | None:
        if len(at) == len(shape):
            return None if is_finite_number(v) else (at, v)
        for i, x in enumerate(v):
            bad = first_bad(x, (*at, i))
            if bad is not None:
                return bad
        return None

    if not lists(raw, 0):
        problems.append(f"q must be a {dims} array of numbers")
        return zero
    bad = first_bad(raw, ())
    if bad is not None:
        problems.append(f"q{''.join(f'[{i}]' for i in bad[0])} must be finite, got {show(bad[1])}")
        return zero
    try:
        arr = np.array(raw, dtype=np.float64)
    except ValueError:  # ragged
        arr = np.zeros(0)
    if arr.shape != shape:
        problems.append(f"q must be {dims}, got shape {arr.shape}")
        return zero
    arr.setflags(write=False)
    return arr


MAX_COUNT = 2**53
"""The largest count a saved state holds: every JSON parser reads it exactly."""


def count(d: Mapping[str, Any], key: str, problems: list[str]) -> int:
    """A saved non-negative integer (within :data:`MAX_COUNT`), or 0 and a problem."""
    v = d.get(key)
    if not (type(v) is int and 0 <= v <= MAX_COUNT):
        problems.append(f"{key} must be a non-negative integer, got {show(v)}")
        return 0
    return v


def progress_from(d: dict[str, Any], arena: Arena, problems: list[str]) -> dict[str, Any]:
    """The episode counters a saved state holds (episode, iteration, area,
    episode_start_t, outcome and the tallies), as keyword arguments; every bad one is
    added to ``problems``."""
    episode, iteration = count(d, "episode", problems), count(d, "iteration", problems)
    area = d.get("area")
    if type(area) is not int or area not in arena.areas():
        problems.append(f"area must be one of {arena.areas()}, got {show(area)}")
        area = arena.start_area
    est = d.get("episode_start_t")
    if est is not None and not is_finite_number(est):
        problems.append(f"episode_start_t must be a finite number or null, got {show(est)}")
        est = None
    outcome = d.get("outcome")
    if outcome not in (None, "success", "failure"):
        problems.append(f"outcome must be null, success or failure, got {show(outcome)}")
        outcome = None
    raw_tallies = d.get("tallies")
    tallies: dict[str, Any] = raw_tallies if isinstance(raw_tallies, dict) else {}
    if not tallies:
        problems.append("tallies must be an object")
    return {
        "episode": episode,
        "iteration": iteration,
        "area": area,
        "episode_start_t": None if est is None else float(est),
        "outcome": outcome,
        **{k: count(tallies, k, problems) for k in COUNTS},
    }


def tallies_dict(counts: Progress) -> dict[str, int]:
    """The tallies of a learner or a team as a saved state holds them."""
    return {k: getattr(counts, k) for k in COUNTS}


def progress_dict(agent: Any) -> dict[str, Any]:
    """The episode counters, the pending action and the tallies of a learner or a team as a
    saved state holds them, in its order (:func:`progress_from` reads the counters back).

    The pending action's fields come in their order, ``at`` as :func:`snapshot_dict`
    writes it and tuples as lists.
    """
    p = agent.pending
    pending: dict[str, Any] | None = None
    if p is not None:
        pending = {"at": snapshot_dict(p.at)}
        for f in fields(p)[1:]:
            v = getattr(p, f.name)
            pending[f.name] = list(v) if isinstance(v, tuple) else v
    return {
        "episode": agent.episode,
        "iteration": agent.iteration,
        "area": agent.area,
        "episode_start_t": agent.episode_start_t,
        "pending": pending,
        "outcome": agent.outcome,
        "tallies": tallies_dict(agent),
    }
