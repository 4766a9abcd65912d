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
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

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
from briq.sim.episode import Campaign, EpisodeRun, LoopError, enter_episode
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
from briq.tasks.ch6 import Ch6Observation, Ch6ObservationMsg, Ch6Params, Sighting, search_cycle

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
    sim: Ch6Sim,
    heading_deg: float,
    elevation_deg: float,
    arena: Arena,
    sp: Ch6SimParams,
    rng: np.random.Generator,
) -> tuple[Ch6Sim, str | None]:
    """A search command: turn in place, the camera to azimuth 0 and the commanded elevation."""
    world, stop = turn_in_place(sim, heading_deg, arena, sp, rng)
    return Ch6Sim(world, (0.0, elevation_deg), False), stop


def run_act(
    sim: Ch6Sim,
    target: tuple[float, float],
    arena: Arena,
    sp: Ch6SimParams,
    rng: np.random.Generator,
) -> tuple[Ch6Sim, str | None, tuple[tuple[float, float], ...]]:
    """Drive to the action position and spray (chapter 4's :func:`briq.sim.world.run_action`),
    then turn to face the insect, as the odor ducts and the camera point forward (our reading)."""
    it = run_action(sim.world, target, arena, sp.sim, rng)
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


ROBOT_ID = "epuck1"
"""The robot's id in the observations of the camera stage."""


@dataclass(frozen=True, slots=True)
class CameraRun(EpisodeRun):
    """The camera stage's episode under way: the loop's fields (:class:`briq.sim.episode.EpisodeRun`;
    ``spray`` unused) and where the camera points, whether it tracks the insect, the
    search commands since the insect was lost and in all."""

    pointing: tuple[float, float] = (0.0, 40.0)
    tracking: bool = False
    lost: int = 0
    searches: int = 0

    @property
    def sim(self) -> Ch6Sim:
        return Ch6Sim(self.world, self.pointing, self.tracking)


@dataclass(frozen=True, slots=True)
class CameraStage:
    """Chapter 6's stage of the one loop (:func:`briq.sim.run_episode`): a track, one robot
    whose own camera sees the insect (or not), ``actions`` (drive to the target, spray,
    turn to face the insect) and ``search`` replies (turn in place, tilt the camera).

    ``task`` gives the camera's dimensions and the search schedule's length: after a
    whole search cycle without a sighting (:func:`briq.tasks.ch6.search_cycle`), the
    insect is ``lost`` and the episode ends; so does a collision or the time limit.
    """

    track: Track
    task: Ch6Params
    sp: Ch6SimParams = Ch6SimParams()
    ends_at_once: tuple[str, ...] = ("collision", "time-out", "lost")
    arena: Arena = field(init=False)  # the track as the insect model's arena

    def __post_init__(self) -> None:
        object.__setattr__(self, "arena", self.track.arena())

    @property
    def params(self) -> SimParams:
        return self.sp.sim

    def begin(
        self, campaign: Campaign, episode: int, t0: float, rng: np.random.Generator
    ) -> CameraRun:
        campaign, k, react = enter_episode(campaign, episode, self.sp.sim, rng)
        sim = start_sim(self.track, react, campaign.habituation, t0, rng)
        i = sim.world.insect
        return CameraRun(episode, k, react, campaign, sim.world, t0, ((i.x, i.y),),
                         pointing=sim.pointing, tracking=sim.tracking)  # fmt: skip

    def observe(
        self, run: CameraRun, rng: np.random.Generator
    ) -> tuple[CameraRun, Ch6ObservationMsg]:
        sim, obs = observe(run.sim, self.task, self.sp, rng)
        run = replace(run, pointing=sim.pointing, tracking=sim.tracking)
        return run, Ch6ObservationMsg(obs, (ROBOT_ID,))

    def step_record(self, run: CameraRun, reply: dict[str, Any]) -> dict[str, Any]:
        i, r = run.world.insect, run.world.robot
        return {"type": "step", "episode": run.episode, "insect_no": run.insect_no, "t": i.t,
                "insect": [i.x, i.y, i.heading], "robot": [r.x, r.y, r.heading],
                "path": [list(q) for q in run.path], "reply": reply}  # fmt: skip

    def acts(self, reply: dict[str, Any]) -> bool:
        return reply.get("type") in ("actions", "search")

    def header(self) -> dict[str, Any]:
        t = self.track
        return {"trajectory": [list(p) for p in t.points], "closed": t.closed,
                "size_mm": list(t.size_mm)}  # fmt: skip

    def act(self, run: CameraRun, reply: dict[str, Any], rng: np.random.Generator) -> CameraRun:
        arena = self.arena
        try:
            entry = reply["actions"][0]
            if reply["type"] == "search":
                heading, elevation = float(entry["heading"]), float(entry["camera"]["elevation"])
            else:
                target = (float(entry["target"]["x"]), float(entry["target"]["y"]))
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise LoopError(
                f"controller's {reply.get('type')} reply is not usable ({exc!r})"
            ) from None
        if reply["type"] == "search":
            lost, searches = run.lost + 1, run.searches + 1
            if lost > search_cycle(self.task):  # a whole search cycle without a sighting
                return replace(run, lost=lost, searches=searches, stop="lost")
            sim, stop = run_search(run.sim, heading, elevation, arena, self.sp, rng)
            i = sim.world.insect
            return replace(run, world=sim.world, pointing=sim.pointing, tracking=sim.tracking,
                           path=((i.x, i.y),), stop=stop, lost=lost, searches=searches)  # fmt: skip
        sim, stop, path = run_act(run.sim, target, arena, self.sp, rng)
        return replace(run, world=sim.world, pointing=sim.pointing, tracking=sim.tracking,
                       path=path, stop=stop, lost=0, iterations=run.iterations + 1)  # fmt: skip

    def judge(self, run: CameraRun, result: str, reason: str) -> str | None:
        """A track has no goal: no agent's end is a success; a collision, the time-out and
        a lost insect are the simulator's to see. The agent's own end (its operator's
        abort, a budget) it may make."""
        if result == "success":
            return "a run on a track has no goal to reach"
        if reason in self.ends_at_once:
            return f"a {reason} is the simulator's to see, and it saw none"
        return None
