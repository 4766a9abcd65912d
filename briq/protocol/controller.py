"""The controller behind ``briq step`` as a pure function: ``handle(params, state, message, rng)``.

The shell (``briq step``, or the simulator's loop in process) holds one
:class:`ControllerState` between messages and passes each message through
:func:`handle`, which returns the new state and the reply. A message that
cannot be taken raises one of :data:`BAD_MESSAGE` and changes nothing; the shell
turns it into an error reply. When a message changes nothing (``hello``, an
``episode_end`` with no episode running) the same state object comes back.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from briq import codec
from briq.agents.tabular import (
    Learner,
    LearnerConfig,
    LearnerError,
    end_episode,
    episode_in_progress,
    step,
)
from briq.fuzzy.rulebase import RuleBase
from briq.geometry.angles import AngleError
from briq.geometry.arena import Arena, ArenaError
from briq.protocol.messages import EpisodeEnd, Hello, Message, ProtocolError
from briq.protocol.replies import decision_reply, episode_end_reply, error_reply, hello_reply
from briq.tasks.ch4 import Ch4Task
from briq.tasks.observation import ObservationError
from briq.tasks.reaction import ReactionError

MODES = {"ch4": "fuzzy", "ch4-simple": "simple"}
"""``briq step --mode`` → the chapter-4 task's reward mode (Exp. 1, Exp. 2)."""

BAD_MESSAGE = (
    ProtocolError,
    LearnerError,
    ObservationError,
    ArenaError,
    ReactionError,
    AngleError,
)
"""What a message that cannot be taken raises (an error reply, never a crash)."""


def mode_config(mode: str, arena: Arena, rulebase: RuleBase) -> LearnerConfig:
    """The learner's config for a ``--mode`` (the chapter-4 schedules)."""
    if mode not in MODES:
        raise LearnerError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    return LearnerConfig(Ch4Task(arena=arena, reward_mode=MODES[mode], rulebase=rulebase))


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """What a controller is run with: the mode, the learner's config, the seed it reports."""

    mode: str
    config: LearnerConfig
    seed: int | None = None
    explain: bool = False
    n_robots: int = 1


@dataclass(frozen=True, slots=True)
class ControllerState:
    """What a controller holds between messages: the learner, the robots' ids, and
    ``updates``, how many messages have changed the learner since it was created."""

    learner: Learner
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
    new, reply = _answer(params, state, message, rng)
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
        if not episode_in_progress(lr):
            reply = episode_end_reply(None, message.reason, lr.episode, 0, message.id, False)
            return state, reply
        reply = episode_end_reply(
            message.result, message.reason, lr.episode, lr.iteration, message.id, True
        )
        return replace(state, learner=end_episode(cfg, lr, message.result)), reply
    known = state.robot_ids
    if known is not None and message.robot_ids != known:
        unknown = [i for i in message.robot_ids if i not in known]
        shown = ", ".join(codec.dumps(i) for i in known)
        raise ProtocolError(
            f"observation.robots: robot id {codec.dumps(unknown[0] if unknown else message.robot_ids[0])} "
            f"was not there before (known: {shown})"
        )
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
