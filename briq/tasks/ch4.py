"""Chapter 4's task: one robot, one insect, the maze of Fig. 4.1, a fuzzy or simple reward.

The stages one observation passes through, each a small pure function:

1. :meth:`Ch4Task.perceive`: the insect's cell gives the area (Algorithm 1) and so the
   sub-goal; the state is (sector of the insect's heading, sector of the
   direction insect → sub-goal), 8 × 8 = 64 states (:data:`STATES`);
2. :meth:`Ch4Task.reward`: the previous action's (Δd, Δe) (eq. 4.1, 4.2) and its reward,
   fuzzy (Table 4.1) or simple (Algorithm 3);
3. :meth:`Ch4Task.terminal`: the goal area (success), a restricted cell (failure), or the
   budget of iterations or seconds (failure);
4. :meth:`Ch4Task.allowed_actions` and :meth:`Ch4Task.action_target`: the 8 action points
   (:data:`ACTIONS`) at the centres of the sectors, ``standoff_mm`` from the insect.

Choices where the thesis is silent, all here: Δd uses the sub-goal the action was
chosen for at both ends (a switch of area during the action would otherwise make
Δd jump by the distance between two sub-goals and reward the switch, not the
insect's motion); an insect exactly on its sub-goal has goal sector 1; the
stand-off is chapter 5's d1 = 230 mm (:data:`STANDOFF_MM`, SPEC.md §3: chapter 4
prints none, and at 50 mm the e-puck and the beetle overlap); an episode ends at
the thesis' 25 minutes (``max_seconds = 1500``) and has no iteration limit unless
one is configured (the thesis prints none, and one success took 129 iterations).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from briq import geometry
from briq.codec import show
from briq.fuzzy.inference import evaluate
from briq.fuzzy.loading import load_rulebase
from briq.fuzzy.rulebase import RuleBase
from briq.rl.spaces import Discrete, Product
from briq.tasks.observation import Snapshot, is_finite_number
from briq.tasks.reaction import (
    STANDOFF_MM,
    ReactionError,
    action_point,
    distance_changes,
    simple_reward,
)

REWARD_MODES = ("fuzzy", "simple")
STATES = Product((8, 8))
"""(heading sector − 1, goal sector − 1): 64 states."""
ACTIONS = Discrete(8)
"""Action k is the point at the centre of sector k + 1."""
MAX_SECONDS = 1500.0
"""The thesis' 25-minute limit per episode."""


class AreaTask:
    """What chapters 4 and 5 perceive and end alike, over a task's ``arena`` and budget.

    The 64 states of (heading sector, goal sector), :func:`perceive` (the area and
    sub-goal of Algorithm 1) and :func:`terminal` (the goal, a restricted cell, the
    budget): :class:`Ch4Task` and :class:`briq.tasks.ch5.Ch5Task` take these stages
    from here and give their own rewards and actions.
    """

    __slots__ = ()
    arena: geometry.Arena
    max_iterations: int | None
    max_seconds: float | None

    @property
    def n_states(self) -> int:
        return STATES.n

    def perceive(self, area: int, insect: tuple[float, float, float]) -> Percept:
        """The insect's cell, area (Algorithm 1 from ``area``), sub-goal and state (:func:`perceive`)."""
        return perceive(self.arena, area, insect)

    def terminal(
        self, percept: Percept, iterations: int, elapsed_s: float
    ) -> tuple[str, str] | None:
        """(outcome, reason) if the episode ends at this percept, else None (:func:`terminal`)."""
        return terminal(
            self.arena, percept, iterations, elapsed_s, self.max_iterations, self.max_seconds
        )


@dataclass(frozen=True, slots=True)
class Ch4Task(AreaTask):
    """Everything chapter 4's task is configured with (defaults: the thesis' Exp. 1)."""

    arena: geometry.Arena = field(default_factory=lambda: geometry.load_arena("maze_ch4"))
    reward_mode: str = "fuzzy"
    rulebase: RuleBase = field(default_factory=lambda: load_rulebase("reward_ch4"))
    standoff_mm: float = STANDOFF_MM
    simple_threshold: float = 25.0
    max_iterations: int | None = None
    max_seconds: float | None = MAX_SECONDS

    @property
    def n_actions(self) -> int:
        return ACTIONS.n

    def problems(self) -> list[str]:
        """Every reason this task cannot run (empty when it can)."""
        p = []
        if self.reward_mode not in REWARD_MODES:
            p.append(
                f"reward_mode must be one of {', '.join(REWARD_MODES)}, got {self.reward_mode!r}"
            )
        p += budget_problems(self.max_iterations, self.max_seconds)
        if not (math.isfinite(self.standoff_mm) and self.standoff_mm > 0):
            p.append(f"standoff_mm must be positive, got {self.standoff_mm!r}")
        if not (math.isfinite(self.simple_threshold) and self.simple_threshold >= 0):
            p.append(f"simple_threshold must be >= 0, got {self.simple_threshold!r}")
        if len(self.rulebase.inputs) != 2:
            p.append(f"rulebase must take two inputs (dd, de), got {len(self.rulebase.inputs)}")
        return p

    def reward(
        self, start: Snapshot, end: Snapshot, goal: tuple[float, float], robot: int = 0
    ) -> tuple[float, float, float]:
        """(τ, Δd, Δe) of one action from t_s = ``start`` to t_e = ``end`` (eq. 4.1, 4.2).

        ``goal`` is the sub-goal the action was chosen for, used at both ends; ``robot``
        the robot of the snapshots whose position at t_s eq. 4.2 takes (chapter 4 has
        one: 0).
        """
        robots = start.robots
        if not (type(robot) is int and 0 <= robot < len(robots)):
            raise ReactionError(f"robot {robot!r}: the snapshot has {len(robots)} robot(s)")
        dd, de = distance_changes(
            (start.insect[0], start.insect[1]),
            (end.insect[0], end.insect[1]),
            goal,
            goal,
            robots[robot],
        )
        dd, de = float(dd), float(de)  # (x, y) pairs in: floats out
        if self.reward_mode == "fuzzy":
            return evaluate(self.rulebase, dd, de), dd, de
        return simple_reward(dd, de, self.simple_threshold), dd, de

    def allowed_actions(self, percept: Percept, taken: tuple[int, ...] = ()) -> Sequence[int]:
        """Chapter 4 allows every action point in every state (but one already ``taken``)."""
        if not taken:
            return range(ACTIONS.n)
        return [a for a in range(ACTIONS.n) if a not in taken]

    def action_target(self, insect_xy: tuple[float, float], action: int) -> tuple[float, float]:
        """Where the robot goes to spray for ``action``: the action point (SPEC.md §3)."""
        return action_point(insect_xy, action, self.standoff_mm)


@dataclass(frozen=True, slots=True)
class Percept:
    """One observation of the insect, encoded for the learner."""

    cell: tuple[int, int]
    area: int
    goal: tuple[float, float]
    heading_sector: int
    goal_sector: int
    state: int


def perceive(arena: geometry.Arena, area: int, insect: tuple[float, float, float]) -> Percept:
    """The insect's cell, area (Algorithm 1 from ``area``; Algorithm 6 reads the same
    rules), sub-goal and state (heading sector, goal sector); chapters 4 and 5."""
    x, y, heading = insect
    cell = geometry.location_cell(x, y, arena)
    new_area = geometry.next_area(area, cell, arena)
    goal = geometry.subgoal(new_area, arena)
    h_sec = geometry.sector8(heading)
    try:
        g_sec = geometry.sector8(geometry.direction_deg((x, y), goal))
    except geometry.AngleError:
        g_sec = 1  # the insect stands on its sub-goal: no direction, call it sector 1
    return Percept(cell, new_area, goal, h_sec, g_sec, state_index(h_sec, g_sec))


def terminal(
    arena: geometry.Arena,
    percept: Percept,
    iterations: int,
    elapsed_s: float,
    max_iterations: int | None,
    max_seconds: float | None,
) -> tuple[str, str] | None:
    """(outcome, reason) if the episode ends at this percept, else None; chapters 4 and 5.

    Tested in this order: the goal area (success), a restricted cell (failure),
    ``iterations`` actions already taken ≥ ``max_iterations`` if set (failure), and
    ``elapsed_s`` since the episode began ≥ ``max_seconds`` if set (failure).
    """
    if geometry.in_goal(percept.cell, arena):
        return "success", "goal"
    if geometry.is_restricted(percept.cell, arena):
        return "failure", "restricted"
    if max_iterations is not None and iterations >= max_iterations:
        return "failure", "max_iterations"
    if max_seconds is not None and elapsed_s >= max_seconds:
        return "failure", "max_seconds"
    return None


def budget_problems(max_iterations: int | None, max_seconds: float | None) -> list[str]:
    """What is wrong with an episode's budget (chapters 4 and 5; empty when nothing is)."""
    p = []
    if max_iterations is not None and not (
        isinstance(max_iterations, int)
        and not isinstance(max_iterations, bool)
        and max_iterations >= 1
    ):
        p.append(f"max_iterations must be a positive integer or None, got {max_iterations!r}")
    if max_seconds is not None and not (math.isfinite(max_seconds) and max_seconds > 0):
        p.append(f"max_seconds must be positive or None, got {max_seconds!r}")
    return p


def state_index(heading_sector: int, goal_sector: int) -> int:
    """(heading sector, goal sector), each 1…8 → state 0…63 = 8 (h − 1) + (g − 1)."""
    for name, v in (("heading_sector", heading_sector), ("goal_sector", goal_sector)):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral):
            raise ReactionError(f"{name} must be an integer in 1..8, got {show(v)}")
    return STATES.encode(heading_sector - 1, goal_sector - 1)


TASK_KEYS = ("max_iterations", "max_seconds", "standoff_mm", "simple_threshold")


def task_changes(d: dict[str, Any], problems: list[str]) -> dict[str, Any]:
    """The task fields a config file sets (``TASK_KEYS``), bad values added to ``problems``."""
    changes: dict[str, Any] = {}
    if "max_iterations" in d:
        v = d["max_iterations"]
        if v is not None and (isinstance(v, bool) or not isinstance(v, int)):
            problems.append(f"max_iterations: expected a positive integer or null, got {v!r}")
        else:
            changes["max_iterations"] = v
    if "max_seconds" in d:
        v = d["max_seconds"]
        if v is not None and not is_finite_number(v):
            problems.append(f"max_seconds: expected a finite number or null, got {v!r}")
        else:
            changes["max_seconds"] = None if v is None else float(v)
    for key in TASK_KEYS[2:]:
        if key in d:
            v = d[key]
            if not is_finite_number(v):
                problems.append(f"{key}: expected a finite number, got {v!r}")
            else:
                changes[key] = float(v)
    return changes
