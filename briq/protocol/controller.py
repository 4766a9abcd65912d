"""The controller behind ``briq step`` as a pure function: ``handle(params, state, message, rng)``.

The shell (``briq step``, or the simulator's loop in process) holds one
:class:`ControllerState` between messages and passes each message through
:func:`handle`, which returns the new state and the reply. A message that
cannot be taken raises one of :data:`BAD_MESSAGE` and changes nothing; the shell
turns it into an error reply. When a message changes nothing (``hello``, an
``episode_end`` with no episode running) the same state object comes back.
"""

from __future__ import annotations

from dataclasses import Field, dataclass, replace
from typing import Any, ClassVar, Protocol, TypeVar

import numpy as np

from briq import codec
from briq.agents.tabular import (
    Learner,
    LearnerConfig,
    LearnerError,
    end_episode,
    episode_in_progress,
    init_learner,
    learner_from_dict,
    learner_to_dict,
    step,
)
from briq.agents.team import (
    Team,
    TeamConfig,
    end_team_episode,
    init_team,
    team_episode_in_progress,
    team_from_dict,
    team_step,
    team_to_dict,
)
from briq.fuzzy.loading import load_rulebase
from briq.fuzzy.rulebase import RuleBase
from briq.geometry.angles import AngleError
from briq.geometry.arena import Arena, ArenaError, load_arena
from briq.protocol.messages import EpisodeEnd, Hello, Message, ProtocolError
from briq.protocol.replies import (
    decision_reply,
    episode_end_reply,
    error_reply,
    hello_reply,
    sharing_dict,
    team_decision_reply,
)
from briq.tasks.ch4 import Ch4Task
from briq.tasks.ch5 import Ch5Task
from briq.tasks.observation import ObservationError
from briq.tasks.reaction import ReactionError

MODES = {"ch4": "fuzzy", "ch4-simple": "simple"}
"""``briq step --mode`` → the chapter-4 task's reward mode (Exp. 1, Exp. 2)."""
TEAM_MODES = {"ch5": True, "ch5-noshare": False}
"""``briq step --mode`` → whether chapter 5's two robots share (Exp. B, Exp. A)."""
DEFAULTS = {
    "ch4": ("maze_ch4", "reward_ch4"),
    "ch4-simple": ("maze_ch4", "reward_ch4"),
    "ch5": ("arena_ch5", "reward_ch5"),
    "ch5-noshare": ("arena_ch5", "reward_ch5"),
}
"""Each mode's default arena and reward rule base."""

Config = LearnerConfig | TeamConfig
"""A controller's learner: one robot (chapter 4) or a team (chapter 5)."""
Brain = Learner | Team

BAD_MESSAGE = (
    ProtocolError,
    LearnerError,
    ObservationError,
    ArenaError,
    ReactionError,
    AngleError,
)
"""What a message that cannot be taken raises (an error reply, never a crash)."""


def mode_config(mode: str, arena: Arena, rulebase: RuleBase) -> Config:
    """The learner's config for a ``--mode``: chapter 4's schedules, or chapter 5's team."""
    if mode in TEAM_MODES:
        return TeamConfig(Ch5Task(arena=arena, rulebase=rulebase), share=TEAM_MODES[mode])
    if mode not in MODES:
        raise LearnerError(f"mode must be one of {', '.join([*MODES, *TEAM_MODES])}, got {mode!r}")
    return LearnerConfig(Ch4Task(arena=arena, reward_mode=MODES[mode], rulebase=rulebase))


def default_config(mode: str) -> Config:
    """A mode's config on its own arena and rule base (:data:`DEFAULTS`)."""
    arena, rulebase = DEFAULTS[mode]
    return mode_config(mode, load_arena(arena), load_rulebase(rulebase))


def init_brain(config: Config) -> Brain:
    """A fresh learner for ``config``: one robot's or a team's."""
    return init_team(config) if isinstance(config, TeamConfig) else init_learner(config)


def brain_to_dict(brain: Brain, config: Config) -> dict[str, Any]:
    """What a state file holds of the learner (``briq.learner/1`` or ``briq.team/1``)."""
    if isinstance(config, TeamConfig) and isinstance(brain, Team):
        return team_to_dict(brain, config)
    if isinstance(config, LearnerConfig) and isinstance(brain, Learner):
        return learner_to_dict(brain, config)
    raise LearnerError(f"a {type(brain).__name__} does not go with a {type(config).__name__}")


def brain_from_dict(d: Any, config: Config) -> Brain:
    """The learner a state file holds, checked against ``config``."""
    if isinstance(config, TeamConfig):
        return team_from_dict(d, config)
    return learner_from_dict(d, config)


def brain_in_progress(brain: Brain) -> bool:
    """Whether the learner's episode has begun and not been closed."""
    return (
        team_episode_in_progress(brain) if isinstance(brain, Team) else episode_in_progress(brain)
    )


def end_brain_episode(config: Config, brain: Brain, result: str) -> Brain:
    """Close the learner's episode (a team scores and, in mode ch5, shares)."""
    if isinstance(config, TeamConfig) and isinstance(brain, Team):
        return end_team_episode(config, brain, result)
    if isinstance(config, LearnerConfig) and isinstance(brain, Learner):
        return end_episode(config, brain, result)
    raise LearnerError(f"a {type(brain).__name__} does not go with a {type(config).__name__}")


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """What a controller is run with: the mode, the learner's config, the seed it reports."""

    mode: str
    config: Config
    seed: int | None = None
    explain: bool = False

    @property
    def n_robots(self) -> int:
        """How many robots each observation carries: the team's size, or 1."""
        return self.config.n_robots if isinstance(self.config, TeamConfig) else 1


@dataclass(frozen=True, slots=True)
class ControllerState:
    """What a controller holds between messages: the learner, the robots' ids, and
    ``updates``, how many messages have changed the learner since it was created."""

    learner: Brain
    robot_ids: tuple[Any, ...] | None = None
    updates: int = 0


def handle(
    params: ControllerParams, state: ControllerState, message: Message, rng: np.random.Generator
) -> tuple[ControllerState, dict[str, Any]]:
    """One message → (new state, reply). Raises a :data:`BAD_MESSAGE` error for a bad one.

    An observation that ends the episode closes it at once (the reply is
    ``episode_end`` with ``ended_by: briq``), so the next observation starts the next.
    Every reply carries ``updates``: the learner's update count after this message
    (one more than before when the message changed the learner, the same otherwise),
    so that a shim can match what the brain holds with what it has seen.
    """
    return counted(state, *_answer(params, state, message, rng))


class Counted(Protocol):
    """A controller's state: a dataclass that counts its ``updates``."""

    __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

    @property
    def updates(self) -> int: ...


S = TypeVar("S", bound=Counted)


def counted(state: S, new: S, reply: dict[str, Any]) -> tuple[S, dict[str, Any]]:
    """The update count of every mode (docs/protocol.md, "Replies and state agree"):
    ``new`` counts one more than ``state`` when the message changed it (it is another
    object), and the reply says the count."""
    if new is not state:
        new = replace(new, updates=state.updates + 1)
    reply["updates"] = new.updates
    return new, reply


def _answer(
    params: ControllerParams, state: ControllerState, message: Message, rng: np.random.Generator
) -> tuple[ControllerState, dict[str, Any]]:
    cfg, lr = params.config, state.learner
    if isinstance(message, Hello):
        reply = hello_reply(params.mode, cfg.task.arena, lr.episode, params.seed, message.id)
        return state, reply
    if isinstance(message, EpisodeEnd):
        if not brain_in_progress(lr):
            reply = episode_end_reply(None, message.reason, lr.episode, 0, message.id, False)
            return state, reply
        reply = episode_end_reply(
            message.result, message.reason, lr.episode, lr.iteration, message.id, True
        )
        new = end_brain_episode(cfg, lr, message.result)
        if isinstance(new, Team) and isinstance(cfg, TeamConfig):
            reply["sharing"] = sharing_dict(new, cfg.task.fields, state.robot_ids)
        return replace(state, learner=new), reply
    known = state.robot_ids
    if known is not None and message.robot_ids != known:
        unknown = [i for i in message.robot_ids if i not in known]
        shown = ", ".join(codec.dumps(i) for i in known)
        if not unknown:  # the same robots in another order: robot k is the k-th, always
            raise ProtocolError(
                f"observation.robots: the robots must come in the order of the first "
                f"observation ({shown}), got {', '.join(codec.dumps(i) for i in message.robot_ids)}"
            )
        raise ProtocolError(
            f"observation.robots: robot id {codec.dumps(unknown[0])} was not there before "
            f"(known: {shown})"
        )
    if isinstance(cfg, TeamConfig) and isinstance(lr, Team):
        team, td = team_step(cfg, lr, message.observation, rng)
        if td.outcome is not None:
            team = end_team_episode(cfg, team, td.outcome)
        explain_with = cfg.task.rulebase if params.explain else None
        reply = team_decision_reply(td, message.robot_ids, message.id, explain_with)
        if td.outcome is not None:
            reply["sharing"] = sharing_dict(team, cfg.task.fields, message.robot_ids)
        return replace(state, learner=team, robot_ids=message.robot_ids), reply
    if not (isinstance(cfg, LearnerConfig) and isinstance(lr, Learner)):
        raise LearnerError(f"a {type(lr).__name__} does not go with a {type(cfg).__name__}")
    learner, decision = step(cfg, lr, message.observation, rng)
    if decision.outcome is not None:
        learner = end_episode(cfg, learner, decision.outcome)
    # The firing table explains a fuzzy reward only: Algorithm 3's has no table.
    fuzzy = params.explain and cfg.task.reward_mode == "fuzzy"
    explain_with = cfg.task.rulebase if fuzzy else None
    reply = decision_reply(decision, message.robot_ids[0], message.id, explain_with)
    return replace(state, learner=learner, robot_ids=message.robot_ids), reply


@dataclass(frozen=True, slots=True)
class Controller:
    """:func:`handle` as an agent of the simulator's loop (:func:`briq.sim.run_episode`).

    A bad message becomes an error reply with line 0, as over a pipe.
    """

    params: ControllerParams
    rng: np.random.Generator

    def respond(
        self, state: ControllerState, message: Message
    ) -> tuple[ControllerState, dict[str, Any]]:
        try:
            return handle(self.params, state, message, self.rng)
        except BAD_MESSAGE as exc:
            return state, error_reply(0, str(exc))
