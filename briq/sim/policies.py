"""Scripted policies for calibration, and the agent that plays one in the simulator's loop.

- :func:`operator_action` is what the human operator of chapter 3 did: puff on the
  head side of the insect, on the side of the sub-goal. Of the eight action points
  it takes the one nearest the sub-goal's direction among the three at the head
  (the heading's sector and its two neighbours), so the insect is turned a little
  at a time.
- :func:`random_action` picks one of the eight points uniformly.

:class:`PolicyAgent` answers the protocol's observations with a policy's action
point, following the sub-goals by Algorithm 1 itself; it never ends an episode
(the simulator's loop ends it at the goal, a restricted cell, a collision or the
time limit).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from briq.geometry.angles import direction_deg, sector8, wrap_angle
from briq.geometry.arena import Arena, location_cell, next_area, subgoal
from briq.protocol.messages import EpisodeEnd, Hello, Message
from briq.sim.world import Pose
from briq.tasks.reaction import STANDOFF_MM, action_point

Policy = Callable[[Pose, tuple[float, float], np.random.Generator], int]


def operator_action(pose: Pose, goal: tuple[float, float], rng: np.random.Generator) -> int:
    """The chapter-3 operator: the head-side action point nearest the sub-goal's direction."""
    x, y, heading = pose.insect
    if (x, y) == goal:
        return sector8(heading) - 1
    g = direction_deg((x, y), goal)
    h_sec = sector8(heading) - 1
    candidates = ((h_sec - 1) % 8, h_sec, (h_sec + 1) % 8)
    return min(candidates, key=lambda a: abs(wrap_angle(45.0 * a - g + 180.0) - 180.0))


def random_action(pose: Pose, goal: tuple[float, float], rng: np.random.Generator) -> int:
    """One of the eight action points, uniformly."""
    return int(rng.integers(8))


POLICIES: dict[str, Policy] = {"operator": operator_action, "random": random_action}


@dataclass(frozen=True, slots=True)
class PolicyAgent:
    """A scripted policy as an agent of :func:`briq.sim.run_episode`; its state is the area."""

    policy: Policy
    arena: Arena
    rng: np.random.Generator
    standoff_mm: float = STANDOFF_MM

    def start(self) -> int:
        """The state to begin with: the arena's start area."""
        return self.arena.start_area

    def respond(self, area: int, message: Message) -> tuple[int, dict[str, Any]]:
        if isinstance(message, Hello):
            return area, {"type": "hello", "arena": {"name": self.arena.name}}
        if isinstance(message, EpisodeEnd):
            reply = {"type": "episode_end", "result": message.result, "reason": message.reason}
            return self.arena.start_area, reply
        o = message.observation
        x, y, _ = o.insect
        area = next_area(area, location_cell(x, y, self.arena), self.arena)
        goal = subgoal(area, self.arena)
        seen = Pose(o.t, o.insect, (*o.robot, o.robot_heading or 0.0))
        a = self.policy(seen, goal, self.rng)
        tx, ty = action_point((x, y), a, self.standoff_mm)
        entry = {"robot": message.robot_ids[0], "action": a, "target": {"x": tx, "y": ty}}
        return area, {"type": "actions", "area": area, "actions": [entry]}
