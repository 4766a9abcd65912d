"""Tiny deterministic test worlds for the learner, and scripted runs on the simulator."""

from __future__ import annotations

import math

import numpy as np

import briq
from briq.geometry.maze import MazeGeometry
from briq.sim.model import InsectParams, RobotParams, SimParams

HAND_PARAMS = SimParams(
    insect=InsectParams(
        walk_speed_mm_s=8.0, follow_speed_mm_s=30.0, walk_turn_deg_sqrt_s=25.0,
        rest_to_walk_per_s=0.015, walk_to_rest_per_s=0.08, response_rate_per_s=0.7,
        c_half=0.3, p_ignore=0.05, ignore_s=6.0, steer_gain_deg_s=120.0, follow_mean_s=4.0,
        follow_turn_deg_sqrt_s=10.0, sudden_turn_per_s=0.03, reactivity_sd_insect=0.25,
        reactivity_sd_day=0.6, p_unreactive_day=0.2,
    ),
    robot=RobotParams(speed_mm_s=100.0, react_s=6.0),
)  # fmt: skip
"""The simulator's hand-calibrated defaults before #24's calibration (19a7c07): the
parameters of the tests that check the model's mechanics by hand (a robot at 100 mm/s
arrives in 7 s) or a recorded transcript, so that they keep testing the mechanics, not
the defaults of the day."""

HAND_MAZE = MazeGeometry(
    wall_left_mm=1375.0, wall_y_mm=900.0, block_right_mm=2200.0 / 3, block_bottom_mm=1125.0,
    band_mm=60.0, start_x_mm=1145.8333333333333, start_y_mm=1406.25,
)  # fmt: skip
"""Issue #12's hand-placed maze_ch4 (before #24's calibration, 8e98d23): the geometry of
the tests that check the maze's mechanics cell by cell (a band one cell wide between 56
and 72 mm, the wall's end's corner cell)."""


def follow_world_episode(
    config, learner, rng, step_mm: float = 30.0, dt: float = 10.0, record: bool = False
):
    """One episode in a world where the insect always steps ``step_mm`` toward the action point.

    The robot is at the action point when it sprays; the insect turns to face the
    point and walks. Returns (learner after end_episode, outcome, iterations, decisions),
    or the observations instead of the decisions with ``record=True``.
    """
    arena = config.task.arena
    x, y, heading = arena.insect_start
    robot = arena.robot_start[:2]
    t = 0.0
    obs = briq.Observation(t, (x, y, heading), robot)
    decisions = []
    while True:
        learner, d = briq.step(config, learner, obs, rng)
        decisions.append(obs if record else d)
        if d.outcome is not None:
            return briq.end_episode(config, learner, d.outcome), d.outcome, d.iteration, decisions
        w, h = arena.size_mm
        tx, ty = min(max(d.target[0], 0.0), w), min(max(d.target[1], 0.0), h)  # on the platform
        ts = briq.Snapshot(t, (x, y, heading), (tx, ty))
        dist = math.hypot(tx - x, ty - y)
        x, y = x + step_mm * (tx - x) / dist, y + step_mm * (ty - y) / dist
        heading = math.degrees(math.atan2(ty - ts.insect[1], tx - ts.insect[0])) % 360.0
        x, y = min(max(x, 0.0), w), min(max(y, 0.0), h)
        t += dt
        obs = briq.Observation(t, (x, y, heading), (tx, ty), spray_start=ts)


def train(config, episodes: int, seed: int):
    rng = np.random.default_rng(seed)
    learner = briq.init_learner(config)
    results = []
    for _ in range(episodes):
        learner, outcome, iters, _ = follow_world_episode(config, learner, rng)
        results.append((outcome, iters))
    return learner, results


def policy_run(policy, arena, params, seed: int, episodes: int, standoff_mm: float = 230.0):
    """A scripted policy on the simulator through the one loop: (records, every logged dict).

    The policy draws from the simulator's own generator, as the chapter-3 operator
    shares the world's randomness.
    """
    from briq import sim

    rng = np.random.default_rng(seed)
    agent = sim.PolicyAgent(policy, arena, rng, standoff_mm)
    log = []
    records, _ = sim.run_episodes(
        agent, agent.start(), sim.ArenaStage(arena, params), episodes, rng, on_record=log.append
    )
    return records, log
