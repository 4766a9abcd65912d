"""One agent: the interface every learner implements, and the step a robot and a team share.

:class:`Agent` is six functions with one set of signatures: ``init``, ``step``,
``end_episode``, ``in_progress``, ``to_dict``, ``from_dict``. Each learner's module
is an agent, under these names beside its older ones (``team.step`` is
``team_step``), so a caller holds the module and never asks which chapter it is::

    agent: Agent[LearnerConfig, Learner, Observation, Decision] = briq.agents.tabular
    state = agent.init(config)
    state, decision = agent.step(config, state, observation, rng)
    state = agent.end_episode(config, state, "success")

Chapter 4's robot (:mod:`briq.agents.tabular`) and chapter 5's team
(:mod:`briq.agents.team`) take an observation through one skeleton, :func:`observe`:
refuse an ended episode, check the observation, perceive, test the end, learn from
the previous action, choose the next, count. :func:`close` ends their episodes (the
tally, the per-episode fields reset). A chapter gives only what differs: how it
learns from its pending action and how it chooses, two functions over its own types.

Why one generic step rather than chapter 4 as a team of one robot and one field: the
two keep different states and save different formats (one table; robots × fields
tables beside the rewards the expertise measures need), reward and mask from other
arguments (one robot's poses and the percept; each robot's poses and the points the
robots before it took) and report other decisions. A team of one would turn a
learner into a team and back at every observation and record rewards nobody reads;
the generic step keeps each state as it is and the skeleton once. Chapter 6's
learner (:mod:`briq.agents.hierarchical`) has no step of this shape (its
observation is a camera reading or nothing, its decision a target or a search
command) and implements the interface alone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, Protocol, TypeVar, runtime_checkable

import numpy as np
import numpy.typing as npt

from briq.agents.common import LearnerError, Progress, tallied
from briq.tasks.ch4 import Percept
from briq.tasks.observation import Observation, Snapshot, check_observation

if TYPE_CHECKING:
    from briq.agents.tabular import Learner, LearnerConfig
    from briq.agents.team import Team, TeamConfig

FloatArray = npt.NDArray[np.float64]
C = TypeVar("C", contravariant=True)
S = TypeVar("S")
Obs = TypeVar("Obs", contravariant=True)
D = TypeVar("D", covariant=True)


@runtime_checkable
class Agent(Protocol[C, S, Obs, D]):
    """A learner: its config ``C``, its state ``S``, what it observes and decides.

    Every call is pure: a new state comes back and the arguments are unchanged.
    """

    def init(self, config: C, /) -> S:
        """A state that has learned nothing."""

    def step(
        self, config: C, state: S, observation: Obs, rng: np.random.Generator, /
    ) -> tuple[S, D]:
        """One observation in, the new state and the decision out."""

    def end_episode(self, config: C, state: S, result: str, /) -> S:
        """Close the episode in progress, which ended in ``result`` (success, failure, aborted)."""

    def in_progress(self, state: S, /) -> bool:
        """Whether an observation has started an episode that ``end_episode`` has not closed."""

    def to_dict(self, state: S, config: C, /) -> dict[str, Any]:
        """The state as JSON-ready data, with what it was learned under."""

    def from_dict(self, d: Any, config: C, /) -> S:
        """The state ``to_dict`` wrote, checked against ``config``."""


# The skeleton's two kinds of learner and of config (forward references: their modules use this one).
Cfg = TypeVar("Cfg", "LearnerConfig", "TeamConfig")
A = TypeVar("A", "Learner", "Team")
L = TypeVar("L")
K = TypeVar("K")


@dataclass(frozen=True, slots=True)
class Observed(Generic[L, K]):
    """What :func:`observe` made of one observation; the chapter builds its state and
    decision from it."""

    q: FloatArray  # the tables after learning from the previous action
    learned: L | None  # the chapter's account of that learning (None: nothing was pending)
    chosen: K | None  # the chapter's next action(s) (None: the episode ended)
    progress: dict[str, Any]  # the new state's counters and tallies
    decision: dict[str, Any]  # the decision's fields every chapter has


@dataclass(frozen=True, slots=True, kw_only=True)
class BaseDecision:
    """What every chapter's decision says of one observation: the percept (state, its
    sectors, area and sub-goal) and where the episode stands (``outcome`` and ``reason``
    when it ended here). :func:`observe` gives these fields; a chapter's decision adds
    its actions. Keyword-only, as :func:`observe`'s ``decision`` fills them."""

    state: int
    heading_sector: int
    goal_sector: int
    area: int
    subgoal: tuple[float, float]
    outcome: str | None
    reason: str | None
    episode: int
    iteration: int


def observe(
    config: Cfg,
    agent: A,
    observation: Observation,
    rng: np.random.Generator,
    *,
    end_call: str,
    learn: Callable[[Cfg, A, Any, Snapshot, Snapshot, Percept, bool], tuple[FloatArray, L]],
    choose: Callable[[Cfg, A, FloatArray, Percept, Observation, Snapshot, np.random.Generator], K],
    check: Callable[[Cfg, A, Observation], None] | None = None,
) -> Observed[L, K]:
    """One observation through the skeleton (module docstring); ``learn`` and ``choose``
    are the chapter's.

    ``learn(config, agent, pending, start, now, percept, terminal)`` rewards the
    pending action from ``start`` (t_s: the spray's start, or the observation the
    action was chosen at) to ``now`` (t_e) and returns the updated tables and its
    account; ``choose(config, agent, q, percept, observation, now, rng)`` chooses
    the next action(s) on those tables. ``check`` refuses an observation the chapter
    cannot take before anything else is read; ``end_call`` names the function that
    closes an ended episode, for the message.
    """
    if agent.outcome is not None:
        raise LearnerError(
            f"episode {agent.episode} is over ({agent.outcome}): call {end_call} before the next observation"
        )
    if check is not None:
        check(config, agent, observation)
    task, pend = config.task, agent.pending
    check_observation(observation, None if pend is None else pend.at.t, task.arena.size_mm)
    seen = task.perceive(agent.area, observation.insect)
    start_t = observation.t if agent.episode_start_t is None else agent.episode_start_t
    now = observation.snapshot()
    end = task.terminal(seen, agent.iteration, observation.t - start_t)
    q, learned = agent.q, None
    if pend is not None:
        start = observation.spray_start or pend.at
        q, learned = learn(config, agent, pend, start, now, seen, end is not None)
    chosen = None if end is not None else choose(config, agent, q, seen, observation, now, rng)
    acted = int(chosen is not None)
    outcome, reason = (None, None) if end is None else end
    progress = {
        "episode": agent.episode,
        "iteration": agent.iteration + acted,
        "area": seen.area,
        "episode_start_t": start_t,
        "outcome": outcome,
        "successes": agent.successes,
        "failures": agent.failures,
        "aborted": agent.aborted,
        "total_iterations": agent.total_iterations + acted,
    }
    decision = {
        "state": seen.state,
        "heading_sector": seen.heading_sector,
        "goal_sector": seen.goal_sector,
        "area": seen.area,
        "subgoal": seen.goal,
        "outcome": outcome,
        "reason": reason,
        "episode": agent.episode,
        "iteration": progress["iteration"],
    }
    return Observed(q, learned, chosen, progress, decision)


def in_progress(agent: Progress) -> bool:
    """Whether an observation has started an episode that has not been closed."""
    return agent.episode_start_t is not None


def close(agent: Progress, result: str, start_area: int) -> dict[str, Any]:
    """The fields an episode's end changes: ``result`` tallied, the next episode's
    counters from 0 in ``start_area``, the action still pending (an aborted episode's)
    dropped unrewarded.

    Raises :class:`~briq.agents.common.LearnerError` for a ``result`` that is none of
    ``RESULTS``, or when no episode is in progress (nothing to tally).
    """
    counts = tallied(agent, result)
    if not in_progress(agent):
        raise LearnerError(
            f"no episode in progress (episode {agent.episode} has had no observation): nothing to end"
        )
    return {
        "episode": agent.episode + 1,
        "iteration": 0,
        "area": start_area,
        "episode_start_t": None,
        "pending": None,
        "outcome": None,
        **counts,
    }
