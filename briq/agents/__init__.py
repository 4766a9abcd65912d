"""Agents that learn on a task.

- :mod:`briq.agents.tabular`: one robot, Algorithm 2 (chapter 4); its names are
  exported from :mod:`briq`.
- :mod:`briq.agents.hierarchical`: chapter 6's behaviour and action levels
  (``hier_step``), exported from :mod:`briq` on first use.
"""
