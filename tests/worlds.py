"""Tiny deterministic test worlds for the learner, and scripted runs on the simulator."""

from __future__ import annotations

import math

import numpy as np

import briq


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
