"""Tasks: what a robot perceives, what earns a reward, when an episode ends, where it acts.

A task is a frozen spec with methods ``perceive``, ``reward``, ``terminal``,
``allowed_actions`` and ``action_target`` and the sizes ``n_states`` and
``n_actions`` of its spaces, from which its agent (:mod:`briq.agents`) sizes its
tables. Chapter 5's ``reward`` and ``allowed_actions`` also take the robot and the
points already taken, so a team (:mod:`briq.agents.team`), not the one-robot
learner, learns on it. Chapter 4's is :class:`briq.tasks.ch4.Ch4Task`, chapter 5's (two robots, 24 action
points, a field per area) :class:`briq.tasks.ch5.Ch5Task`. Chapter 6's two levels, its
observations and decisions are the functions and types of :mod:`briq.tasks.ch6`.
"""

from briq.tasks.ch4 import Ch4Task, Percept, state_index
from briq.tasks.ch5 import Ch5Task
from briq.tasks.observation import Observation, ObservationError, Snapshot, check_observation
from briq.tasks.reaction import (
    ReactionError,
    action_point,
    action_points,
    distance_changes,
    fuzzy_reward,
    simple_reward,
)

__all__ = [
    "Ch4Task",
    "Ch5Task",
    "Observation",
    "ObservationError",
    "Percept",
    "ReactionError",
    "Snapshot",
    "action_point",
    "action_points",
    "check_observation",
    "distance_changes",
    "fuzzy_reward",
    "simple_reward",
    "state_index",
]
