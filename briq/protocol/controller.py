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
from briq.agents.common import LearnerError
from briq.geometry.angles import AngleError
from briq.geometry.arena import ArenaError
from briq.protocol.chapter import Chapter
from briq.protocol.messages import EpisodeEnd, Hello, ProtocolError, parse_with
from briq.protocol.replies import episode_end_reply, error_reply
from briq.tasks.observation import ObservationError
from briq.tasks.reaction import ReactionError

BAD_MESSAGE = (
    ProtocolError,
    LearnerError,
    ObservationError,
    ArenaError,
    ReactionError,
    AngleError,
)
"""What a message that cannot be taken raises (an error reply, never a crash)."""


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """What a controller is run with: its chapter, the mode, the chapter's config for it
    (:meth:`~briq.protocol.chapter.Chapter.configure`), the seed it reports, and whether
    replies explain their reward."""

    chapter: Chapter
    mode: str
    config: Any
    seed: int | None = None
    explain: bool = False

    @property
    def n_robots(self) -> int:
        """How many robots each observation carries."""
        return self.chapter.n_robots(self.config)


@dataclass(frozen=True, slots=True)
class ControllerState:
    """What a controller holds between messages: the learner, the robots' ids, and
    ``updates``, how many messages have changed the learner since it was created."""

    learner: Any
    robot_ids: tuple[Any, ...] | None = None
    updates: int = 0


def handle(
    params: ControllerParams, state: ControllerState, message: Any, rng: np.random.Generator
) -> tuple[ControllerState, dict[str, Any]]:
    """One message → (new state, reply). Raises a :data:`BAD_MESSAGE` error for a bad one.

    An observation that ends the episode closes it at once (the reply is
    ``episode_end`` with ``ended_by: briq``), so the next observation starts the next.
    Every reply carries ``updates``: the learner's update count after this message
    (one more than before when the message changed the learner, the same otherwise),
    so that a shim can match what the brain holds with what it has seen
    (docs/protocol.md, "Replies and state agree"). Everything a mode does of its own
    is its chapter's (:class:`briq.protocol.chapter.Chapter`); the rest is here, once.
    """
    new, reply = _answer(params, state, message, rng)
    if new is not state:  # the message changed the learner: one more update
        new = replace(new, updates=state.updates + 1)
    reply["updates"] = new.updates
    return new, reply


def _answer(
    params: ControllerParams, state: ControllerState, message: Any, rng: np.random.Generator
) -> tuple[ControllerState, dict[str, Any]]:
    chapter, brain = params.chapter, state.learner
    if isinstance(message, Hello):
        return state, _with_id(chapter.hello(params, brain), message.id)
    if isinstance(message, EpisodeEnd):
        if not chapter.in_progress(brain):
            episode = chapter.episode(brain)
            return state, episode_end_reply(None, message.reason, episode, 0, message.id, False)
        brain, reply = chapter.end(params, brain, message, state.robot_ids)
        return replace(state, learner=brain), _with_id(reply, message.id)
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
    brain, reply = chapter.observe(params, brain, message, rng)
    return replace(state, learner=brain, robot_ids=message.robot_ids), _with_id(reply, message.id)


def _with_id(reply: dict[str, Any], msg_id: Any) -> dict[str, Any]:
    """Echo the message's ``id`` (kept in place if the chapter's reply has it already)."""
    if msg_id is not None:
        reply["id"] = msg_id
    return reply


def parse(params: ControllerParams, obj: Any) -> Any:
    """A decoded line → a message of ``params``' mode: ``hello`` and ``episode_end`` as in
    every mode, an observation as its chapter reads it."""
    config = params.config
    return parse_with(obj, lambda o: params.chapter.parse_observation(config, o))


@dataclass(frozen=True, slots=True)
class Controller:
    """:func:`handle` as an agent of the simulator's loop (:func:`briq.sim.run_episode`).

    A bad message becomes an error reply with line 0, as over a pipe.
    """

    params: ControllerParams
    rng: np.random.Generator

    def respond(
        self, state: ControllerState, message: Any
    ) -> tuple[ControllerState, dict[str, Any]]:
        try:
            return handle(self.params, state, message, self.rng)
        except BAD_MESSAGE as exc:
            return state, error_reply(0, str(exc))
