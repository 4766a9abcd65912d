"""The insect, the odor and the robot of briq's simulator: pure steps, every parameter data.

What the thesis reports about stag beetles (SPEC.md §6) and how this model reads it:

- **Odor.** A spray's air jet carries a Gaussian puff to the near side of the
  insect's body (up to ``jet_reach_mm`` beyond the robot's edge; a wall in the way
  stops it at the robot). It spreads and decays: ``σ² = σ0² + 2 D a`` and
  ``c(p) = A (σ0² / σ²) exp(−|p − p0|² / 2σ²) exp(−k a)`` at age ``a``
  (peak-normalised: ``c = A`` where it lands; the σ0²/σ² factor conserves the puff's
  mass as it spreads in the plane). Odor does not pass through walls.
- **Antennae.** Two points ahead of the head, left and right of the heading. The
  insect senses only there, so a puff at the head works far better than one at the
  rear (thesis §6.4).
- **Response.** While resting or walking, a response starts with the hazard
  ``λ = rate · reactivity · (1 − habituation) · c / (c + c_half)`` (c the mean of the
  two antennae); with probability ``p_ignore`` it is ignored instead (the insect is
  unresponsive for ``ignore_s``). A following insect steers toward the stronger
  antenna, ``dθ/dt = steer_gain · (c_L − c_R) / (c_L + c_R)``, walks at
  ``follow_speed``, and stops after a bout of mean ``follow_mean_s`` or on a sudden
  turn (hazard ``sudden_turn_per_s``: it turns away by 90–180° and walks off).
  With ``arrive_mm > 0`` it also stops once its head is that near a puff's centre.
- **Habituation** grows while the insect follows an odor that never rewards it and
  recovers with rest (thesis §6.5's hypotheses): ``h += habituation_gain (1 − h) dt``
  while following, ``h ← h exp(−dt / recovery_s)`` otherwise.
- **Unstimulated**: it rests, or random-walks with a diffusing heading; rest and
  walk alternate with constant hazards.
- **Walls**: an insect that meets a wall or the platform's edge stops at it, turns
  along it and follows it for a while (mean ``wall_mean_s``), answering no odor
  until it leaves (the thesis: "it only tries following the wall without any
  reactions"). It does not walk into the robot.
- **Reactivity** is drawn per insect and per day (log-normal factors), as the thesis
  found individuals and days to differ; a day is unreactive with probability
  ``p_unreactive_day`` (chapter 3's two failures were one insect on one day), unless
  the protocol swaps such an insect for another (``swap_unreactive``, chapter 4).

The robot (an e-puck, ``radius_mm`` 37) drives to its action point at a bounded
speed along the shortest way round the walls, circling the insect at no less than
the distance it had so as not to run into it, its whole path on the platform; it
sprays on arrival; while it waits it backs away from an insect that comes nearer
than ``retreat_mm`` (an e-puck's proximity reflex). Bodies nearer than
``radius_mm + body_radius_mm`` would be a collision, which neither the robot's nor
the insect's steps allow. With several robots (``n_robots``, chapter 5) each is the
others' obstacle: no step brings two centres nearer than two robot radii, a robot
steps round another in its way, and the insect walks into none of them.

Every value, its source or "assumption", and which ones were tuned, is listed in
docs/simulator.md. The one-step functions take and return immutable named tuples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, NamedTuple, cast

import numpy as np

from briq._memo import IdentityMemo
from briq.codec import is_finite_number, show
from briq.geometry.arena import Arena
from briq.geometry.segments import (
    Wall,
    Walls,
    clear_of,
    crosses_any,
    far_from,
    first_crossed,
    shortest_way,
    wall_clearance,
)
from briq.tasks.observation import MAX_ROBOTS

MODES = ("rest", "walk", "follow", "wall", "ignore")
REST, WALK, FOLLOW, WALL, IGNORE = range(5)


# Parameters that must be > 0 (the others may be 0: switches a behaviour off).
_POSITIVE = frozenset(
    {"dt_s", "c_half", "follow_mean_s", "ignore_s", "recovery_s", "wall_mean_s", "sigma0_mm",
     "horizon_s", "speed_mm_s", "travel_timeout_s", "react_s", "follow_speed_mm_s", "walk_speed_mm_s",
     "radius_mm", "body_radius_mm"}
)  # fmt: skip


MIN_POSITIVE, MAX_PARAM = 1e-6, 1e9
"""Ranges of the simulator's parameters (docs/simulator.md): one that must be > 0 is at
least ``MIN_POSITIVE``, every one at most ``MAX_PARAM``. Beyond them a run divides by
almost nothing or takes days without a word."""
MAX_LOG_SD = 10.0
"""The largest log-normal σ of the reactivity factors: 10 already spreads them over e^±90,
and far beyond it ``exp`` of a draw overflows."""
DT_RANGE_S = (1e-3, 10.0)
"""``insect.dt_s``, the insect model's time step, lies in this range (seconds)."""
MAX_COUNT = 1000
"""``n_insects`` and ``episodes_per_day`` are integers in [1, MAX_COUNT]."""
_INT_KEYS = ("episodes_per_day", "n_insects", "n_robots")


class SimError(ValueError):
    """Simulator parameters or state that cannot be used; says which and why."""


@dataclass(frozen=True, slots=True)
class InsectParams:
    """The insect model's parameters (docs/simulator.md gives each one's source)."""

    dt_s: float = 0.2
    head_mm: float = 20.0  # body centre to head
    antenna_mm: float = 12.0  # head to each antenna tip
    antenna_angle_deg: float = 35.0  # each antenna off the heading
    walk_speed_mm_s: float = 17.6
    follow_speed_mm_s: float = 38.5
    walk_turn_deg_sqrt_s: float = 5.25  # heading diffusion while walking
    rest_to_walk_per_s: float = 0.0282
    walk_to_rest_per_s: float = 0.211
    response_rate_per_s: float = 1.09
    c_half: float = 0.086
    c_min: float = 0.005  # below this, nothing is sensed
    p_ignore: float = 0.00228
    ignore_s: float = 4.8
    steer_gain_deg_s: float = 356.0
    follow_mean_s: float = 1.03
    arrive_mm: float = 0.0  # head this near a puff's source: it stops there (0: off)
    follow_turn_deg_sqrt_s: float = 5.17
    sudden_turn_per_s: float = 0.0234
    habituation_gain_per_s: float = 0.004
    recovery_s: float = 300.0
    wall_mean_s: float = 15.0
    reactivity_sd_insect: float = 0.317  # log-normal σ of the per-insect factor
    reactivity_sd_day: float = 0.708  # log-normal σ of the per-day factor
    p_unreactive_day: float = 0.149  # chance that an insect-day is an unreactive one
    unreactive_factor: float = 0.01  # reactivity multiplier on an unreactive day
    body_radius_mm: float = 30.0  # the beetle as a disc: about the robot's size


@dataclass(frozen=True, slots=True)
class OdorParams:
    """The puff: amount, initial width, diffusion, decay (docs/simulator.md)."""

    amount: float = 1.0
    sigma0_mm: float = 15.0
    diffusion_mm2_s: float = 120.0
    decay_per_s: float = 0.35
    horizon_s: float = 20.0  # a puff older than this is dropped (c < 1e-3 by then)


@dataclass(frozen=True, slots=True)
class RobotParams:
    """The e-puck: speed, size, spraying and waiting times (docs/simulator.md)."""

    speed_mm_s: float = 78.6
    radius_mm: float = 37.0  # an e-puck is 74 mm across
    jet_reach_mm: float = 350.0  # how far beyond its body the air pump carries the odor
    retreat_mm: float = 110.0  # centre to centre: nearer than this, the waiting robot backs off
    react_s: float = 5.73  # spray start to the next observation
    travel_timeout_s: float = 20.0


@dataclass(frozen=True, slots=True)
class SimParams:
    """Everything the simulator is configured with."""

    insect: InsectParams = InsectParams()
    odor: OdorParams = OdorParams()
    robot: RobotParams = RobotParams()
    max_episode_s: float = 1500.0  # the thesis' 25-minute limit per episode
    episodes_per_day: int = 4  # Table 4.3 runs each insect in blocks of about four
    n_insects: int = 3  # BI 1-3 of Tables 4.2-4.4
    n_robots: int = 1  # chapter 5 drives two around the one insect (ch5_sim_params)
    swap_unreactive: bool = True  # chapter 4: an unreactive insect-day is swapped for another
    rest_between_s: float = 600.0  # habituation recovers between a day's episodes

    def problems(self) -> list[str]:
        p = []
        lo_pos, hi = MIN_POSITIVE, MAX_PARAM
        for group in (self.insect, self.odor, self.robot):
            gname = type(group).__name__.removesuffix("Params").lower()
            for f in fields(group):
                v = getattr(group, f.name)
                positive = f.name in _POSITIVE
                if group is self.insect and f.name == "dt_s":
                    continue  # its own range, below
                if not (
                    isinstance(v, float) and (lo_pos <= v <= hi or (v == 0.0 and not positive))
                ):
                    want = f"[{lo_pos:g}, {hi:g}]" + ("" if positive else " or 0")
                    p.append(f"{gname}.{f.name} must be a number in {want}, got {v!r}")
        dt_lo, dt_hi = DT_RANGE_S
        if not (isinstance(self.insect.dt_s, float) and dt_lo <= self.insect.dt_s <= dt_hi):
            p.append(f"insect.dt_s must be in [{dt_lo:g}, {dt_hi:g}] s, got {self.insect.dt_s!r}")
        for name in ("p_ignore", "p_unreactive_day"):
            v = getattr(self.insect, name)
            if not 0.0 <= v <= 1.0:
                p.append(f"insect.{name} must be in [0, 1], got {v!r}")
        for name in ("reactivity_sd_insect", "reactivity_sd_day"):
            v = getattr(self.insect, name)
            if not 0.0 <= v <= MAX_LOG_SD:
                p.append(
                    f"insect.{name} must be in [0, {MAX_LOG_SD:g}] (a log-normal σ; beyond it "
                    f"exp() of a draw overflows), got {v!r}"
                )
        if self.robot.retreat_mm < contact_mm(self):
            p.append(
                f"robot.retreat_mm must be at least robot.radius_mm + insect.body_radius_mm "
                f"= {contact_mm(self)!r}, got {self.robot.retreat_mm!r}"
            )
        if not (isinstance(self.max_episode_s, float) and lo_pos <= self.max_episode_s <= hi):
            p.append(f"max_episode_s must be in [{lo_pos:g}, {hi:g}] s, got {self.max_episode_s!r}")
        if not (isinstance(self.rest_between_s, float) and 0.0 <= self.rest_between_s <= hi):
            p.append(f"rest_between_s must be in [0, {hi:g}] s, got {self.rest_between_s!r}")
        for name in ("episodes_per_day", "n_insects"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_COUNT:
                p.append(f"{name} must be an integer in [1, {MAX_COUNT}], got {show(v)}")
        v = self.n_robots
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_ROBOTS:
            p.append(f"n_robots must be an integer in [1, {MAX_ROBOTS}], got {show(v)}")
        if not isinstance(self.swap_unreactive, bool):
            p.append(f"swap_unreactive must be true or false, got {self.swap_unreactive!r}")
        return p


def contact_mm(params: SimParams) -> float:
    """Centre-to-centre distance at which the robot's and the insect's bodies touch."""
    return params.robot.radius_mm + params.insect.body_radius_mm


def sim_params_from_dict(d: Any, base: SimParams | None = None) -> SimParams:
    """Override ``base`` with a mapping ``{"insect": {...}, "odor": {...}, "robot": {...}, ...}``.

    Unknown keys and ill-typed values are refused, every problem at once.
    """
    base = SimParams() if base is None else base
    if not isinstance(d, dict):
        raise SimError(f"simulator parameters: expected a table, got {type(d).__name__}")
    problems: list[str] = []
    groups: dict[str, Any] = {}
    top: dict[str, Any] = {}
    top_names = {f.name for f in fields(SimParams)} - {"insect", "odor", "robot"}
    for key, value in d.items():
        if key in ("insect", "odor", "robot"):
            group = getattr(base, key)
            if not isinstance(value, dict):
                problems.append(f"{key}: expected a table, got {show(value)}")
                continue
            known = {f.name for f in fields(group)}
            kw = {}
            for k, v in value.items():
                if k not in known:
                    problems.append(
                        f"{key}.{k}: unknown parameter (known: {', '.join(sorted(known))})"
                    )
                elif not is_finite_number(v):
                    problems.append(f"{key}.{k}: expected a finite number, got {show(v)}")
                else:
                    kw[k] = float(v)
            groups[key] = type(group)(
                **{**{f.name: getattr(group, f.name) for f in fields(group)}, **kw}
            )
        elif key == "swap_unreactive":
            if not isinstance(value, bool):
                problems.append(f"{key}: expected true or false, got {value!r}")
            else:
                top[key] = value
        elif key in top_names:
            want_int = key in _INT_KEYS
            if not is_finite_number(value) or (want_int and not isinstance(value, int)):
                problems.append(
                    f"{key}: expected {'an integer' if want_int else 'a finite number'}, got {show(value)}"
                )
            else:
                top[key] = value if want_int else float(value)
        else:
            problems.append(
                f"{key}: unknown parameter (known: insect, odor, robot, {', '.join(sorted(top_names))})"
            )
    if problems:
        raise SimError("; ".join(problems))
    out = SimParams(
        insect=groups.get("insect", base.insect),
        odor=groups.get("odor", base.odor),
        robot=groups.get("robot", base.robot),
        **{f: top.get(f, getattr(base, f)) for f in sorted(top_names)},
    )
    problems = out.problems()
    if problems:
        raise SimError("; ".join(problems))
    return out


def sim_params_to_dict(p: SimParams) -> dict[str, Any]:
    """The parameters as a JSON-ready mapping (the inverse of :func:`sim_params_from_dict`)."""
    out: dict[str, Any] = {}
    for f in fields(p):
        v = getattr(p, f.name)
        out[f.name] = (
            {g.name: getattr(v, g.name) for g in fields(v)}
            if f.name in ("insect", "odor", "robot")
            else v
        )
    return out


def ch5_sim_params(base: SimParams | None = None) -> SimParams:
    """Chapter 5's simulator preset: two robots, four insects, 15-minute episodes (§5.3.2).

    The thesis' (§5.3.2): two robots entice one insect; "both experiments have been
    performed 30 times with 4 bio-insects"; "the maximum number of repetitions is 4
    and the maximum duration per episode is 15 minutes"; insects "are swapped out
    when they become exhausted or demonstrate incompliant reactions" (so
    ``swap_unreactive`` stays as in ``base``, true by default). Ours: reading "repetitions"
    as at most 4 episodes per insect in a row (``episodes_per_day`` = 4); every other
    parameter (the insect, odor and robot models) is ``base``'s, chapter 4's calibration
    by default, as the thesis reports no other insect for chapter 5.

    >>> p = ch5_sim_params()
    >>> p.n_robots, p.n_insects, p.episodes_per_day, p.max_episode_s
    (2, 4, 4, 900.0)
    """
    base = SimParams() if base is None else base
    return replace(base, n_robots=2, n_insects=4, episodes_per_day=4, max_episode_s=900.0)


# ----------------------------------------------------------------------------- state


class Puff(NamedTuple):
    """An odor puff released at (x, y) at time t0."""

    x: float
    y: float
    t0: float
    amount: float


class Insect(NamedTuple):
    """The insect's whole state. ``heading`` in degrees, [0, 360)."""

    x: float
    y: float
    heading: float
    mode: int = REST
    mode_left_s: float = 0.0  # time left in follow, wall or ignore
    reactivity: float = 1.0
    habituation: float = 0.0
    t: float = 0.0


def draw_reactivity(rng: np.random.Generator, params: SimParams) -> tuple[float, ...]:
    """Per-insect reactivity factors (log-normal, median 1), one per insect of the pool."""
    sd = params.insect.reactivity_sd_insect
    return tuple(float(math.exp(rng.normal(0.0, sd))) for _ in range(params.n_insects))


def day_factor(rng: np.random.Generator, params: SimParams) -> float:
    """The factor a day multiplies the day's insect's reactivity by.

    Log-normal with median 1 (reactivity "differs day to day"), times
    ``unreactive_factor`` on an unreactive day (probability ``p_unreactive_day``):
    chapter 3's two failures were one insect on one day (SPEC.md §6). With
    ``swap_unreactive`` (chapter 4's protocol: "if bio-insect do not react to the
    actuation of the artificial robot, we use another bio-insect") such a day is
    run with another insect instead, so it is never unreactive; the generator draws
    the same numbers either way.
    """
    ip = params.insect
    f = math.exp(rng.normal(0.0, ip.reactivity_sd_day))
    unreactive = rng.random() < ip.p_unreactive_day and not params.swap_unreactive
    return float(f * ip.unreactive_factor if unreactive else f)


def concentration(
    puffs: tuple[Puff, ...],
    x: float,
    y: float,
    t: float,
    odor: OdorParams,
    walls: Sequence[Wall] = (),
) -> float:
    """The odor at (x, y) at time t: the sum of the puffs (module docstring).

    A puff behind one of ``walls`` (the segment from it to (x, y) touches the wall)
    adds nothing: odor does not pass through walls. The one-point case of
    :func:`concentrations`.
    """
    return concentrations(puffs, ((x, y),), t, odor, walls)[0]


def concentrations(
    puffs: tuple[Puff, ...],
    points: Sequence[tuple[float, float]],
    t: float,
    odor: OdorParams,
    walls: Sequence[Wall] = (),
) -> list[float]:
    """The odor at each of ``points`` at time t (the insect's two antennae, at every step).

    At age ``a = t − t0`` a puff adds ``A (σ0² / σ²) exp(−|p − p0|² / 2σ² − k a)`` with
    ``σ² = σ0² + 2 D a`` (module docstring), unless a wall stands between it and the
    point. A puff nearer the point than every wall is in sight without a test: give
    the walls as :class:`briq.geometry.segments.Walls` (as :func:`interior_walls`
    does), whose grid knows how near they are
    (:func:`briq.geometry.segments.wall_clearance`).
    """
    s0 = odor.sigma0_mm * odor.sigma0_mm
    diffusion, decay = odor.diffusion_mm2_s, odor.decay_per_s
    out = []
    for x, y in points:
        near = wall_clearance(walls, x, y)
        near2 = near * near
        c = 0.0
        for px, py, t0, amount in puffs:
            age = t - t0
            if age < 0.0:
                continue
            dx, dy = x - px, y - py
            d2 = dx * dx + dy * dy
            if not d2 < near2 and crosses_any(px, py, x, y, walls):
                continue  # the puff is behind a wall
            s2 = s0 + 2.0 * diffusion * age
            c += amount * (s0 / s2) * math.exp(-d2 / (2.0 * s2) - decay * age)
        out.append(c)
    return out


def antennae(
    insect: Insect, params: InsectParams
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The left and right antenna tips, mm (left is counter-clockwise of the heading)."""
    h = math.radians(insect.heading)
    hx, hy = insect.x + params.head_mm * math.cos(h), insect.y + params.head_mm * math.sin(h)
    a = math.radians(params.antenna_angle_deg)
    r = params.antenna_mm
    return (
        (hx + r * math.cos(h + a), hy + r * math.sin(h + a)),
        (hx + r * math.cos(h - a), hy + r * math.sin(h - a)),
    )


def response_hazard(insect: Insect, c: float, params: InsectParams) -> float:
    """λ per second of starting to follow, at mean antenna concentration c."""
    if c < params.c_min:
        return 0.0
    return (
        params.response_rate_per_s
        * insect.reactivity
        * (1.0 - insect.habituation)
        * c
        / (c + params.c_half)
    )


def interior_walls(arena: Arena) -> Walls:
    """The arena's walls that are not on the platform's edge (the edge is a bound).

    Memoised on the arena object (a pure function of a frozen spec): the simulator's
    steps ask for it at every call that is not given its ``walls``. They come as
    :class:`briq.geometry.segments.Walls`, a tuple with its wall grid.
    """
    return _interior_walls(arena)


def _find_interior_walls(arena: Arena) -> Walls:
    w, h = arena.size_mm

    def on_edge(s: tuple[float, float, float, float]) -> bool:
        x0, y0, x1, y1 = s
        return (x0 == x1 and x0 in (0.0, w)) or (y0 == y1 and y0 in (0.0, h))

    return Walls([s for s in arena.walls if not on_edge(s)])


_interior_walls: IdentityMemo[Arena, Walls] = IdentityMemo(_find_interior_walls)


def _along(heading: float, wall_deg: float) -> float:
    """The direction along a wall (either way) nearer the heading."""
    d = (heading - wall_deg + 180.0) % 360.0 - 180.0
    return wall_deg % 360.0 if abs(d) <= 90.0 else (wall_deg + 180.0) % 360.0


def insect_step(
    insect: Insect,
    odor: tuple[Puff, ...],
    arena: Arena,
    params: SimParams,
    rng: np.random.Generator,
    walls: tuple[Wall, ...] | None = None,
    robot: tuple[float, float] | Sequence[tuple[float, ...]] | None = None,
) -> Insect:
    """One time step of ``params.insect.dt_s``: sense, decide, turn, walk (module docstring).

    ``walls`` are the arena's interior walls (:func:`interior_walls`, passed in so a
    loop computes them once). The insect never leaves the platform and never crosses
    a wall; odor behind a wall does not reach it. Once it meets a wall or the edge it
    follows the wall and answers no odor until it leaves (the thesis, ch. 4: "it only
    tries following the wall without any reactions"). It does not walk into the
    ``robot``: a robot's centre (x, y), or every robot's as a sequence of (x, y) or
    :class:`Robot` (chapter 5); a step that would make its body overlap one of theirs
    is not taken.
    """
    ip = params.insect
    dt = ip.dt_s
    t = insect.t
    walls = interior_walls(arena) if walls is None else walls
    x, y, heading, mode, left, react, hab = insect[:7]
    # Sense at the antennae (a wall-following insect does not answer odor at all).
    if odor and mode != WALL:
        cl, cr = concentrations(odor, antennae(insect, ip), t, params.odor, walls)
    else:
        cl = cr = 0.0
    c = 0.5 * (cl + cr)

    if mode in (IGNORE, FOLLOW, WALL):
        left -= dt
    if mode == IGNORE and left <= 0.0:
        mode = REST
    if mode in (REST, WALK):
        lam = response_hazard(insect, c, ip)
        if lam > 0.0 and rng.random() < -math.expm1(-lam * dt):
            if rng.random() < ip.p_ignore:
                mode, left = IGNORE, ip.ignore_s
            else:
                mode, left = FOLLOW, float(rng.exponential(ip.follow_mean_s))

    speed = 0.0
    if mode == FOLLOW:
        if left <= 0.0:
            mode = REST
        elif rng.random() < -math.expm1(-ip.sudden_turn_per_s * dt):
            heading = (
                heading + float(rng.choice((-1.0, 1.0))) * float(rng.uniform(90.0, 180.0))
            ) % 360.0
            mode = WALK
        else:
            if cl + cr >= ip.c_min:
                heading += ip.steer_gain_deg_s * dt * (cl - cr) / (cl + cr)
            heading = (
                heading + ip.follow_turn_deg_sqrt_s * math.sqrt(dt) * float(rng.standard_normal())
            ) % 360.0
            speed = ip.follow_speed_mm_s
            hab += ip.habituation_gain_per_s * (1.0 - hab) * dt
            h = math.radians(heading)
            hx, hy = x + ip.head_mm * math.cos(h), y + ip.head_mm * math.sin(h)
            r2 = ip.arrive_mm * ip.arrive_mm
            for p in odor:  # the head reached an odor source: the insect stops there
                if (hx - p.x) ** 2 + (hy - p.y) ** 2 <= r2:
                    mode, speed = REST, 0.0
                    break
    if mode == WALL:
        if left <= 0.0:
            mode = WALK
        else:
            speed = ip.walk_speed_mm_s
    if mode != FOLLOW:
        hab *= math.exp(-dt / ip.recovery_s)
    if mode == REST:
        if rng.random() < -math.expm1(-ip.rest_to_walk_per_s * dt):
            mode = WALK
    elif mode == WALK:
        if rng.random() < -math.expm1(-ip.walk_to_rest_per_s * dt):
            mode = REST
        else:
            heading = (
                heading + ip.walk_turn_deg_sqrt_s * math.sqrt(dt) * float(rng.standard_normal())
            ) % 360.0
            speed = ip.walk_speed_mm_s

    if speed > 0.0:
        h = math.radians(heading)
        nx, ny = x + speed * dt * math.cos(h), y + speed * dt * math.sin(h)
        wseg = first_crossed(x, y, nx, ny, walls)
        hit = (
            None if wseg is None else math.degrees(math.atan2(wseg[3] - wseg[1], wseg[2] - wseg[0]))
        )
        w, hgt = arena.size_mm
        m = ip.body_radius_mm
        if hit is None:
            if nx < m or nx > w - m:
                hit = 90.0
            elif ny < m or ny > hgt - m:
                hit = 0.0
        if hit is not None:  # stop at the wall, turn along it, follow it
            heading = _along(heading, hit)
            if mode != WALL:
                mode, left = WALL, float(rng.exponential(ip.wall_mean_s))
        elif robot is None or _clear_of_robots(nx, ny, robot, contact_mm(params)):
            x, y = nx, ny
    return Insect(x, y, heading, mode, left, react, hab, t + dt)


def _clear_of_robots(
    x: float, y: float, robot: tuple[float, float] | Sequence[tuple[float, ...]], contact: float
) -> bool:
    """Whether (x, y) is at least ``contact`` from the robot's centre (or from every robot's)."""
    first = robot[0]
    if isinstance(first, tuple):  # every robot's (x, y) or Robot
        for b in cast(Sequence[tuple[float, ...]], robot):  # noqa: SIM110 (faster than all())
            if math.hypot(x - b[0], y - b[1]) < contact:
                return False
        return True
    return math.hypot(x - first, y - cast(float, robot[1])) >= contact  # one robot's (x, y)


# ----------------------------------------------------------------------------- the robot


class Robot(NamedTuple):
    x: float
    y: float
    heading: float


def robot_bounds(arena: Arena, params: RobotParams) -> tuple[float, float, float, float]:
    """Where the robot's centre may be: the platform less its radius, (x0, y0, x1, y1)."""
    r = params.radius_mm
    w, h = arena.size_mm
    return r, r, w - r, h - r


def _may_move(
    robot: Robot,
    x: float,
    y: float,
    insect: Insect,
    bounds: tuple[float, float, float, float],
    walls: tuple[Wall, ...],
    params: SimParams,
    obstacles: Sequence[tuple[float, float]] = (),
) -> bool:
    """Whether the robot may go straight to (x, y): on the platform, clear of walls and insect.

    ``obstacles`` are the other robots' centres (chapter 5): (x, y) must be at least two
    robot radii from each.
    """
    x0, y0, x1, y1 = bounds
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        return False
    if math.hypot(x - insect.x, y - insect.y) < contact_mm(params):
        return False
    if obstacles:
        apart = 2.0 * params.robot.radius_mm
        for ox, oy in obstacles:
            if math.hypot(x - ox, y - oy) < apart:
                return False
    return clear_of(robot.x, robot.y, x, y, walls, params.robot.radius_mm * (1.0 - 1e-9))


def _circling(
    robot: Robot, target: tuple[float, float], insect: Insect, budget: float
) -> tuple[float, float]:
    """The unit direction of the drive to ``target`` that circles the insect, not through it.

    Far from the insect the robot goes straight; when the straight way would bring it
    nearer the insect than the target's own distance, it moves along the circle
    around the insect through its position (the thesis: "the artificial robot moves
    around the bio-insect at a restricted distance range"), pulled toward the
    target's radius.
    """
    tx, ty = target
    dx, dy = tx - robot.x, ty - robot.y
    dist = math.hypot(dx, dy)
    rx, ry = robot.x - insect.x, robot.y - insect.y
    r = math.hypot(rx, ry)
    rt = math.hypot(tx - insect.x, ty - insect.y)
    u = max(0.0, min(1.0, -(rx * dx + ry * dy) / (dist * dist)))
    closest = math.hypot(rx + u * dx, ry + u * dy)
    if closest >= min(r, rt) - 1e-9 or r == 0.0:
        return dx / dist, dy / dist
    cross = rx * (ty - insect.y) - ry * (tx - insect.x)
    sgn = 1.0 if cross >= 0 else -1.0
    ux, uy = -sgn * ry / r, sgn * rx / r
    radial = max(-1.0, min(1.0, (rt - r) / budget))
    ux, uy = ux + radial * rx / r, uy + radial * ry / r
    n = math.hypot(ux, uy)
    return ux / n, uy / n


def robot_toward(
    robot: Robot,
    target: tuple[float, float],
    insect: Insect,
    arena: Arena,
    params: SimParams,
    walls: tuple[Wall, ...],
    dt: float,
    obstacles: Sequence[tuple[float, float]] = (),
) -> Robot:
    """One step of the drive to ``target``: round the walls, round the insect, on the platform.

    The way is :func:`briq.geometry.segments.shortest_way` around the walls; the
    step toward its first point circles the insect (:func:`_circling`) or, if that
    is blocked, goes straight; a step that would leave the platform, touch a wall,
    the insect or one of ``obstacles`` (the other robots' centres, chapter 5: two
    robot radii from each) is not taken (the robot waits for the way to clear).
    When only another robot blocks the way, it steps round it instead, turned 45°
    left, 45° right, 90° left or 90° right, the first that is free (every robot
    turning the same way first, two that meet head-on pass each other).
    """
    rp = params.robot
    bounds = robot_bounds(arena, rp)
    budget = rp.speed_mm_s * dt
    way = shortest_way((robot.x, robot.y), target, walls, rp.radius_mm, bounds)
    if not way:
        return robot
    ax, ay = way[0]
    dx, dy = ax - robot.x, ay - robot.y
    dist = math.hypot(dx, dy)
    if dist == 0.0:
        return robot
    if dist <= budget:
        if _may_move(robot, ax, ay, insect, bounds, walls, params, obstacles):
            return Robot(ax, ay, math.degrees(math.atan2(dy, dx)) % 360.0)
        return robot
    cx, cy = _circling(robot, (ax, ay), insect, budget)
    for ux, uy in ((cx, cy), (dx / dist, dy / dist)):
        nx, ny = robot.x + budget * ux, robot.y + budget * uy
        if _may_move(robot, nx, ny, insect, bounds, walls, params, obstacles):
            return Robot(nx, ny, math.degrees(math.atan2(uy, ux)) % 360.0)
    if obstacles and _may_move(
        robot, robot.x + budget * cx, robot.y + budget * cy, insect, bounds, walls, params
    ):  # another robot is in the way: step round it (every robot turns left first)
        for c, s in _DETOURS:
            ux, uy = c * cx - s * cy, s * cx + c * cy
            nx, ny = robot.x + budget * ux, robot.y + budget * uy
            if _may_move(robot, nx, ny, insect, bounds, walls, params, obstacles):
                return Robot(nx, ny, math.degrees(math.atan2(uy, ux)) % 360.0)
    return robot


_DETOURS = tuple(
    (math.cos(math.radians(a)), math.sin(math.radians(a))) for a in (45.0, -45.0, 90.0, -90.0)
)
"""The turns (cos, sin) a robot tries, in order, to step round another robot in its way."""


def robot_retreat(
    robot: Robot,
    insect: Insect,
    arena: Arena,
    params: SimParams,
    walls: tuple[Wall, ...],
    dt: float,
    obstacles: Sequence[tuple[float, float]] = (),
) -> Robot:
    """Back away from an insect nearer than ``retreat_mm`` (on the platform, clear of walls).

    ``obstacles`` are the other robots' centres (chapter 5): the robot does not back
    into one (two robot radii from each).
    """
    rp = params.robot
    rx, ry = robot.x - insect.x, robot.y - insect.y
    r = math.hypot(rx, ry)
    if r >= rp.retreat_mm or r == 0.0:
        return robot
    step = min(rp.speed_mm_s * dt, rp.retreat_mm - r)
    bounds = robot_bounds(arena, rp)
    ux, uy = rx / r, ry / r
    for vx, vy in ((ux, uy), (ux - uy, uy + ux), (ux + uy, uy - ux)):  # away, or away and aside
        n = math.hypot(vx, vy)
        nx, ny = robot.x + step * vx / n, robot.y + step * vy / n
        if _may_move(robot, nx, ny, insect, bounds, walls, params, obstacles):
            return Robot(nx, ny, robot.heading)
    return robot


def reachable_target(
    insect: Insect,
    target: tuple[float, float],
    arena: Arena,
    params: SimParams,
    walls: tuple[Wall, ...],
) -> tuple[float, float]:
    """The action point as near ``target`` as the robot can stand, on the insect's side of walls.

    The point is moved onto the platform (less the robot's radius), then, if a wall
    stands between it and the insect (the odor would not reach the insect) or
    within the robot's radius of it, back along the line toward the insect until it
    is clear (SPEC.md §6: the robot respects walls and edges).
    """
    x0, y0, x1, y1 = robot_bounds(arena, params.robot)
    tx, ty = min(max(target[0], x0), x1), min(max(target[1], y0), y1)
    r = params.robot.radius_mm
    for k in range(20, -1, -1):
        s = k / 20.0
        px, py = insect.x + s * (tx - insect.x), insect.y + s * (ty - insect.y)
        if far_from(px, py, walls, r) and not crosses_any(insect.x, insect.y, px, py, walls):
            return px, py
    return tx, ty


def spray_point(
    robot: Robot, insect: Insect, params: SimParams, walls: tuple[Wall, ...]
) -> tuple[float, float]:
    """Where a spray's puff lands: the near side of the insect's body, if the jet reaches it.

    The robot "sprays toward the insect (an air pump puts the odor over the
    antennae)" (SPEC.md §3): the jet carries the odor from the robot's edge up to
    ``jet_reach_mm`` toward the insect's centre and lands at ``body_radius_mm``
    short of it. A wall in the way stops the jet at the robot (the puff is released
    at the robot's edge).
    """
    dx, dy = insect.x - robot.x, insect.y - robot.y
    d = math.hypot(dx, dy)
    if d == 0.0:
        return robot.x, robot.y
    ux, uy = dx / d, dy / d
    rp = params.robot
    reach = min(d - params.insect.body_radius_mm, rp.radius_mm + rp.jet_reach_mm)
    reach = max(reach, min(rp.radius_mm, d))
    px, py = robot.x + reach * ux, robot.y + reach * uy
    if crosses_any(robot.x, robot.y, px, py, walls):
        k = min(rp.radius_mm, d)
        return robot.x + k * ux, robot.y + k * uy
    return px, py
