"""The one interface of a task (#22): what a chapter's learner, its simulator run and its
environment ask of it, with one set of signatures for every chapter that has one.

Chapter 4's :class:`~briq.tasks.Ch4Task` (one robot, 8 action points) and chapter 5's
:class:`~briq.tasks.Ch5Task` (a team, 24 action points, a field per area) implement it,
so the agent skeleton (:mod:`briq.agents.agent`) and the environments
(:mod:`briq.envs`) call one ``reward`` and one ``allowed_actions`` and never ask which
chapter a task is. ``robot`` and ``taken`` are what a team adds; a one-robot task takes
robot 0 and masks only the points already ``taken``.

Chapter 6's two levels (:mod:`briq.tasks.ch6`) are not a task of this shape: their
observation is a camera reading, not an insect's pose in an area, and their decisions
are a behaviour and a cell of the action level, not an action point. They stay
functions of their own, behind the chapter's interface (:mod:`briq.chapters.ch6`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from briq.geometry.arena import Arena
from briq.tasks.ch4 import Percept
from briq.tasks.observation import Snapshot


@runtime_checkable
class Task(Protocol):
    """Perceive, reward, terminal, allowed actions and action target, and the sizes of the
    spaces a learner's tables are sized by."""

    @property
    def arena(self) -> Arena: ...

    @property
    def n_states(self) -> int: ...

    @property
    def n_actions(self) -> int: ...

    def perceive(self, area: int, insect: tuple[float, float, float]) -> Percept:
        """The percept of an insect pose (x, y, heading°) seen while in ``area``."""
        ...

    def reward(
        self, start: Snapshot, end: Snapshot, goal: tuple[float, float], robot: int = 0
    ) -> tuple[float, float, float]:
        """(τ, Δd, Δe) of robot ``robot``'s action from t_s = ``start`` to t_e = ``end``,
        toward ``goal``, the sub-goal the action was chosen for."""
        ...

    def terminal(
        self, percept: Percept, iterations: int, elapsed_s: float
    ) -> tuple[str, str] | None:
        """(outcome, reason) if the episode ends at this percept, else None."""
        ...

    def allowed_actions(self, percept: Percept, taken: tuple[int, ...] = ()) -> Sequence[int]:
        """The actions a robot may choose at ``percept`` once the robots before it in this
        iteration chose ``taken``."""
        ...

    def action_target(self, insect_xy: tuple[float, float], action: int) -> tuple[float, float]:
        """Where a robot goes to spray for ``action`` around the insect at ``insect_xy``."""
        ...
