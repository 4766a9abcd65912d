"""What a chapter gives the protocol: the interface :func:`briq.protocol.handle` and the
state file are written against, for every mode (#22).

A *chapter* (:mod:`briq.chapters` holds the thesis' three and the registry) is one
object that declares its modes and answers, for a config it built itself, every
question the protocol asks: how to read an observation, what to answer, when an
episode is in progress, how to close one, what a state file holds of its learner.
:func:`briq.protocol.handle` does the rest once, for every mode: ``hello``, the
``episode_end`` with no episode in progress, the robot ids, the message's ``id``
echoed, the update count. The config and the learner (``brain``) are the chapter's
own types: the protocol never looks inside them.

A bad message raises one of :data:`briq.protocol.BAD_MESSAGE` (a chapter raises
:class:`~briq.protocol.messages.ProtocolError` for its own problems) and changes nothing.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from briq.protocol.messages import EpisodeEnd

if TYPE_CHECKING:
    from briq.protocol.controller import ControllerParams


class ChapterError(ValueError):
    """A chapter cannot be configured as asked (an option it does not take, a bad
    file); the message names the option or the file and the value."""


@dataclass(frozen=True, slots=True)
class Setup:
    """The options a chapter is configured from, as the shell read them.

    ``arena`` and ``rulebase`` are shipped names or paths (None: the mode's own);
    ``config`` is the content of a ``--config`` file (None: none given), named
    ``config_source`` in messages; ``explain``: a reward's firing table in each reply.
    A chapter refuses an option it does not take, naming it.
    """

    arena: str | None = None
    rulebase: str | None = None
    config: Any = None
    config_source: str = "config"
    explain: bool = False


class ObservationLike(Protocol):
    """What the protocol reads of a chapter's parsed observation: the robots' ids, in
    the order the line gave them, and the message's ``id``."""

    @property
    def robot_ids(self) -> tuple[Any, ...]: ...

    @property
    def id(self) -> Any: ...


class Chapter(Protocol):
    """A chapter as the protocol sees it (module docstring).

    ``name`` is the chapter's (``"ch4"``); ``modes`` maps each ``--mode`` it serves to a
    one-line help. ``config`` and ``brain`` below are the chapter's own types.
    """

    @property
    def name(self) -> str: ...

    @property
    def modes(self) -> Mapping[str, str]: ...

    def configure(self, mode: str, setup: Setup) -> Any:
        """The learner's config for ``mode``; a ChapterError names a bad option or file."""
        ...

    def n_robots(self, config: Any) -> int:
        """How many robots each observation carries."""
        ...

    def init(self, config: Any) -> Any:
        """A fresh learner."""
        ...

    def parse_observation(self, config: Any, obj: Mapping[str, Any]) -> ObservationLike:
        """An ``observation`` line (a JSON object) → the chapter's message; ProtocolError if bad."""
        ...

    def encode(self, config: Any, message: Any) -> dict[str, Any]:
        """A message as the JSON object a controller over a pipe reads (``parse``'s inverse)."""
        ...

    def check_reply(self, config: Any, obj: Any) -> dict[str, Any]:
        """A controller's reply, checked strictly (``briq sim``): returned unchanged, or a
        ProtocolError naming the field."""
        ...

    def stage(self, config: Any, sim: Mapping[str, Any] | None, source: str = "sim-config") -> Any:
        """The simulator's stage for ``config`` (:class:`briq.sim.Stage`), its parameters
        overridden by ``sim`` (a ``--sim-config`` file's content, named ``source``); a
        ChapterError names a bad one."""
        ...

    @property
    def experiments(self) -> Mapping[str, Any]:
        """``briq experiment NAME`` → its design (:class:`briq.experiments.Design`)."""
        ...

    @property
    def run_length(self) -> tuple[int | None, int | None]:
        """``briq run``'s default length: (episodes, actions), either None (no bound)."""
        ...

    def keeps(self, record: dict[str, Any]) -> bool:
        """Whether :meth:`run_report` needs this record of the loop (most need none)."""
        ...

    def run_report(
        self, mode: str, config: Any, stage: Any, seed: int, first_episode: int,
        episodes: list[Any], brain: Any, kept: list[dict[str, Any]],
    ) -> list[str]:  # fmt: skip
        """What ``briq run`` prints after a run: its episodes (``EpisodeRecord``), the
        learner after it, and the loop's records :meth:`keeps` asked for."""
        ...

    def sim_report(
        self, config: Any, stage: Any, episodes: list[Any], kept: list[dict[str, Any]],
        compare: str | None,
    ) -> list[str]:  # fmt: skip
        """What ``briq sim`` prints after it played a controller of this chapter: what
        the simulator saw (its episodes and the records :meth:`keeps` asked for; the
        learner is the controller's, in another process), beside the thesis' column
        ``compare`` (one of :attr:`thesis_columns`, or None)."""
        ...

    @property
    def thesis_columns(self) -> tuple[str, ...]:
        """The thesis' columns ``briq sim --compare`` may set this chapter's runs beside."""
        ...

    def hello(self, params: ControllerParams, brain: Any) -> dict[str, Any]:
        """The reply to ``hello`` (:func:`briq.protocol.replies.hello_reply` and the
        chapter's platform)."""
        ...

    def in_progress(self, brain: Any) -> bool:
        """Whether an episode has begun and not been closed."""
        ...

    def episode(self, brain: Any) -> int:
        """The number of the current (or next) episode, as replies count it."""
        ...

    def end(
        self,
        params: ControllerParams,
        brain: Any,
        msg: EpisodeEnd,
        robot_ids: tuple[Any, ...] | None,
    ) -> tuple[Any, dict[str, Any]]:
        """The shim's ``episode_end`` of an episode in progress: (closed learner, reply)."""
        ...

    def observe(
        self, params: ControllerParams, brain: Any, msg: Any, rng: np.random.Generator
    ) -> tuple[Any, dict[str, Any]]:
        """An observation: (learner, reply); an observation that ends the episode closes it."""
        ...

    def learner_to_dict(self, config: Any, brain: Any) -> dict[str, Any]:
        """What a state file holds under ``learner``."""
        ...

    def state_fields(self, brain: Any) -> dict[str, Any]:
        """The chapter's own fields of the state file, beside the envelope (often none)."""
        ...

    def from_saved(self, config: Any, saved: Mapping[str, Any]) -> Any:
        """The learner a state file holds (its ``learner`` and the chapter's own fields),
        checked against ``config``; a ValueError names the problem."""
        ...

    def migrate(self, saved: Mapping[str, Any]) -> Mapping[str, Any]:
        """A state file saved by an older briq, as this one writes it (often unchanged)."""
        ...

    def conflicts(self, config: Any, saved: Mapping[str, Any]) -> list[str]:
        """Where a saved state contradicts ``config`` (refused unless ``--force-config``)."""
        ...

    def saved_config(self, mode: str, saved: Mapping[str, Any]) -> Any:
        """The config a state file was saved under, for ``briq state show``."""
        ...

    def summary(self, config: Any, brain: Any) -> dict[str, Any]:
        """What ``briq state show`` reports of a learner, JSON-ready."""
        ...

    def summary_lines(self, summary: Mapping[str, Any]) -> list[str]:
        """:meth:`summary` as text, a line each."""
        ...
