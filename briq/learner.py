"""Algorithm 2 as a pure step: the chapter-4 learner (one robot, one insect).

``init_learner(config)`` → ``step(learner, observation, rng) → (learner, decision)``
→ … → ``end_episode(learner, result)``; every call returns a new learner and
leaves its arguments unchanged.

One observation ends the previous action (its t_e) and starts the next:

1. the insect's cell gives the area (Algorithm 1) and so the sub-goal;
2. the previous action gets its reward from (Δd, Δe) (eq. 4.1, 4.2), measured from
   the poses when spraying began (``spray_start``; without it the previous
   observation stands for t_s) to this observation — fuzzy (Table 4.1) or simple
   (Algorithm 3). Δd uses the sub-goal the action was chosen for at both ends: a
   switch of area during the action would otherwise make Δd jump by the distance
   between two sub-goals and reward the switch, not the insect's motion;
3. the episode ends here if the insect is in the goal area (success), in a
   restricted cell (failure), or the action budget ``max_iterations`` (or
   ``max_seconds``) is spent (failure);
4. Q(s, a) of the previous action is updated (eq. 2.5; a terminal state adds 0);
5. unless the episode ended, the next action is chosen ε-greedily in the state
   (sector of the insect's heading, sector of the direction insect → sub-goal),
   8 × 8 = 64 states, and its target is the action point of that sector.

A learner whose episode ended refuses further observations until
:func:`end_episode`, which advances the schedules (α, ε per eq. 4.9, 4.10) and
resets the per-episode fields; the Q-table carries over ("load previous states
and values", Algorithm 2). An action still pending at ``end_episode`` (an aborted
episode) is dropped unrewarded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import ModuleType
from typing import Any, NamedTuple, cast

import numpy as np
import numpy.typing as npt

from briq._memo import IdentityMemo
from briq.geometry.angles import AngleError, direction_deg, sector8
from briq.geometry.arena import Arena, in_goal, is_restricted, load_arena, location_cell, next_area, subgoal
from briq.fuzzy.inference import compile_rulebase
from briq.fuzzy.loading import load_rulebase
from briq.rl.qtable import PRESETS, Schedule, Schedules, bellman, choose
from briq.tasks.reaction import _UNIT8, action_point, distance_changes, simple_reward
from briq.fuzzy.rulebase import RuleBase

_speedups: ModuleType | None
try:
    from briq import _speedups
except ImportError:  # built without a C compiler: the reference runs everywhere
    _speedups = None

HAS_KERNEL = _speedups is not None
"""Whether the compiled step was built (``briq --version`` reports it)."""

FloatArray = npt.NDArray[np.float64]
N_STATES, N_ACTIONS = 64, 8
SCHEMA = "briq.learner/1"
REWARD_MODES = ("fuzzy", "simple")
RESULTS = ("success", "failure", "aborted")


class LearnerError(ValueError):
    """An observation, config or saved state the learner cannot take; says what and why."""


class Snapshot(NamedTuple):
    """Poses at one instant: the insect (x, y, heading°) and the robot (x, y), mm.

    Snapshot, Pending and Decision are named tuples: immutable and comparable like
    the frozen specs, and built once per step at a fifth of a dataclass's cost.
    """

    t: float
    insect: tuple[float, float, float]
    robot: tuple[float, float]


@dataclass(frozen=True, slots=True)
class Observation:
    """What the camera saw at time t, and optionally the poses when spraying began (t_s)."""

    t: float
    insect: tuple[float, float, float]
    robot: tuple[float, float]
    spray_start: Snapshot | None = None

    def snapshot(self) -> Snapshot:
        return Snapshot(self.t, self.insect, self.robot)


@dataclass(frozen=True, slots=True)
class LearnerConfig:
    """Everything a chapter-4 learner is configured with (defaults: the thesis' Exp. 1).

    ``max_iterations = 100`` is an assumption: the thesis gives no number (its 32
    episodes averaged 39 iterations, the shortest success took 20).
    """

    arena: Arena = field(default_factory=lambda: load_arena("maze_ch4"))
    reward_mode: str = "fuzzy"
    rulebase: RuleBase = field(default_factory=lambda: load_rulebase("reward_ch4"))
    schedules: Schedules = PRESETS["ch4"]
    max_iterations: int = 100
    max_seconds: float | None = None
    standoff_mm: float = 50.0
    simple_threshold: float = 25.0

    def problems(self) -> list[str]:
        p = []
        if self.reward_mode not in REWARD_MODES:
            p.append(
                f"reward_mode must be one of {', '.join(REWARD_MODES)}, got {self.reward_mode!r}"
            )
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            p.append(f"max_iterations must be a positive integer, got {self.max_iterations!r}")
        if self.max_seconds is not None and not (
            math.isfinite(self.max_seconds) and self.max_seconds > 0
        ):
            p.append(f"max_seconds must be positive or None, got {self.max_seconds!r}")
        if not (math.isfinite(self.standoff_mm) and self.standoff_mm > 0):
            p.append(f"standoff_mm must be positive, got {self.standoff_mm!r}")
        if not (math.isfinite(self.simple_threshold) and self.simple_threshold >= 0):
            p.append(f"simple_threshold must be >= 0, got {self.simple_threshold!r}")
        for name in ("alpha", "gamma", "epsilon"):
            s: Schedule = getattr(self.schedules, name)
            if not (0.0 <= s.floor <= s.start <= 1.0):
                p.append(f"schedule {name} must stay within [0, 1], got {s!r}")
        if len(self.rulebase.inputs) != 2:
            p.append(f"rulebase must take two inputs (dd, de), got {len(self.rulebase.inputs)}")
        return p


class Pending(NamedTuple):
    """The action under way: chosen at ``at`` in state ``state`` toward ``goal``."""

    at: Snapshot
    state: int
    action: int
    goal: tuple[float, float]


class Learner(NamedTuple):
    """The learner's whole state, immutable, comparable and hashable.

    ``q`` is the 64 × 8 Q-table as a tuple of row tuples: a step replaces one row, a
    few hundred nanoseconds, where copying an array would cost microseconds
    (``numpy.asarray(learner.q)`` gives the array).
    """

    config: LearnerConfig
    q: tuple[tuple[float, ...], ...]
    episode: int = 0
    iteration: int = 0
    area: int = 1
    episode_start_t: float | None = None
    pending: Pending | None = None
    outcome: str | None = None  # set when step ended the episode; cleared by end_episode
    successes: int = 0
    failures: int = 0
    aborted: int = 0
    total_iterations: int = 0


class Decision(NamedTuple):
    """What one observation led to (see the module docstring)."""

    state: int
    heading_sector: int
    goal_sector: int
    area: int
    subgoal: tuple[float, float]
    action: int | None
    target: tuple[float, float] | None
    explored: bool
    reward: float | None
    dd: float | None
    de: float | None
    outcome: str | None
    reason: str | None
    episode: int
    iteration: int


def alpha(learner: Learner) -> float:
    """α of the learner's current episode."""
    return learner.config.schedules.alpha.value_at(learner.episode)


def gamma(learner: Learner) -> float:
    """Γ of the learner's current episode."""
    return learner.config.schedules.gamma.value_at(learner.episode)


def epsilon(learner: Learner) -> float:
    """ε of the learner's current episode."""
    return learner.config.schedules.epsilon.value_at(learner.episode)


def state_index(heading_sector: int, goal_sector: int) -> int:
    """(heading sector, goal sector), each 1…8 → state 0…63 = 8 (h − 1) + (g − 1)."""
    return 8 * (heading_sector - 1) + (goal_sector - 1)


def init_learner(config: LearnerConfig | None = None) -> Learner:
    """A fresh learner: Q = 0 (every action of every state a tie), episode 0."""
    cfg = LearnerConfig() if config is None else config
    problems = cfg.problems()
    if problems:
        raise LearnerError("; ".join(problems))
    return Learner(config=cfg, q=((0.0,) * N_ACTIONS,) * N_STATES, area=cfg.arena.start_area)


_FLOATS = {float}


def _check_observation(obs: Observation, last_t: float | None, arena: Arena) -> None:
    s = obs.spray_start
    values = (obs.t, *obs.insect, *obs.robot) + (() if s is None else (s.t, *s.insect, *s.robot))
    if set(map(type, values)) != _FLOATS or not math.isfinite(
        math.fsum(values)
    ):  # fast path: finite floats
        names = ["t", "insect.x", "insect.y", "insect.heading", "robot.x", "robot.y"]
        names += [f"spray_start.{n}" for n in names]
        for name, v in zip(names, values, strict=False):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise LearnerError(f"{name} must be a finite number, got {v!r}")
    w, h = arena.size_mm
    points = [("insect", obs.insect), ("robot", obs.robot)]
    if s is not None:
        points += [("spray_start.insect", s.insect), ("spray_start.robot", s.robot)]
    for name, p in points:
        if not (0.0 <= p[0] <= w and 0.0 <= p[1] <= h):
            raise LearnerError(
                f"{name} position ({p[0]!r}, {p[1]!r}) is outside the platform [0, {w!r}] x [0, {h!r}] mm"
            )
    if last_t is not None and obs.t < last_t:
        raise LearnerError(f"t went backwards: {obs.t!r} after {last_t!r}")
    if s is not None and not ((last_t is None or s.t >= last_t) and s.t <= obs.t):
        raise LearnerError(
            f"spray_start.t must lie between the previous observation ({last_t!r}) and t ({obs.t!r}), got {s.t!r}"
        )


def step(
    learner: Learner, observation: Observation, rng: np.random.Generator
) -> tuple[Learner, Decision]:
    """One observation → the reward of the previous action, the update, the next action.

    Runs the compiled kernel (``briq._speedups``) when it was built and takes the
    arguments, else :func:`step_reference`; the two give the same learner, the same
    decision and the same random stream, bit for bit.
    """
    kernel = _kernel(learner.config)
    if kernel is not None:
        out = kernel.step(learner, observation, rng)
        if out is not None:
            return cast(tuple[Learner, Decision], out)
    return step_reference(learner, observation, rng)


def step_reference(
    learner: Learner, observation: Observation, rng: np.random.Generator
) -> tuple[Learner, Decision]:
    """:func:`step` in Python: the reference the compiled kernel is tested against."""
    cfg = learner.config
    if learner.outcome is not None:
        raise LearnerError(
            f"episode {learner.episode} is over ({learner.outcome}): call end_episode before the next observation"
        )
    pend = learner.pending
    _check_observation(observation, None if pend is None else pend.at.t, cfg.arena)
    arena = cfg.arena
    ix, iy = location_cell(observation.insect[0], observation.insect[1], arena)
    cell = (ix, iy)
    area = next_area(learner.area, cell, arena)
    goal = subgoal(area, arena)
    bx, by, heading = observation.insect
    h_sec = sector8(heading)
    try:
        g_sec = sector8(direction_deg((bx, by), goal))
    except AngleError:  # the insect stands on its sub-goal: no direction, call it sector 1
        g_sec = 1
    s_now = state_index(h_sec, g_sec)
    start_t = observation.t if learner.episode_start_t is None else learner.episode_start_t

    reward = dd = de = None
    if pend is not None:
        ts = observation.spray_start or pend.at
        # Plain tuples: distance_changes takes its no-numpy path for finite floats.
        dd, de = distance_changes(
            (ts.insect[0], ts.insect[1]), (bx, by), pend.goal, pend.goal, ts.robot
        )
        if cfg.reward_mode == "fuzzy":
            crb = compile_rulebase(
                cfg.rulebase
            )  # memoised; the scalar path without evaluate's checks
            reward = crb.scalar_centroid(crb.scalar_levels((dd, de))[1])[0]
        else:
            reward = simple_reward(dd, de, cfg.simple_threshold)

    outcome = reason = None
    if in_goal(cell, arena):
        outcome, reason = "success", "goal"
    elif is_restricted(cell, arena):
        outcome, reason = "failure", "restricted"
    elif learner.iteration >= cfg.max_iterations:
        outcome, reason = "failure", "max_iterations"
    elif cfg.max_seconds is not None and observation.t - start_t >= cfg.max_seconds:
        outcome, reason = "failure", "max_seconds"

    q = learner.q
    sch, ep = cfg.schedules, learner.episode
    if pend is not None and reward is not None:  # eq. 2.5 on the one row that changes
        row = list(q[pend.state])
        future = 0.0 if outcome is not None else max(q[s_now])
        row[pend.action] = bellman(
            row[pend.action], reward, future, sch.alpha.value_at(ep), sch.gamma.value_at(ep)
        )
        q = (*q[: pend.state], tuple(row), *q[pend.state + 1 :])

    action = target = None
    explored = False
    new_pending = None
    iteration = learner.iteration
    if outcome is None:
        action, explored = choose(q[s_now], None, sch.epsilon.value_at(ep), rng)
        target = action_point((bx, by), action, cfg.standoff_mm)
        new_pending = Pending(
            Snapshot(observation.t, observation.insect, observation.robot), s_now, action, goal
        )
        iteration += 1
    # Positional, in field order (Learner and Decision below): the hot path of a controller.
    new = Learner(
        cfg, q, ep, iteration, area, start_t, new_pending, outcome,
        learner.successes, learner.failures, learner.aborted,
        learner.total_iterations + (1 if action is not None else 0),
    )  # fmt: skip
    decision = Decision(
        s_now,
        h_sec,
        g_sec,
        area,
        goal,
        action,
        target,
        explored,
        reward,
        dd,
        de,
        outcome,
        reason,
        ep,
        iteration,
    )
    return new, decision


# ----------------------------------------------------------------------------- the C kernel


def kernel_data(cfg: LearnerConfig) -> tuple[Any, ...] | None:
    """The constants the C kernel is built from, or None if it does not take ``cfg``.

    It takes the thesis' reward rule bases (two inputs, a full rule table, no
    don't-care terms) and the simple reward; anything else runs the reference.
    """
    a = cfg.arena
    if any(type(x) is not float or type(y) is not float for _, x, y in a.subgoals):
        return None  # the reference hands the sub-goal's own numbers on
    nx, ny = a.grid
    w, h = a.size_mm
    cells = bytearray(nx * ny)
    for ix, iy in a.restricted:
        cells[ix * ny + iy] = 1
    for ix, iy in a.goal:  # a goal cell is tested first, as in step_reference
        cells[ix * ny + iy] = 2
    arena = (
        float(w), float(h), nx, ny, bytes(cells),
        tuple((t.from_area, t.to_area, t.axis == "x", t.op == "<", float(t.value))
              for t in a.transitions),
        a.subgoals,
    )  # fmt: skip
    if cfg.reward_mode == "fuzzy":
        crb = compile_rulebase(cfg.rulebase)
        if crb.rules_2d is None or crb.any_dont_care or len(crb.fuzzifiers) != 2:
            return None
        fz = tuple(
            (f.lo, f.hi, tuple(f.xs_list), tuple(f.xa_list), tuple(f.d_list),
             tuple(tuple((j, ya, dy) for j, ya, dy, _ in act) for act in f.active))
            for f in crb.fuzzifiers
        )  # fmt: skip
        subsets = tuple((tuple(sub), tuple(pieces)) for sub, pieces in crb.subset_pieces)
        fuzzy = (*fz, crb.rules_2d, crb.n_out, subsets, crb.default, crb.shift,
                 crb.out_lo, crb.out_hi)  # fmt: skip
        reward: tuple[bool, float, tuple[Any, ...] | None] = (
            True,
            float(cfg.simple_threshold),
            fuzzy,
        )
    else:
        reward = (False, float(cfg.simple_threshold), None)
    sch = cfg.schedules
    schedules = tuple(
        float(v) for s in (sch.alpha, sch.gamma, sch.epsilon) for v in (s.start, s.delta, s.floor)
    )
    unit8 = tuple(v for cs in _UNIT8 for v in cs)
    max_s = None if cfg.max_seconds is None else float(cfg.max_seconds)
    return (
        cfg, (Learner, Decision, Pending, Snapshot), math.hypot, arena, reward, schedules,
        int(cfg.max_iterations), max_s, float(cfg.standoff_mm), unit8,
    )  # fmt: skip


def _build_kernel(cfg: LearnerConfig) -> Any:
    """The compiled step for ``cfg``, or None (no kernel built, or not for this config)."""
    if _speedups is None:
        return None
    data = kernel_data(cfg)
    if data is None:
        return None
    try:
        return _speedups.Kernel(*data)
    except (ValueError, TypeError, OverflowError):  # beyond the kernel's fixed sizes (16 terms)
        return None


_kernel: IdentityMemo[LearnerConfig, Any] = IdentityMemo(_build_kernel)
"""The compiled step for a config, memoised on identity like compile_rulebase."""


def end_episode(learner: Learner, result: str) -> Learner:
    """Close the episode: tally ``result``, advance the schedules, reset per-episode fields."""
    if result not in RESULTS:
        raise LearnerError(f"result must be one of {', '.join(RESULTS)}, got {result!r}")
    return learner._replace(
        episode=learner.episode + 1,
        iteration=0,
        area=learner.config.arena.start_area,
        episode_start_t=None,
        pending=None,
        outcome=None,
        successes=learner.successes + (result == "success"),
        failures=learner.failures + (result == "failure"),
        aborted=learner.aborted + (result == "aborted"),
    )


# ----------------------------------------------------------------------------- persistence


def _snap_dict(s: Snapshot) -> dict[str, Any]:
    return {"t": s.t, "insect": list(s.insect), "robot": list(s.robot)}


def learner_to_dict(learner: Learner) -> dict[str, Any]:
    """A JSON-ready dict of everything learned and counted (no pickle anywhere)."""
    p = learner.pending
    return {
        "schema": SCHEMA,
        "mode": learner.config.reward_mode,
        "arena": learner.config.arena.name,
        "rulebase": learner.config.rulebase.name,
        "q": [list(row) for row in learner.q],
        "episode": learner.episode,
        "iteration": learner.iteration,
        "area": learner.area,
        "episode_start_t": learner.episode_start_t,
        "pending": None
        if p is None
        else {
            "at": _snap_dict(p.at),
            "state": p.state,
            "action": p.action,
            "goal": list(p.goal),
        },
        "outcome": learner.outcome,
        "tallies": {
            "successes": learner.successes,
            "failures": learner.failures,
            "aborted": learner.aborted,
            "total_iterations": learner.total_iterations,
        },
    }


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _count(d: dict[str, Any], key: str, problems: list[str]) -> int:
    v = d.get(key)
    if not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
        problems.append(f"{key} must be a non-negative integer, got {v!r}")
        return 0
    return v


def learner_from_dict(d: Any, config: LearnerConfig) -> Learner:
    """Rebuild a learner saved by :func:`learner_to_dict`; every problem is named.

    The state must have this schema version and have been written for the same
    reward mode and arena as ``config``.
    """
    if not isinstance(d, dict):
        raise LearnerError(f"learner state must be an object, got {type(d).__name__}")
    problems: list[str] = []
    if d.get("schema") != SCHEMA:
        raise LearnerError(f"schema must be {SCHEMA!r}, got {d.get('schema')!r}")
    if d.get("mode") != config.reward_mode:
        problems.append(
            f"state was written for reward mode {d.get('mode')!r}, not {config.reward_mode!r}"
        )
    if d.get("arena") != config.arena.name:
        problems.append(
            f"state was written for arena {d.get('arena')!r}, not {config.arena.name!r}"
        )
    raw_q = d.get("q")
    q: tuple[tuple[float, ...], ...] = ((0.0,) * N_ACTIONS,) * N_STATES
    try:
        arr = np.array(raw_q, dtype=np.float64)
        if arr.shape != (N_STATES, N_ACTIONS):
            problems.append(f"q must be {N_STATES} x {N_ACTIONS}, got shape {arr.shape}")
        elif not np.isfinite(arr).all():
            i, j = np.argwhere(~np.isfinite(arr))[0]
            problems.append(f"q[{i}][{j}] must be finite, got {float(arr[i, j])!r}")
        else:
            q = tuple(tuple(row) for row in arr.tolist())
    except (TypeError, ValueError):
        problems.append("q must be a 64 x 8 array of numbers")
    episode = _count(d, "episode", problems)
    iteration = _count(d, "iteration", problems)
    area = d.get("area")
    if not isinstance(area, int) or area not in config.arena.areas():
        problems.append(f"area must be one of {config.arena.areas()}, got {area!r}")
        area = config.arena.start_area
    est = d.get("episode_start_t")
    if est is not None and not _finite(est):
        problems.append(f"episode_start_t must be a finite number or null, got {est!r}")
    outcome = d.get("outcome")
    if outcome not in (None, "success", "failure"):
        problems.append(f"outcome must be null, success or failure, got {outcome!r}")
    raw_tallies = d.get("tallies")
    tallies: dict[str, Any] = raw_tallies if isinstance(raw_tallies, dict) else {}
    if not tallies:
        problems.append("tallies must be an object")
    counts = {
        k: _count(tallies, k, problems)
        for k in ("successes", "failures", "aborted", "total_iterations")
    }
    pending = None
    p = d.get("pending")
    if p is not None:
        try:
            at = p["at"]
            snap = Snapshot(
                float(at["t"]),
                (float(at["insect"][0]), float(at["insect"][1]), float(at["insect"][2])),
                (float(at["robot"][0]), float(at["robot"][1])),
            )
            pending = Pending(
                snap, int(p["state"]), int(p["action"]), (float(p["goal"][0]), float(p["goal"][1]))
            )
            nums = [snap.t, *snap.insect, *snap.robot, *pending.goal]
            if not all(math.isfinite(v) for v in nums):
                problems.append("pending: every number must be finite")
            if not (0 <= pending.state < N_STATES and 0 <= pending.action < N_ACTIONS):
                problems.append(
                    f"pending: state {pending.state} or action {pending.action} out of range"
                )
        except (KeyError, TypeError, ValueError, IndexError):
            problems.append(f"pending must be null or {{at, state, action, goal}}, got {p!r}")
    if problems:
        raise LearnerError("; ".join(problems))
    return Learner(
        config=config,
        q=q,
        episode=episode,
        iteration=iteration,
        area=area,
        episode_start_t=None if est is None else float(est),
        pending=pending,
        outcome=outcome,
        successes=counts["successes"],
        failures=counts["failures"],
        aborted=counts["aborted"],
        total_iterations=counts["total_iterations"],
    )


# ----------------------------------------------------------------------------- config files

_CONFIG_KEYS = {
    "alpha",
    "gamma",
    "epsilon",
    "max_iterations",
    "max_seconds",
    "standoff_mm",
    "simple_threshold",
}


def _schedule_from(where: str, v: Any, problems: list[str]) -> Schedule | None:
    if _finite(v):
        return Schedule.constant(float(v))
    if isinstance(v, dict):
        unknown = set(v) - {"start", "delta", "floor"}
        if unknown:
            problems.append(
                f"{where}: unknown field(s) {', '.join(sorted(unknown))} (expected start, delta, floor)"
            )
            return None
        if "start" not in v or not all(_finite(x) for x in v.values()):
            problems.append(f"{where}: expected {{start, delta, floor}} numbers, got {v!r}")
            return None
        start = float(v["start"])
        try:
            return Schedule(
                start,
                float(v.get("delta", 0.0)),
                float(v.get("floor", start if not v.get("delta") else 0.0)),
            )
        except ValueError as exc:
            problems.append(f"{where}: {exc}")
            return None
    problems.append(f"{where}: expected a number or {{start, delta, floor}}, got {v!r}")
    return None


def config_from_dict(d: Any, base: LearnerConfig) -> LearnerConfig:
    """``base`` with the learning parameters of a config file (dict form) applied.

    Keys: ``alpha``, ``gamma``, ``epsilon`` (a number for a constant, or
    ``{start, delta, floor}``), ``max_iterations``, ``max_seconds``, ``standoff_mm``,
    ``simple_threshold``. Unknown keys and bad values are all reported at once.
    """
    if not isinstance(d, dict):
        raise LearnerError(f"config must be an object/table, got {type(d).__name__}")
    problems = [
        f"unknown config key {k!r} (expected {', '.join(sorted(_CONFIG_KEYS))})"
        for k in d
        if k not in _CONFIG_KEYS
    ]
    sch = {}
    for name in ("alpha", "gamma", "epsilon"):
        sch[name] = getattr(base.schedules, name)
        if name in d:
            s = _schedule_from(name, d[name], problems)
            if s is not None:
                sch[name] = s
    changes: dict[str, Any] = {"schedules": Schedules(sch["alpha"], sch["gamma"], sch["epsilon"])}
    if "max_iterations" in d:
        v = d["max_iterations"]
        if isinstance(v, bool) or not isinstance(v, int):
            problems.append(f"max_iterations: expected a positive integer, got {v!r}")
        else:
            changes["max_iterations"] = v
    for key in ("max_seconds", "standoff_mm", "simple_threshold"):
        if key in d:
            if not _finite(d[key]):
                problems.append(f"{key}: expected a finite number, got {d[key]!r}")
            else:
                changes[key] = float(d[key])
    cfg = replace(base, **changes)
    problems += cfg.problems()
    if problems:
        raise LearnerError("; ".join(problems))
    return cfg
