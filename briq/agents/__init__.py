"""Agents that learn on a task.

- :mod:`briq.agents.tabular`: one robot, Algorithm 2 (chapter 4); its names are
  exported from :mod:`briq`.
- :mod:`briq.agents.expertise`: chapter 5's expertise measures and score and the
  knowledge sharing of Algorithm 5 (eq. 5.10–5.23), batched over robots × fields;
  its names are exported here and from :mod:`briq`.
- :mod:`briq.agents.hierarchical`: chapter 6's behaviour and action levels
  (``hier_step``), exported from :mod:`briq` on first use.
"""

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
