"""Reinforcement learning pieces: finite spaces, Q-tables and ε-greedy, schedules."""

from briq.rl.qtable import QLearningError, bellman, epsilon_greedy, q_update, zero_table
from briq.rl.schedules import PRESETS, Schedule, Schedules
from briq.rl.spaces import Discrete, Product, SpaceError

__all__ = [
    "PRESETS",
    "Discrete",
    "Product",
    "QLearningError",
    "Schedule",
    "Schedules",
    "SpaceError",
    "bellman",
    "epsilon_greedy",
    "q_update",
    "zero_table",
]
