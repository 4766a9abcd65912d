"""One robot learning alone: Algorithm 2 as a pure step over a task (chapter 4).

``params`` (a :class:`LearnerConfig`: the task and the schedules) stay apart from
the learned state (a :class:`Learner`), as in Gymnasium's functional env::

    learner = init_learner(params)
    learner, decision = step(params, learner, observation, rng)   # per observation
    learner = end_episode(params, learner, result)                 # per episode

Every call returns a new learner and leaves its arguments unchanged. One
observation ends the previous action (its t_e) and starts the next, in stages:
check the observation (:func:`briq.tasks.check_observation`), perceive
(area, sub-goal, state), reward the previous action, test for the episode's end,
update Q(s, a) (eq. 2.5; a terminal state adds 0, and so does the end of the
iteration or time budget: Algorithm 2 ends the episode there and the thesis does not
separate the two, where Gymnasium would call the budget a truncation), and unless the episode ended
choose the next action ε-greedily (:func:`briq.rl.epsilon_greedy`).

The reward of an action is measured from the poses when spraying began
(``spray_start``; without it the previous observation stands for t_s) to this
observation. A learner whose episode ended refuses further observations until
:func:`end_episode`, which tallies the result and resets the per-episode fields;
the Q-table carries over ("load previous states and values", Algorithm 2), and
α, Γ, ε follow the schedules by episode (eq. 4.9, 4.10). An action still pending at
``end_episode`` (an aborted episode) is dropped unrewarded.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from briq.codec import show
from briq.rl.qtable import epsilon_greedy, q_update, zero_table
from briq.rl.schedules import PRESETS, Schedule, Schedules
from briq.tasks.ch4 import TASK_KEYS, Ch4Task, task_changes
from briq.tasks.observation import (
    RESULTS,
    Observation,
    Snapshot,
    check_observation,
    is_finite_number,
)

FloatArray = npt.NDArray[np.float64]
SCHEMA = "briq.learner/1"


class LearnerError(ValueError):
    """A config, a saved state or a call the learner cannot take; says what and why."""


@dataclass(frozen=True, slots=True)
class LearnerConfig:
    """A tabular learner's parameters: its task and its schedules (defaults: Exp. 1)."""

    task: Ch4Task = field(default_factory=Ch4Task)
    schedules: Schedules = PRESETS["ch4"]

    def problems(self) -> list[str]:
        """Every reason this config cannot run (empty when it can)."""
        p = self.task.problems()
        for name in ("alpha", "gamma", "epsilon"):
            s: Schedule = getattr(self.schedules, name)
            if not (0.0 <= s.floor <= s.start <= 1.0):
                p.append(f"schedule {name} must stay within [0, 1], got {s!r}")
        return p


@dataclass(frozen=True, slots=True)
class Pending:
    """The action under way: chosen at ``at`` in state ``state`` toward sub-goal ``goal``."""

    at: Snapshot
    state: int
    action: int
    goal: tuple[float, float]


@dataclass(frozen=True, slots=True, eq=False)
class Learner:
    """What a learner has learned and counted; ``q`` is a read-only float64 array.

    Shaped (task.n_states, task.n_actions). Holding an array, a learner compares
    by identity: compare ``learner_to_dict`` forms, or ``numpy.array_equal`` on ``q``.
    """

    q: FloatArray
    episode: int = 0
    iteration: int = 0
    area: int = 1
    episode_start_t: float | None = None
    pending: Pending | None = None
    outcome: str | None = None  # set when step ended the episode; cleared by end_episode
    successes: int = 0
    failures: int = 0
    aborted: int = 0
    total_iterations: int = 0


@dataclass(frozen=True, slots=True)
class Decision:
    """What one observation led to (see the module docstring)."""

    state: int
    heading_sector: int
    goal_sector: int
    area: int
    subgoal: tuple[float, float]
    action: int | None
    target: tuple[float, float] | None
    explored: bool
    reward: float | None
    dd: float | None
    de: float | None
    outcome: str | None
    reason: str | None
    episode: int
    iteration: int


def alpha(config: LearnerConfig, learner: Learner) -> float:
    """α of the learner's current episode."""
    return config.schedules.alpha.value_at(learner.episode)


def gamma(config: LearnerConfig, learner: Learner) -> float:
    """Γ of the learner's current episode."""
    return config.schedules.gamma.value_at(learner.episode)


def epsilon(config: LearnerConfig, learner: Learner) -> float:
    """ε of the learner's current episode."""
    return config.schedules.epsilon.value_at(learner.episode)


def init_learner(config: LearnerConfig | None = None) -> Learner:
    """A fresh learner: Q = 0 (every action of every state a tie), episode 0."""
    cfg = LearnerConfig() if config is None else config
    problems = cfg.problems()
    if problems:
        raise LearnerError("; ".join(problems))
    task = cfg.task
    return Learner(q=zero_table(task.n_states, task.n_actions), area=task.arena.start_area)


def step(
    config: LearnerConfig, learner: Learner, observation: Observation, rng: np.random.Generator
) -> tuple[Learner, Decision]:
    """One observation → the reward of the previous action, the update, the next action."""
    if learner.outcome is not None:
        raise LearnerError(
            f"episode {learner.episode} is over ({learner.outcome}): call end_episode before the next observation"
        )
    task, pend = config.task, learner.pending
    check_observation(observation, None if pend is None else pend.at.t, task.arena.size_mm)
    seen = task.perceive(learner.area, observation.insect)
    start_t = observation.t if learner.episode_start_t is None else learner.episode_start_t
    now = observation.snapshot()
    end = task.terminal(seen, learner.iteration, observation.t - start_t)
    reward = dd = de = None
    q = learner.q
    if pend is not None:
        reward, dd, de = task.reward(observation.spray_start or pend.at, now, pend.goal)
        q = q_update(
            q, pend.state, pend.action, reward, seen.state,
            alpha=alpha(config, learner), gamma=gamma(config, learner), terminal=end is not None,
        )  # fmt: skip
    action = target = new_pending = None
    explored = False
    if end is None:
        allowed = task.allowed_actions(seen)
        action, explored = epsilon_greedy(q[seen.state], epsilon(config, learner), rng, allowed)
        target = task.action_target((observation.insect[0], observation.insect[1]), action)
        new_pending = Pending(now, seen.state, action, seen.goal)
    acted = int(action is not None)
    new = Learner(
        q=q,
        episode=learner.episode,
        iteration=learner.iteration + acted,
        area=seen.area,
        episode_start_t=start_t,
        pending=new_pending,
        outcome=None if end is None else end[0],
        successes=learner.successes,
        failures=learner.failures,
        aborted=learner.aborted,
        total_iterations=learner.total_iterations + acted,
    )
    decision = Decision(
        state=seen.state,
        heading_sector=seen.heading_sector,
        goal_sector=seen.goal_sector,
        area=seen.area,
        subgoal=seen.goal,
        action=action,
        target=target,
        explored=explored,
        reward=reward,
        dd=dd,
        de=de,
        outcome=None if end is None else end[0],
        reason=None if end is None else end[1],
        episode=learner.episode,
        iteration=new.iteration,
    )
    return new, decision


def episode_in_progress(learner: Learner) -> bool:
    """Whether an observation has started an episode that :func:`end_episode` has not closed."""
    return learner.episode_start_t is not None


def end_episode(config: LearnerConfig, learner: Learner, result: str) -> Learner:
    """Close the episode: tally ``result``, advance the schedules, reset per-episode fields.

    Raises :class:`LearnerError` when no episode is in progress (no observation since
    the last end): there is nothing to tally.
    """
    if result not in RESULTS:
        raise LearnerError(f"result must be one of {', '.join(RESULTS)}, got {result!r}")
    if not episode_in_progress(learner):
        raise LearnerError(
            f"no episode in progress (episode {learner.episode} has had no observation): "
            "nothing to end"
        )
    return replace(
        learner,
        episode=learner.episode + 1,
        iteration=0,
        area=config.task.arena.start_area,
        episode_start_t=None,
        pending=None,
        outcome=None,
        successes=learner.successes + (result == "success"),
        failures=learner.failures + (result == "failure"),
        aborted=learner.aborted + (result == "aborted"),
    )


# ----------------------------------------------------------------------------- persistence


def _snap_dict(s: Snapshot) -> dict[str, Any]:
    return {"t": s.t, "insect": list(s.insect), "robot": list(s.robot)}


def learner_to_dict(learner: Learner, config: LearnerConfig) -> dict[str, Any]:
    """A JSON-ready dict of everything learned and counted, and what it was learned under.

    The task's reward mode, arena and rule base are recorded beside the learning, and
    :func:`learner_from_dict` checks them. No pickle anywhere.
    """
    p = learner.pending
    task = config.task
    return {
        "schema": SCHEMA,
        "mode": task.reward_mode,
        "arena": task.arena.name,
        "rulebase": task.rulebase.name,
        "q": learner.q.tolist(),
        "episode": learner.episode,
        "iteration": learner.iteration,
        "area": learner.area,
        "episode_start_t": learner.episode_start_t,
        "pending": None
        if p is None
        else {"at": _snap_dict(p.at), "state": p.state, "action": p.action, "goal": list(p.goal)},
        "outcome": learner.outcome,
        "tallies": {
            "successes": learner.successes,
            "failures": learner.failures,
            "aborted": learner.aborted,
            "total_iterations": learner.total_iterations,
        },
    }


def _count(d: dict[str, Any], key: str, problems: list[str]) -> int:
    v = d.get(key)
    if not (type(v) is int and 0 <= v <= 2**53):
        problems.append(f"{key} must be a non-negative integer, got {show(v)}")
        return 0
    return v


def _q_from(raw: Any, shape: tuple[int, int], problems: list[str]) -> FloatArray:
    q = zero_table(*shape)
    rows = raw if isinstance(raw, list) else []
    if not all(isinstance(r, list) for r in rows) or not rows:
        problems.append(f"q must be a {shape[0]} x {shape[1]} array of numbers")
        return q
    for i, r in enumerate(rows):  # numpy would take "1.5" and true as numbers
        for j, v in enumerate(r):
            if not is_finite_number(v):
                problems.append(f"q[{i}][{j}] must be finite, got {show(v)}")
                return q
    arr = np.array(raw, dtype=np.float64) if len({len(r) for r in rows}) == 1 else np.zeros(0)
    if arr.shape != shape:
        problems.append(f"q must be {shape[0]} x {shape[1]}, got shape {arr.shape}")
    elif not np.isfinite(arr).all():
        i, j = np.argwhere(~np.isfinite(arr))[0]
        problems.append(f"q[{i}][{j}] must be finite, got {float(arr[i, j])!r}")
    else:
        arr.setflags(write=False)
        return arr
    return q


def _real(v: Any) -> float:
    """A JSON number as a float; anything else (a string, a bool, 1e400) is a TypeError."""
    if not is_finite_number(v):
        raise TypeError(v)
    return float(v)


def _index(v: Any) -> int:
    """A JSON integer; 5.9, "5" or true is a TypeError (never truncated)."""
    if type(v) is not int:
        raise TypeError(v)
    return v


def _reals(v: Any, n: int) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n:
        raise TypeError(v)
    return tuple(_real(x) for x in v)


def _pending_from(p: Any, shape: tuple[int, int], problems: list[str]) -> Pending | None:
    if p is None:
        return None
    try:
        at = p["at"]
        ins, rob, goal = _reals(at["insect"], 3), _reals(at["robot"], 2), _reals(p["goal"], 2)
        snap = Snapshot(_real(at["t"]), (ins[0], ins[1], ins[2]), (rob[0], rob[1]))
        pending = Pending(snap, _index(p["state"]), _index(p["action"]), (goal[0], goal[1]))
    except (KeyError, TypeError, ValueError, IndexError):
        problems.append(
            f"pending must be null or {{at: {{t, insect, robot}}, state, action, goal}} of "
            f"numbers (integer state and action), got {show(p)}"
        )
        return None
    if not (0 <= pending.state < shape[0] and 0 <= pending.action < shape[1]):
        problems.append(f"pending: state {pending.state} or action {pending.action} out of range")
    return pending


def learner_from_dict(d: Any, config: LearnerConfig) -> Learner:
    """Rebuild a learner saved by :func:`learner_to_dict`; every problem is named.

    The state must have this schema version and have been written for the same
    reward mode and arena as ``config``; the Q-table must have the task's shape and
    be finite.
    """
    if not isinstance(d, dict):
        raise LearnerError(f"learner state must be an object, got {type(d).__name__}")
    if d.get("schema") != SCHEMA:
        raise LearnerError(f"schema must be {SCHEMA!r}, got {d.get('schema')!r}")
    task = config.task
    problems: list[str] = []
    if d.get("mode") != task.reward_mode:
        problems.append(
            f"state was written for reward mode {d.get('mode')!r}, not {task.reward_mode!r}"
        )
    if d.get("arena") != task.arena.name:
        problems.append(f"state was written for arena {d.get('arena')!r}, not {task.arena.name!r}")
    shape = (task.n_states, task.n_actions)
    q = _q_from(d.get("q"), shape, problems)
    episode = _count(d, "episode", problems)
    iteration = _count(d, "iteration", problems)
    area = d.get("area")
    if type(area) is not int or area not in task.arena.areas():
        problems.append(f"area must be one of {task.arena.areas()}, got {show(area)}")
        area = task.arena.start_area
    est = d.get("episode_start_t")
    if est is not None and not is_finite_number(est):
        problems.append(f"episode_start_t must be a finite number or null, got {show(est)}")
    outcome = d.get("outcome")
    if outcome not in (None, "success", "failure"):
        problems.append(f"outcome must be null, success or failure, got {show(outcome)}")
    raw_tallies = d.get("tallies")
    tallies: dict[str, Any] = raw_tallies if isinstance(raw_tallies, dict) else {}
    if not tallies:
        problems.append("tallies must be an object")
    counts = {
        k: _count(tallies, k, problems)
        for k in ("successes", "failures", "aborted", "total_iterations")
    }
    pending = _pending_from(d.get("pending"), shape, problems)
    if problems:
        raise LearnerError("; ".join(problems))
    return Learner(
        q=q,
        episode=episode,
        iteration=iteration,
        area=area,
        episode_start_t=None if est is None else float(est),
        pending=pending,
        outcome=outcome,
        **counts,
    )


# ----------------------------------------------------------------------------- config files

CONFIG_KEYS = ("alpha", "gamma", "epsilon", *TASK_KEYS)


def _schedule_from(where: str, v: Any, problems: list[str]) -> Schedule | None:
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


def config_from_dict(d: Any, base: LearnerConfig) -> LearnerConfig:
    """``base`` with the learning parameters of a config file (dict form) applied.

    Keys: ``alpha``, ``gamma``, ``epsilon`` (a number for a constant, or
    ``{start, delta, floor}``; without ``floor`` a schedule with a ``delta`` decays to
    0 and one without stays at ``start``), and the task's ``max_iterations``, ``max_seconds``,
    ``standoff_mm``, ``simple_threshold``. Unknown keys and bad values are all
    reported at once.
    """
    if not isinstance(d, dict):
        raise LearnerError(f"config must be an object/table, got {type(d).__name__}")
    problems = [
        f"unknown config key {k!r} (expected {', '.join(sorted(CONFIG_KEYS))})"
        for k in d
        if k not in CONFIG_KEYS
    ]
    sch = {}
    for name in ("alpha", "gamma", "epsilon"):
        sch[name] = getattr(base.schedules, name)
        if name in d:
            s = _schedule_from(name, d[name], problems)
            if s is not None:
                sch[name] = s
    task = replace(base.task, **task_changes(d, problems))
    cfg = LearnerConfig(task, Schedules(sch["alpha"], sch["gamma"], sch["epsilon"]))
    problems += cfg.problems()
    if problems:
        raise LearnerError("; ".join(problems))
    return cfg
