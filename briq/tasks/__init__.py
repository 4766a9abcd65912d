"""Tasks: what a robot perceives, what earns a reward, when an episode ends, where it acts.

A task is a frozen spec implementing :class:`briq.tasks.task.Task`: ``perceive``,
``reward``, ``terminal``, ``allowed_actions`` and ``action_target`` with one set of
signatures, and the sizes ``n_states`` and ``n_actions`` of its spaces, from which its
agent (:mod:`briq.agents`) sizes its tables. ``reward`` takes the robot and
``allowed_actions`` the points already taken this iteration, which a team
(:mod:`briq.agents.team`) gives and a one-robot learner leaves at their defaults.
Chapter 4's is :class:`briq.tasks.ch4.Ch4Task`, chapter 5's (two robots, 24 action
points, a field per area) :class:`briq.tasks.ch5.Ch5Task`. Chapter 6's two levels, its
observations and decisions are the functions and types of :mod:`briq.tasks.ch6` (why
they are no ``Task``: :mod:`briq.tasks.task`).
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
from briq.tasks.task import Task

__all__ = [
    "Ch4Task",
    "Ch5Task",
    "Observation",
    "ObservationError",
    "Percept",
    "ReactionError",
    "Snapshot",
    "Task",
    "action_point",
    "action_points",
    "check_observation",
    "distance_changes",
    "fuzzy_reward",
    "simple_reward",
    "state_index",
]
