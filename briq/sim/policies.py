"""Scripted policies for calibration, the insect pool and days, and a policy's episode.

- :func:`operator_action` is what the human operator of chapter 3 did: puff on the
  head side of the insect, on the side of the sub-goal. Of the eight action points
  it takes the one nearest the sub-goal's direction among the three at the head
  (the heading's sector and its two neighbours), so the insect is turned a little
  at a time.
- :func:`random_action` picks one of the eight points uniformly.

The insect pool follows Tables 4.2–4.4: ``n_insects`` individuals, each with its
own reactivity, used in blocks of ``episodes_per_day`` episodes that form one
"day" with its own reactivity factor; habituation carries over within a day
(recovering during ``rest_between_s`` between episodes) and is gone the next day.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from briq.geometry.angles import direction_deg, sector8, wrap_angle
from briq.geometry.arena import Arena, location_cell, next_area, subgoal
from briq.tasks.reaction import action_point
from briq.sim.model import SimParams, day_factor, draw_reactivity
from briq.sim.world import Pose, run_action, start_world

Policy = Callable[[Pose, tuple[float, float], np.random.Generator], int]


def operator_action(pose: Pose, goal: tuple[float, float], rng: np.random.Generator) -> int:
    """The chapter-3 operator: the head-side action point nearest the sub-goal's direction."""
    x, y, heading = pose.insect
    if (x, y) == goal:
        return sector8(heading) - 1
    g = direction_deg((x, y), goal)
    h_sec = sector8(heading) - 1
    candidates = ((h_sec - 1) % 8, h_sec, (h_sec + 1) % 8)
    return min(candidates, key=lambda a: abs(wrap_angle(45.0 * a - g + 180.0) - 180.0))


def random_action(pose: Pose, goal: tuple[float, float], rng: np.random.Generator) -> int:
    """One of the eight action points, uniformly."""
    return int(rng.integers(8))


POLICIES: dict[str, Policy] = {"operator": operator_action, "random": random_action}


class Campaign(NamedTuple):
    """The insect pool over a run of episodes (module docstring)."""

    reactivity: tuple[float, ...]
    day: int = -1
    day_factor: float = 1.0
    habituation: float = 0.0  # of the day's insect


def start_campaign(params: SimParams, rng: np.random.Generator) -> Campaign:
    return Campaign(draw_reactivity(rng, params))


def insect_of(episode: int, params: SimParams) -> int:
    """Which insect of the pool runs ``episode`` (0-based): blocks of ``episodes_per_day``."""
    return (episode // params.episodes_per_day) % params.n_insects


def enter_episode(
    campaign: Campaign, episode: int, params: SimParams, rng: np.random.Generator
) -> tuple[Campaign, int, float]:
    """(campaign, insect index, reactivity) for ``episode``; a new day draws its factor."""
    day = episode // params.episodes_per_day
    if day != campaign.day:
        campaign = campaign._replace(day=day, day_factor=day_factor(rng, params), habituation=0.0)
    k = insect_of(episode, params)
    return campaign, k, campaign.reactivity[k] * campaign.day_factor


def leave_episode(campaign: Campaign, habituation: float, params: SimParams) -> Campaign:
    """Carry the insect's habituation, rested for ``rest_between_s``, to the day's next episode."""
    recovered = habituation * math.exp(-params.rest_between_s / params.insect.recovery_s)
    return campaign._replace(habituation=recovered)


class EpisodeResult(NamedTuple):
    outcome: str  # "success" or "failure"
    reason: str  # "goal", "restricted", "collision", "time-out"
    iterations: int
    lap_s: float
    insect: int
    path: tuple[tuple[float, float], ...]


def policy_episode(
    policy: Policy,
    arena: Arena,
    params: SimParams,
    campaign: Campaign,
    episode: int,
    rng: np.random.Generator,
    standoff_mm: float = 50.0,
) -> tuple[EpisodeResult, Campaign]:
    """One episode of a scripted policy, judged by the arena (goal, restricted) and the simulator."""
    campaign, k, react = enter_episode(campaign, episode, params, rng)
    world = start_world(arena, react, campaign.habituation)
    area = arena.start_area
    path: list[tuple[float, float]] = []
    iterations = 0
    while True:
        i = world.insect
        area = next_area(area, location_cell(i.x, i.y, arena), arena)
        goal = subgoal(area, arena)
        p = Pose(i.t, (i.x, i.y, i.heading), world.robot)
        target = action_point((i.x, i.y), policy(p, goal, rng), standoff_mm)
        it = run_action(world, target, arena, params, rng)
        iterations += 1
        path.extend(it.path)
        world = it.world
        if it.stop is not None:
            outcome = "success" if it.stop == "goal" else "failure"
            result = EpisodeResult(
                outcome, it.stop, iterations, world.insect.t - world.t0, k, tuple(path)
            )
            return result, leave_episode(campaign, world.insect.habituation, params)
