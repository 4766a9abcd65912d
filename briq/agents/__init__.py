"""Agents that learn on a task.

- :mod:`briq.agents.tabular`: one robot, Algorithm 2 (chapter 4); its names are
  exported from :mod:`briq`.
"""
