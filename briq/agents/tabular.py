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
choose the next action ε-greedily (:func:`briq.rl.epsilon_greedy`). The stages are
the team's too, and stand once in :func:`briq.agents.agent.observe`; this module
gives its reward and update and its choice. The module is an agent of
:class:`briq.agents.agent.Agent` (``init``, ``step``, ``end_episode``, …).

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

from briq.agents.agent import BaseDecision, close, observe
from briq.agents.agent import in_progress as in_progress  # the agent interface's
from briq.agents.common import LearnerError as LearnerError  # re-exported: its old home
from briq.agents.common import (
    Progress,
    index,
    progress_dict,
    progress_from,
    q_from,
    reals,
    refuse,
    schedule_problems,
    schedules_from,
    snapshot_from,
    unknown_keys,
)
from briq.arguments import instance
from briq.codec import show
from briq.rl.qtable import epsilon_greedy, q_update, zero_table
from briq.rl.schedules import PRESETS, Schedules
from briq.tasks.ch4 import TASK_KEYS, Ch4Task, Percept, task_changes
from briq.tasks.observation import Observation, Snapshot

FloatArray = npt.NDArray[np.float64]
SCHEMA = "briq.learner/1"


@dataclass(frozen=True, slots=True)
class LearnerConfig:
    """A tabular learner's parameters: its task and its schedules (defaults: Exp. 1)."""

    task: Ch4Task = field(default_factory=Ch4Task)
    schedules: Schedules = PRESETS["ch4"]

    def problems(self) -> list[str]:
        """Every reason this config cannot run (empty when it can)."""
        return self.task.problems() + schedule_problems(self.schedules)


@dataclass(frozen=True, slots=True)
class Pending:
    """The action under way: chosen at ``at`` in state ``state`` toward sub-goal ``goal``."""

    at: Snapshot
    state: int
    action: int
    goal: tuple[float, float]


@dataclass(frozen=True, slots=True, eq=False)
class Learner(Progress):
    """What a learner has learned and counted; ``q`` is a read-only float64 array.

    Shaped (task.n_states, task.n_actions). Holding an array, a learner compares
    by identity: compare ``learner_to_dict`` forms, or ``numpy.array_equal`` on ``q``.
    Its episode counters and tallies are a :class:`~briq.agents.common.Progress`'s.
    """

    q: FloatArray
    pending: Pending | None = None


@dataclass(frozen=True, slots=True)
class Decision(BaseDecision):
    """What one observation led to (see the module docstring): the action chosen, and the
    reward of the previous one, beside the percept of a
    :class:`~briq.agents.agent.BaseDecision`."""

    action: int | None
    target: tuple[float, float] | None
    explored: bool
    reward: float | None
    dd: float | None
    de: float | None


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
    cfg = (
        LearnerConfig()
        if config is None
        else instance("config", config, LearnerConfig, LearnerError)
    )
    refuse(cfg.problems())
    task = cfg.task
    return Learner(q=zero_table(task.n_states, task.n_actions), area=task.arena.start_area)


def _learn(
    config: LearnerConfig, learner: Learner, pend: Pending, start: Snapshot, now: Snapshot,
    seen: Percept, terminal: bool,
) -> tuple[FloatArray, tuple[float, float, float]]:  # fmt: skip
    reward, dd, de = config.task.reward(start, now, pend.goal)
    q = q_update(
        learner.q, pend.state, pend.action, reward, seen.state,
        alpha=alpha(config, learner), gamma=gamma(config, learner), terminal=terminal,
    )  # fmt: skip
    return q, (reward, dd, de)


def _choose(
    config: LearnerConfig, learner: Learner, q: FloatArray, seen: Percept,
    observation: Observation, now: Snapshot, rng: np.random.Generator,
) -> tuple[Pending, tuple[float, float], bool]:  # fmt: skip
    task = config.task
    allowed = task.allowed_actions(seen)
    action, explored = epsilon_greedy(q[seen.state], epsilon(config, learner), rng, allowed)
    target = task.action_target((observation.insect[0], observation.insect[1]), action)
    return Pending(now, seen.state, action, seen.goal), target, explored


def step(
    config: LearnerConfig, learner: Learner, observation: Observation, rng: np.random.Generator
) -> tuple[Learner, Decision]:
    """One observation → the reward of the previous action, the update, the next action."""
    o = observe(
        config, learner, observation, rng, end_call="end_episode", learn=_learn, choose=_choose
    )
    reward, dd, de = (None, None, None) if o.learned is None else o.learned
    pending, target, explored = (None, None, False) if o.chosen is None else o.chosen
    new = Learner(q=o.q, pending=pending, **o.progress)
    action = None if pending is None else pending.action
    decision = Decision(
        **o.decision, action=action, target=target, explored=explored, reward=reward, dd=dd, de=de
    )
    return new, decision


def end_episode(config: LearnerConfig, learner: Learner, result: str) -> Learner:
    """Close the episode: tally ``result``, advance the schedules, reset per-episode fields.

    Raises :class:`LearnerError` when no episode is in progress (no observation since
    the last end): there is nothing to tally.
    """
    return replace(learner, **close(learner, result, config.task.arena.start_area))


episode_in_progress = in_progress
"""Whether an observation has started an episode that :func:`end_episode` has not closed."""


# ----------------------------------------------------------------------------- persistence


def learner_to_dict(learner: Learner, config: LearnerConfig) -> dict[str, Any]:
    """A JSON-ready dict of everything learned and counted, and what it was learned under.

    The task's reward mode, arena and rule base are recorded beside the learning, and
    :func:`learner_from_dict` checks them. No pickle anywhere.
    """
    task = config.task
    return {
        "schema": SCHEMA,
        "mode": task.reward_mode,
        "arena": task.arena.name,
        "rulebase": task.rulebase.name,
        "q": learner.q.tolist(),
        **progress_dict(learner),
    }


def _pending_from(p: Any, shape: tuple[int, int], problems: list[str]) -> Pending | None:
    if p is None:
        return None
    try:
        snap, goal = snapshot_from(p["at"]), reals(p["goal"], 2)
        pending = Pending(snap, index(p["state"]), index(p["action"]), (goal[0], goal[1]))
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
    instance("config", config, LearnerConfig, LearnerError)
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
    q = q_from(d.get("q"), shape, problems)
    progress = progress_from(d, task.arena, problems)
    pending = _pending_from(d.get("pending"), shape, problems)
    refuse(problems)
    return Learner(q=q, pending=pending, **progress)


# ----------------------------------------------------------------------------- config files

CONFIG_KEYS = ("alpha", "gamma", "epsilon", *TASK_KEYS)


def config_from_dict(d: Any, base: LearnerConfig) -> LearnerConfig:
    """``base`` with the learning parameters of a config file (dict form) applied.

    Keys: ``alpha``, ``gamma``, ``epsilon`` (a number for a constant, or
    ``{start, delta, floor}``; without ``floor`` a schedule with a ``delta`` decays to
    0 and one without stays at ``start``), and the task's ``max_iterations``, ``max_seconds``,
    ``standoff_mm``, ``simple_threshold``. Unknown keys and bad values are all
    reported at once.
    """
    instance("base", base, LearnerConfig, LearnerError)
    problems = unknown_keys(d, CONFIG_KEYS)
    schedules = schedules_from(d, base.schedules, problems)
    task = replace(base.task, **task_changes(d, problems))
    cfg = LearnerConfig(task, schedules)
    refuse(problems + cfg.problems())
    return cfg


# ----------------------------------------------------------------------------- the agent interface
# With step, end_episode and in_progress, this module is a briq.agents.agent.Agent.

init = init_learner
to_dict = learner_to_dict
from_dict = learner_from_dict
