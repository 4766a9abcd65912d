"""Chapter 5's task: two robots, one insect, 24 action points, a field per area.

What one robot k sees and earns, each a small pure function:

1. :meth:`Ch5Task.perceive`: as in chapter 4 (:func:`briq.tasks.ch4.perceive`): the
   insect's cell gives the area and so the sub-goal (Algorithm 6: the next sub-goal
   of the current area until the final area, then the final one), and the state is
   (heading sector, goal sector), 8 × 8 = 64 states. The **field** l of SPEC.md §4 is
   the insect's current area (:meth:`Ch5Task.field_of`): one Q-table per robot and
   field.
2. :meth:`Ch5Task.reward`: robot k's (Δd, Δe) of eq. 5.2, 5.3, where Δe uses robot
   k's own positions at t_s and t_e, and the fuzzy reward of Table 5.1 (rule base
   ``reward_ch5``, τ in [−1, 1]).
3. :meth:`Ch5Task.terminal`: as in chapter 4 (goal, restricted cell, budget), with
   the thesis' 15-minute episodes (§5.3.2: ``max_seconds = 900``).
4. :meth:`Ch5Task.action_target` and :meth:`Ch5Task.allowed_actions`: 24 action
   points, 8 directions × d1, d2, d3 = 230, 260, 290 mm (§5.3.2); action
   ``a = 8 j + k`` is direction k (the centre of sector k + 1, as in chapter 4) at
   distance ``distances_mm[j]``, so actions 0–7 are chapter 4's points at d1.

Two robots never take the same action point in one iteration (§5.3): a robot
chooses among the points not yet taken, the others masked. Our reading of "the
same point": a point nearer than ``separation_mm`` (default 74 mm, an e-puck's
diameter) to one already taken is taken too, since two robots cannot stand there
together: with d1, d2, d3 only 30 mm apart, the three distances of one direction
are one place for two e-pucks. ``separation_mm = 0`` gives the literal reading (only
the identical point is masked). The order in which the robots choose is drawn at
random each iteration (:mod:`briq.agents.team`), so that neither robot always has
the first pick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

from briq import geometry
from briq.fuzzy.inference import evaluate
from briq.fuzzy.loading import load_rulebase
from briq.fuzzy.rulebase import RuleBase
from briq.tasks.ch4 import AreaTask, Percept, budget_problems
from briq.tasks.observation import Snapshot, is_finite_number
from briq.tasks.reaction import ReactionError, action_point, distance_changes

DISTANCES_MM = (230.0, 260.0, 290.0)
"""d1, d2, d3 of §5.3.2 (23, 26, 29 cm)."""
MAX_SECONDS = 900.0
"""The thesis' 15-minute limit per episode (§5.3.2)."""
SEPARATION_MM = 74.0
"""Action points nearer than this to a taken one are taken too: an e-puck's diameter."""


@dataclass(frozen=True, slots=True)
class Ch5Task(AreaTask):
    """Everything chapter 5's task is configured with (defaults: the thesis' §5.3)."""

    arena: geometry.Arena = field(default_factory=lambda: geometry.load_arena("arena_ch5"))
    rulebase: RuleBase = field(default_factory=lambda: load_rulebase("reward_ch5"))
    distances_mm: tuple[float, ...] = DISTANCES_MM
    separation_mm: float = SEPARATION_MM
    max_iterations: int | None = None
    max_seconds: float | None = MAX_SECONDS

    @property
    def n_actions(self) -> int:
        return 8 * len(self.distances_mm)

    @property
    def fields(self) -> tuple[int, ...]:
        """The fields, in table order: the arena's areas (SPEC.md §4)."""
        return self.arena.areas()

    @property
    def n_fields(self) -> int:
        return len(self.fields)

    def problems(self) -> list[str]:
        """Every reason this task cannot run (empty when it can)."""
        p = budget_problems(self.max_iterations, self.max_seconds)
        d = self.distances_mm
        if not (isinstance(d, tuple) and d and all(is_finite_number(v) and v > 0 for v in d)):
            p.append(f"distances_mm must be a tuple of one or more positive numbers, got {d!r}")
        sep = self.separation_mm
        if not (is_finite_number(sep) and sep >= 0):
            p.append(f"separation_mm must be >= 0, got {sep!r}")
        if len(self.rulebase.inputs) != 2:
            p.append(f"rulebase must take two inputs (dd, de), got {len(self.rulebase.inputs)}")
        return p

    def field_of(self, area: int) -> int:
        """The index of ``area``'s field in the tables (its place in :attr:`fields`)."""
        try:
            return self.fields.index(area)
        except ValueError:
            raise ReactionError(f"area {area!r} is not one of the fields {self.fields}") from None

    def reward(
        self, start: Snapshot, end: Snapshot, goal: tuple[float, float], robot: int = 0
    ) -> tuple[float, float, float]:
        """(τ, Δd, Δe) of robot ``robot``'s action from t_s = ``start`` to t_e = ``end``.

        Eq. 5.2 for Δd (toward ``goal``, the sub-goal the action was chosen for, at
        both ends, as in chapter 4), eq. 5.3 for Δe with the robot's own positions at
        t_s and t_e: Δe = |q_b(t_s) − q_k(t_s)| − |q_b(t_e) − q_k(t_e)|; τ from Table 5.1.
        """
        n = len(start.robots)
        if not (0 <= robot < n and len(end.robots) == n):
            raise ReactionError(
                f"robot {robot!r}: the snapshots have {n} and {len(end.robots)} robot(s)"
            )
        dd, de = distance_changes(
            (start.insect[0], start.insect[1]),
            (end.insect[0], end.insect[1]),
            goal,
            goal,
            start.robots[robot],
            end.robots[robot],
        )
        dd, de = float(dd), float(de)
        return evaluate(self.rulebase, dd, de), dd, de

    def action_target(self, insect_xy: tuple[float, float], action: int) -> tuple[float, float]:
        """Where a robot goes to spray for ``action`` = 8 j + k: direction k at ``distances_mm[j]``."""
        if not (isinstance(action, int) and 0 <= action < self.n_actions):
            raise ReactionError(
                f"action must be an integer in 0..{self.n_actions - 1}, got {action!r}"
            )
        j, k = divmod(action, 8)
        return action_point(insect_xy, k, self.distances_mm[j])

    def allowed_actions(self, percept: Percept, taken: tuple[int, ...] = ()) -> list[int]:
        """The action points a robot may choose at ``percept`` when ``taken`` are already
        chosen this iteration.

        A point is masked if it is one of ``taken`` or nearer than ``separation_mm`` to
        one (module docstring); the points move with the insect, so the mask does not
        depend on where it is. Never empty while fewer robots than directions act.
        """
        if not taken:
            return list(range(self.n_actions))
        near = masked_by(self.distances_mm, self.separation_mm)
        out: set[int] = set()
        for b in taken:
            out.update(near[b])
        return [a for a in range(self.n_actions) if a not in out]


@cache  # a pure function of two tuples of floats: the mask of every action point
def masked_by(distances_mm: tuple[float, ...], separation_mm: float) -> tuple[frozenset[int], ...]:
    """For each action a, the points a robot may not take once a is taken: a itself and
    every point nearer than ``separation_mm`` to it (:meth:`Ch5Task.allowed_actions`)."""
    pts = [
        action_point((0.0, 0.0), k, distances_mm[j])
        for j in range(len(distances_mm))
        for k in range(8)
    ]
    return tuple(
        frozenset(b for b, q in enumerate(pts) if b == a or math.dist(p, q) < separation_mm)
        for a, p in enumerate(pts)
    )
