"""One action of the closed loop on the simulator: drive, spray, wait; and the episode's end.

An *iteration* is what one observation-to-observation of ``briq step`` covers: the
robot drives to the chosen action point (the insect goes on meanwhile), sprays on
arrival (``spray_start``: the poses then, the thesis' t_s), and the next
observation is taken ``react_s`` after the spray began. With the default
parameters that is 8–10 s, the thesis' own pace (Tables 4.3–4.4: 11 225 s over
1 251 iterations, 9.0 s each).

The iteration stops early, and says why, if the robot touches the insect (a
collision ends the episode as a failure, as in the thesis), if the insect enters a
goal or restricted cell (the host computer of the thesis stopped at once), or at
the episode's time limit (25 minutes).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from briq.geometry.arena import Arena, in_goal, is_restricted, location_cell
from briq.sim.model import (
    REST,
    Insect,
    Puff,
    Robot,
    SimParams,
    contact_mm,
    insect_step,
    interior_walls,
    reachable_target,
    robot_retreat,
    robot_toward,
    spray_point,
)


class World(NamedTuple):
    """The simulator's state during an episode."""

    insect: Insect
    robot: Robot
    puffs: tuple[Puff, ...] = ()
    t0: float = 0.0  # when the episode began (insect.t is the clock)


class Pose(NamedTuple):
    """What the camera sees at one instant (the protocol's observation fields)."""

    t: float
    insect: tuple[float, float, float]
    robot: tuple[float, float, float]


class Iteration(NamedTuple):
    """The outcome of one action: the new world, the spray's start, why it stopped early."""

    world: World
    spray_start: Pose | None
    stop: str | None  # None, "collision", "goal", "restricted" or "time-out"
    path: tuple[tuple[float, float], ...]  # insect positions, one per ``record_s``


def start_world(
    arena: Arena, reactivity: float, habituation: float = 0.0, t0: float = 0.0
) -> World:
    """The insect and robot at the arena's start poses, the insect resting."""
    x, y, h = arena.insect_start
    rx, ry, rh = arena.robot_start
    return World(
        Insect(x, y, h % 360.0, REST, 0.0, reactivity, habituation, t0), Robot(rx, ry, rh), (), t0
    )


def pose(world: World) -> Pose:
    i, r = world.insect, world.robot
    return Pose(i.t, (i.x, i.y, i.heading), (r.x, r.y, r.heading))


def cell_stop(insect: Insect, arena: Arena) -> str | None:
    """ "goal" or "restricted" if the insect's cell ends the episode, else None."""
    cell = location_cell(insect.x, insect.y, arena)
    if in_goal(cell, arena):
        return "goal"
    if is_restricted(cell, arena):
        return "restricted"
    return None


def run_action(
    world: World,
    target: tuple[float, float],
    arena: Arena,
    params: SimParams,
    rng: np.random.Generator,
    *,
    spray: bool = True,
    record_s: float = 1.0,
) -> Iteration:
    """Drive to ``target``, spray (if ``spray``), wait ``react_s``: one iteration (module docstring).

    ``target`` is the action point as the controller computed it from the last
    observation; the robot tracks that point *relative to the insect* (the thesis'
    action points are around the insect), so an insect that walks on while the
    robot drives does not walk into a robot heading for where it was.
    """
    ip, rp = params.insect, params.robot
    dt = ip.dt_s
    walls = interior_walls(arena)
    insect, robot, puffs = world.insect, world.robot, world.puffs
    ox, oy = target[0] - insect.x, target[1] - insect.y  # the action point moves with the insect
    t_end_episode = world.t0 + params.max_episode_s
    horizon = params.odor.horizon_s
    every = max(1, round(record_s / dt))
    path = [(insect.x, insect.y)]
    n = 0
    spray_start: Pose | None = None
    spray_at = None
    travel_until = insect.t + rp.travel_timeout_s
    contact = contact_mm(params)
    while True:
        if spray_at is None:  # driving
            tx, ty = reachable_target(insect, (insect.x + ox, insect.y + oy), arena, params, walls)
            robot = robot_toward(robot, (tx, ty), insect, arena, params, walls, dt)
            if (robot.x == tx and robot.y == ty) or insect.t >= travel_until:
                spray_at = insect.t
                spray_start = Pose(insect.t, (insect.x, insect.y, insect.heading), robot)
                if spray:
                    px, py = spray_point(robot, insect, params, walls)
                    puffs = (*puffs, Puff(px, py, insect.t, params.odor.amount))
        else:
            robot = robot_retreat(robot, insect, arena, params, walls, dt)
        if puffs and insect.t - puffs[0].t0 > horizon:
            puffs = tuple(p for p in puffs if insect.t - p.t0 <= horizon)
        insect = insect_step(insect, puffs, arena, params, rng, walls, (robot.x, robot.y))
        n += 1
        if n % every == 0:
            path.append((insect.x, insect.y))
        dx, dy = robot.x - insect.x, robot.y - insect.y
        stop = "collision" if math.hypot(dx, dy) < contact else cell_stop(insect, arena)
        if stop is None and insect.t >= t_end_episode:
            stop = "time-out"
        if stop is None and spray_at is not None and insect.t >= spray_at + rp.react_s - 1e-9:
            break
        if stop is not None:
            break
    if path[-1] != (insect.x, insect.y):
        path.append((insect.x, insect.y))
    return Iteration(World(insect, robot, puffs, world.t0), spray_start, stop, tuple(path))
