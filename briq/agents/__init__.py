"""Agents that learn on a task.

- :mod:`briq.agents.agent`: the interface every learner's module implements
  (:class:`~briq.agents.agent.Agent`: init, step, end_episode, in_progress, to_dict,
  from_dict) and the one step a robot and a team share (``observe``, ``close``).
- :mod:`briq.agents.tabular`: one robot, Algorithm 2 (chapter 4); its names are
  exported from :mod:`briq`.
- :mod:`briq.agents.team`: chapter 5's robots, Algorithm 4.
- :mod:`briq.agents.expertise`: chapter 5's expertise measures and score and the
  knowledge sharing of Algorithm 5 (eq. 5.10–5.23), batched over robots × fields;
  its names are exported here and from :mod:`briq`.
- :mod:`briq.agents.hierarchical`: chapter 6's behaviour and action levels
  (``hier_step``), exported from :mod:`briq` on first use.
"""

from typing import TYPE_CHECKING

from briq.agents.expertise import (
    ExpertiseError,
    expertise_measures,
    expertise_score,
    measures_of,
    scores_of,
    share_knowledge,
    sharing_round,
    sharing_weights,
)

__all__ = [
    "ExpertiseError",
    "expertise_measures",
    "expertise_score",
    "measures_of",
    "scores_of",
    "share_knowledge",
    "sharing_round",
    "sharing_weights",
]

if TYPE_CHECKING:  # mypy proves each learner's module an Agent; tests/unit/test_agent.py runs them
    from briq.agents import hierarchical, tabular, team
    from briq.agents.agent import Agent
    from briq.tasks.ch6 import Act, Ch6Observation, Search
    from briq.tasks.observation import Observation

    _one: Agent[tabular.LearnerConfig, tabular.Learner, Observation, tabular.Decision] = tabular
    _team: Agent[team.TeamConfig, team.Team, Observation, team.TeamDecision] = team
    _hier: Agent[hierarchical.HierConfig, hierarchical.HierState, Ch6Observation, Act | Search] = (
        hierarchical
    )
