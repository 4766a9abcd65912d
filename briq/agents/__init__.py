"""Agents that learn on a task: :mod:`briq.agents.tabular`, one robot (chapter 4)."""

from briq.agents.tabular import (
    Decision,
    Learner,
    LearnerConfig,
    LearnerError,
    Pending,
    alpha,
    config_from_dict,
    end_episode,
    epsilon,
    gamma,
    init_learner,
    learner_from_dict,
    learner_to_dict,
    step,
)

__all__ = [
    "Decision",
    "Learner",
    "LearnerConfig",
    "LearnerError",
    "Pending",
    "alpha",
    "config_from_dict",
    "end_episode",
    "epsilon",
    "gamma",
    "init_learner",
    "learner_from_dict",
    "learner_to_dict",
    "step",
]
