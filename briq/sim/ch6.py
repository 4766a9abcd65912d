"""Chapter 6 on the simulator: the camera, the trajectory task, a run of iterations.

The insect, its odor and the robot's drive are chapter 4's (:mod:`briq.sim.model`,
one action by :func:`briq.sim.world.run_action`); this module adds what chapter 6
changes (thesis §6.2–6.4):

- the robot knows only its own pose; the insect comes through the on-board camera
  (:mod:`briq.sim.camera`: field of view, range, servo limits, noise on azimuth and
  elevation, a rendered contour), or not at all;
- the platform is ``track_ch6`` (1.96 m × 1.47 m, no walls inside) with its
  trajectory (:func:`load_track`);
- a search command turns the robot in place (``turn_deg_s``) and tilts the camera,
  while the insect goes on for that time plus ``settle_s``;
- an episode starts near the platform's centre and ends at 35 minutes (thesis §6.4),
  at a collision, or when a whole search schedule finds no insect ("lost"); a run
  goes on, episode after episode, until it has taken ``iterations`` actions (the
  thesis: 747). The insect pool is chapter 4's (:func:`briq.sim.episode.enter_episode`):
  a day is ``episodes_per_day`` = 2 episodes (the thesis' "maximum number of
  repetitions is 2" per insect and day), ``n_insects`` = 6 (BI 1–6, Table 6.1).

Everything is pure: state in, state out, the randomness from one generator.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, NamedTuple, Protocol, TypeVar

import numpy as np

from briq.geometry.arena import Arena
from briq.geometry.track import (  # re-exported: the track was this module's before #22
    SHIPPED_TRACKS as SHIPPED_TRACKS,
)
from briq.geometry.track import TRACKS as TRACKS
from briq.geometry.track import Track
from briq.geometry.track import TrackError as TrackError
from briq.geometry.track import load_track as load_track
from briq.geometry.track import track_from_dict as track_from_dict
from briq.sim.camera import CameraParams, look, render_contour
from briq.sim.episode import enter_episode, leave_episode, start_campaign
from briq.sim.model import (
    REST,
    Insect,
    OdorParams,
    Robot,
    RobotParams,
    SimParams,
    contact_mm,
    insect_step,
    interior_walls,
    robot_retreat,
)
from briq.sim.world import World, run_action
from briq.tasks.ch6 import Act, Ch6Observation, Ch6Params, Search, Sighting, search_cycle

# ----------------------------------------------------------------------------- the run


# The chapter-6 robot spreads its odor through a duct from two air pumps (thesis §6.2):
# our reading is a larger, longer-lived puff than chapter 4's, reaching the insect from
# the action cells' 70-190 mm (docs/simulator.md).
CH6_ODOR = OdorParams(amount=2.0, sigma0_mm=30.0, diffusion_mm2_s=400.0, decay_per_s=0.2)
# Its camera cannot see under itself (eq. 6.1's domain): the robot backs away from an
# insect nearer than 80 mm (chapter 4's reflex at 45 mm), so that it stays in view. The
# next observation comes 4 s after the spray (chapter 4: 7 s), so that a following
# insect (30 mm/s) moves about m = 120 mm, "the maximum moving distance of the
# bio-insect at every iteration step" (thesis §6.3).
CH6_ROBOT = RobotParams(retreat_mm=80.0, react_s=4.0)


@dataclass(frozen=True, slots=True)
class Ch6SimParams:
    """The chapter-6 simulator: the insect and robot, the camera, the search's timing."""

    sim: SimParams = SimParams(  # noqa: RUF009 (frozen: a shared default is safe)
        odor=CH6_ODOR, robot=CH6_ROBOT, max_episode_s=2100.0, episodes_per_day=2, n_insects=6
    )
    camera: CameraParams = CameraParams()  # noqa: RUF009 (frozen)
    turn_deg_s: float = 90.0  # the e-puck turning in place
    settle_s: float = 1.0  # after a search command, before the camera is read
    contour: bool = True  # the camera sends the silhouette's contour


class Ch6Sim(NamedTuple):
    """The simulator's state: the world, where the camera points, whether it tracks the insect."""

    world: World
    pointing: tuple[float, float]  # (azimuth, elevation) of the camera
    tracking: bool


class IterationRecord(NamedTuple):
    """One action of a run: its number, the episode, the insect's path, what was chosen."""

    iteration: int
    episode: int
    path: tuple[tuple[float, float], ...]
    state: int
    motion: int
    cell: int
    goal: tuple[float, float]


class EpisodeSummary(NamedTuple):
    episode: int
    insect: int
    iterations: int
    searches: int
    lap_s: float
    reason: str  # "time-out", "collision", "lost" or "budget"


S = TypeVar("S")


class Ch6Run(NamedTuple, Generic[S]):
    iterations: tuple[IterationRecord, ...]
    episodes: tuple[EpisodeSummary, ...]
    state: S


class Ch6Agent(Protocol[S]):
    """What :func:`run_ch6` plays to: a decision per observation, a reset per episode."""

    def decide(self, state: S, obs: Ch6Observation) -> tuple[S, Act | Search]: ...

    def new_episode(self, state: S) -> S: ...


def observe(
    sim: Ch6Sim, p: Ch6Params, sp: Ch6SimParams, rng: np.random.Generator
) -> tuple[Ch6Sim, Ch6Observation]:
    """The camera's view of the world now (its dimensions from ``p``): the observation, and
    where the servos point after it."""
    w = sim.world
    robot = (w.robot.x, w.robot.y, w.robot.heading)
    reading = look(robot, sim.pointing, sim.tracking, (w.insect.x, w.insect.y), rng, sp.camera,
                   r1=p.r1_mm, l=p.l_mm, h1=p.h1_mm)  # fmt: skip
    if reading is None:
        return sim._replace(tracking=False), Ch6Observation(w.insect.t, robot, None)
    contour = (
        render_contour((w.insect.x, w.insect.y, w.insect.heading), rng, sp.camera)
        if sp.contour
        else None
    )
    sighting = Sighting(reading.azimuth_deg, reading.elevation_deg, contour)
    return Ch6Sim(w, reading.aim, True), Ch6Observation(w.insect.t, robot, sighting)


def turn_in_place(
    sim: Ch6Sim, heading_deg: float, arena: Arena, sp: Ch6SimParams, rng: np.random.Generator
) -> tuple[World, str | None]:
    """The robot turns in place to ``heading_deg`` (``turn_deg_s``), then waits ``settle_s``; the insect goes on.

    It backs away from an insect nearer than ``retreat_mm`` meanwhile (chapter 4's
    :func:`briq.sim.model.robot_retreat`); stops early at a collision or the episode's time limit.
    """
    w = sim.world
    robot = w.robot
    turn = abs((heading_deg - w.robot.heading + 180.0) % 360.0 - 180.0)
    dt = sp.sim.insect.dt_s
    n = max(1, math.ceil((turn / sp.turn_deg_s + sp.settle_s) / dt - 1e-9))
    insect, puffs = w.insect, w.puffs
    walls = interior_walls(arena)
    horizon = sp.sim.odor.horizon_s
    coll = contact_mm(sp.sim)
    stop = None
    for _ in range(n):
        puffs = tuple(q for q in puffs if insect.t - q.t0 <= horizon)
        robot = robot_retreat(robot, insect, arena, sp.sim, walls, dt)
        insect = insect_step(insect, puffs, arena, sp.sim, rng, walls, (robot.x, robot.y))
        if math.hypot(insect.x - robot.x, insect.y - robot.y) < coll:
            stop = "collision"
            break
        if insect.t >= w.t0 + sp.sim.max_episode_s:
            stop = "time-out"
            break
    return World(insect, Robot(robot.x, robot.y, heading_deg % 360.0), puffs, w.t0), stop


def run_search(
    sim: Ch6Sim, command: Search, arena: Arena, sp: Ch6SimParams, rng: np.random.Generator
) -> tuple[Ch6Sim, str | None]:
    """A search command: turn in place, the camera to azimuth 0 and the commanded elevation."""
    world, stop = turn_in_place(sim, command.command.heading_deg, arena, sp, rng)
    return Ch6Sim(world, (0.0, command.command.elevation_deg), False), stop


def run_act(
    sim: Ch6Sim, act: Act, arena: Arena, sp: Ch6SimParams, rng: np.random.Generator
) -> tuple[Ch6Sim, str | None, tuple[tuple[float, float], ...]]:
    """Drive to the action position and spray (chapter 4's :func:`briq.sim.world.run_action`),
    then turn to face the insect, as the odor ducts and the camera point forward (our reading)."""
    it = run_action(sim.world, act.target, arena, sp.sim, rng)
    sim = sim._replace(world=it.world)
    if it.stop is not None:
        return sim, it.stop, it.path
    r, i = it.world.robot, it.world.insect
    face = (
        math.degrees(math.atan2(i.y - r.y, i.x - r.x)) % 360.0
        if (i.x, i.y) != (r.x, r.y)
        else r.heading
    )
    # the servos keep the camera on the insect while the robot turns under it
    world, stop = turn_in_place(sim, face, arena, sp, rng)
    tail = (world.insect.x, world.insect.y)
    path = it.path if it.path[-1] == tail else (*it.path, tail)
    return sim._replace(world=world), stop, path


def start_sim(
    track: Track, reactivity: float, habituation: float, t0: float, rng: np.random.Generator
) -> Ch6Sim:
    """An episode's start near the platform's centre: the start poses moved by up to ``start_jitter_mm``."""
    j = track.start_jitter_mm
    ix, iy, _ = track.insect_start
    dx, dy = (float(v) for v in rng.uniform(-j, j, 2))
    heading = float(rng.uniform(0.0, 360.0))
    rx, ry, _ = track.robot_start
    rdx, rdy = (float(v) for v in rng.uniform(-j, j, 2))
    robot = Robot(
        rx + rdx, ry + rdy, math.degrees(math.atan2(iy + dy - ry - rdy, ix + dx - rx - rdx)) % 360.0
    )
    insect = Insect(ix + dx, iy + dy, heading, REST, 0.0, reactivity, habituation, t0)
    return Ch6Sim(World(insect, robot, (), t0), (0.0, 40.0), False)


def run_ch6(
    agent: Ch6Agent[S],
    state: S,
    params: Ch6Params,
    track: Track,
    sp: Ch6SimParams,
    iterations: int,
    rng: np.random.Generator,
    *,
    on_iteration: Callable[[IterationRecord, S], None] | None = None,
    on_episode: Callable[[EpisodeSummary], None] | None = None,
) -> Ch6Run[S]:
    """Episodes of chapter 6 on the simulator until ``iterations`` actions were taken (module docstring).

    ``agent`` answers each observation (:class:`briq.agents.hierarchical.HierAgent`
    for the learner) and is told of each new episode; ``params`` gives the camera's
    dimensions and the search schedule's length. The simulator draws from ``rng``.
    ``on_iteration`` gets each action's record and the agent's state after it was chosen.
    """
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations must be a positive integer, got {iterations!r}")
    arena = track.arena()
    max_lost = search_cycle(params)
    campaign = start_campaign(sp.sim, rng)
    records: list[IterationRecord] = []
    episodes: list[EpisodeSummary] = []
    t = 0.0
    episode = 0
    while len(records) < iterations:
        campaign, k, react = enter_episode(campaign, episode, sp.sim, rng)
        sim = start_sim(track, react, campaign.habituation, t, rng)
        n_it = n_search = lost = 0
        reason = "budget"
        while len(records) < iterations:
            sim, obs = observe(sim, params, sp, rng)
            state, decision = agent.decide(state, obs)
            if isinstance(decision, Search):
                lost += 1
                n_search += 1
                if lost > max_lost:
                    reason = "lost"
                    break
                sim, stop = run_search(sim, decision, arena, sp, rng)
            else:
                lost = 0
                sim, stop, path = run_act(sim, decision, arena, sp, rng)
                rec = IterationRecord(len(records), episode, path, decision.state, decision.motion,
                                      decision.cell, decision.goal)  # fmt: skip
                records.append(rec)
                n_it += 1
                if on_iteration is not None:
                    on_iteration(rec, state)
            if stop is not None:
                reason = stop
                break
        t_end = sim.world.insect.t
        summary = EpisodeSummary(episode, k, n_it, n_search, t_end - t, reason)
        episodes.append(summary)
        if on_episode is not None:
            on_episode(summary)
        campaign = leave_episode(campaign, sim.world.insect.habituation, sp.sim)
        t = t_end + sp.sim.rest_between_s
        episode += 1
        state = agent.new_episode(state)
    return Ch6Run(tuple(records), tuple(episodes), state)
