"""Chapter 6's hierarchical learner: the behaviour level over the action level (thesis §6.3–6.4).

One call of :func:`hier_step` per observation, pure: ``(config, state,
observation, rng) -> (state, decision)``. An observation carries the robot's pose
and, when the camera sees the insect, the camera's azimuth and elevation (and
optionally the silhouette's contour); otherwise nothing.

Seen: the insect's position comes from eq. 6.1–6.2 (:func:`briq.geometry.camera.insect_xy`),
its heading from the contour (:func:`briq.geometry.contour.heading_from_contour`).
Without a contour briq reads the heading as the direction the insect moved since
it was last seen (if it moved at least ``go_mm``), else the last heading known,
else, at a first sighting, the camera's line of sight (our reading). Then:

1. the pending action, if any, is learned from: :func:`briq.tasks.ch6.classify_motion`
   says whether the insect did the chosen motion; that cell's tries (and successes)
   are counted and its "choose" value updated with reward 1 (or 0), terminal; the
   behaviour level is updated with reward 1 when the new behaviour state is the
   goal state 1 (terminal), else 0 (eq. 2.5, α = 0.9, Γ = 0.85);
2. the goal point is kept, or found anew (:func:`briq.geometry.trajectory.goal`)
   when there is none, it was reached, or the insect is farther than ``regoal_mm``;
3. the behaviour state picks a motion ε-greedily, the inner search of that motion's
   action level picks a cell (starting from the robot's own cell), and the decision
   is to go to the cell's centre and spray.

Not seen: the pending action is dropped (its outcome is unknown) and the decision
is the next command of the lost-insect search (:func:`briq.tasks.ch6.search_command`),
counted from the robot's heading when the insect was lost.

The module is an agent of :class:`briq.agents.agent.Agent`: ``step`` is
:func:`hier_step`, ``end_episode`` :func:`end_hier_episode` (the new start of
:meth:`HierAgent.new_episode`), ``in_progress`` :func:`hier_in_progress`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, NamedTuple

import numpy as np

from briq.agents.common import MAX_COUNT, count
from briq.codec import is_finite_number, show
from briq.geometry.camera import insect_xy
from briq.geometry.contour import heading_from_contour
from briq.geometry.trajectory import as_polyline, goal
from briq.rl.qtable import FloatArray, epsilon_greedy, q_update, zero_table
from briq.tasks.ch6 import (
    CHOOSE,
    MOTIONS,
    N_BEHAVIOR_STATES,
    N_CELLS,
    SUB_ACTIONS,
    Act,
    Ch6Error,
    Ch6Observation,
    Ch6Params,
    Pose3,
    Search,
    Sighting,
    action_cell,
    action_position,
    behavior_state,
    classify_motion,
    goal_rates,
    inner_search,
    is_behavior_goal,
    search_command,
)
from briq.tasks.observation import RESULTS

FRONT_MIDDLE = 1  # section 0 (ahead), range 1: where a walk starts when the robot is nowhere near


@dataclass(frozen=True, slots=True)
class HierConfig:
    """What the learner is configured with: the numbers and the trajectory to follow."""

    params: Ch6Params
    trajectory: tuple[tuple[float, float], ...]
    closed: bool = True

    def __post_init__(self) -> None:
        as_polyline(self.trajectory, self.closed)
        problems = self.params.problems()
        if not problems:
            problems = _track_problems(self.params, self.trajectory)
        if problems:
            raise Ch6Error("; ".join(problems))


def _track_problems(p: Ch6Params, trajectory: tuple[tuple[float, float], ...]) -> list[str]:
    """What makes finite, positive parameters unusable on this trajectory (#22): the goal
    circle (radius ``m_mm``) must be able to leave some of the trajectory outside it, and
    the camera's nearest search view (at ``elevation_start_deg``) must land within the
    trajectory's extent D, the largest distance between two of its points; else every
    sighting is refused, or none is ever made."""
    out: list[str] = []
    if not p.near_mm < p.m_mm:
        out.append(f"near_mm must be < m_mm ({p.m_mm!r}), got {p.near_mm!r}")
    extent = max(math.dist(a, b) for a in trajectory for b in trajectory)
    if not p.m_mm < extent / 2.0:
        out.append(
            f"m_mm must be below half the trajectory's extent ({extent / 2.0:.6g} mm: a goal "
            f"circle as large could hold the whole trajectory), got {p.m_mm!r}"
        )
    e = p.elevation_start_deg
    ahead = insect_xy((0.0, 0.0), 0.0, 0.0, e, r1=p.r1_mm, l=p.l_mm, h1=p.h1_mm)[0]
    if not ahead <= extent:
        out.append(
            f"camera: r1_mm {p.r1_mm!r}, l_mm {p.l_mm!r}, h1_mm {p.h1_mm!r} see the floor "
            f"{ahead:.6g} mm ahead at elevation_start_deg {e!r}, beyond the trajectory's "
            f"extent ({extent:.6g} mm): the camera would never see the insect on it"
        )
    return out


class Pending(NamedTuple):
    """The action under way: where it started and what it aimed at."""

    state: int  # behaviour state 1…8
    motion: int
    cell: int
    before: Pose3
    goal: tuple[float, float]


@dataclass(frozen=True, slots=True)
class HierState:
    """What the learner carries between observations (tables read-only)."""

    q_behavior: FloatArray  # 8 × 5
    q_action: tuple[FloatArray, ...]  # 5 tables of 21 × 9
    tries: tuple[tuple[int, ...], ...]  # 5 × 21
    successes: tuple[tuple[int, ...], ...]
    pending: Pending | None = None
    goal: tuple[float, float] | None = None
    insect: Pose3 | None = None  # last seen
    lost: int = 0  # search commands since the insect was lost
    search_heading: float = 0.0
    iterations: int = 0  # actions taken
    searches: int = 0  # search commands given


def init_hier(config: HierConfig | None = None) -> HierState:
    """A learner that knows nothing: all tables zero, no counts (the same for every config)."""
    zeros = tuple(tuple(0 for _ in range(N_CELLS)) for _ in MOTIONS)
    return HierState(
        zero_table(N_BEHAVIOR_STATES, len(MOTIONS)),
        tuple(zero_table(N_CELLS, len(SUB_ACTIONS)) for _ in MOTIONS),
        zeros,
        zeros,
    )


def _bump(table: tuple[tuple[int, ...], ...], m: int, c: int) -> tuple[tuple[int, ...], ...]:
    row = list(table[m])
    row[c] += 1
    return (*table[:m], tuple(row), *table[m + 1 :])


def _heading(
    params: Ch6Params, state: HierState, robot: Pose3, s: Sighting, xy: tuple[float, float]
) -> float:
    if s.contour is not None:
        return heading_from_contour(s.contour)
    last = state.insect
    if last is not None:
        dx, dy = xy[0] - last[0], xy[1] - last[1]
        if math.hypot(dx, dy) >= params.go_mm:
            return math.degrees(math.atan2(dy, dx)) % 360.0
        return last[2]
    return (math.fmod(robot[2], 360.0) + math.fmod(s.azimuth_deg, 360.0)) % 360.0  # no overflow


def sighted_xy(params: Ch6Params, robot: Pose3, s: Sighting) -> tuple[float, float]:
    """The floor point where the camera of the robot at ``robot`` sees the insect (eq. 6.1–6.2)."""
    return insect_xy(
        (robot[0], robot[1]), robot[2], s.azimuth_deg, s.elevation_deg,
        r1=params.r1_mm, l=params.l_mm, h1=params.h1_mm,
    )  # fmt: skip


def _goal_geometry(pose: Pose3, g: tuple[float, float]) -> tuple[float, float]:
    """(direction in degrees, distance) from the insect to the goal; at the goal itself, its heading."""
    dx, dy = g[0] - pose[0], g[1] - pose[1]
    d = math.hypot(dx, dy)
    return (pose[2] if d == 0.0 else math.degrees(math.atan2(dy, dx)) % 360.0), d


def start_cell(pose: Pose3, robot_xy: tuple[float, float], params: Ch6Params) -> int:
    """The inner walk's first cell: the robot's own cell, its distance clamped into the ranges."""
    dx, dy = robot_xy[0] - pose[0], robot_xy[1] - pose[1]
    d = math.hypot(dx, dy)
    if d == 0.0:
        return FRONT_MIDDLE
    lo, hi = params.ranges_mm[0], params.ranges_mm[-1]
    k = min(max(d, lo), hi) / d
    cell = action_cell(pose, (pose[0] + k * dx, pose[1] + k * dy), params)
    return FRONT_MIDDLE if cell is None else cell


def _learn(params: Ch6Params, state: HierState, p: Pending, pose: Pose3) -> tuple[HierState, int]:
    """Learn from the pending action ``p`` now that its outcome is seen; the new behaviour state."""
    done = classify_motion(p.before, pose, params)
    ok = done == p.motion
    qa = list(state.q_action)
    qa[p.motion] = q_update(
        qa[p.motion], p.cell, CHOOSE, 1.0 if ok else 0.0, p.cell,
        alpha=params.alpha, gamma=params.gamma, terminal=True,
    )  # fmt: skip
    direction, dist = _goal_geometry(pose, p.goal)
    s_next = behavior_state(pose[2], direction, dist, params)
    reached = is_behavior_goal(s_next)
    qb = q_update(
        state.q_behavior, p.state - 1, p.motion, 1.0 if reached else 0.0, s_next - 1,
        alpha=params.alpha, gamma=params.gamma, terminal=reached,
    )  # fmt: skip
    succ = _bump(state.successes, p.motion, p.cell) if ok else state.successes
    out = replace(
        state, q_behavior=qb, q_action=tuple(qa), tries=_bump(state.tries, p.motion, p.cell),
        successes=succ, pending=None,
    )  # fmt: skip
    return out, s_next


def hier_step(
    config: HierConfig, state: HierState, obs: Ch6Observation, rng: np.random.Generator
) -> tuple[HierState, Act | Search]:
    """One observation in, the next decision out (module docstring)."""
    params = config.params
    rx, ry, rh = obs.robot
    if not all(math.isfinite(v) for v in (obs.t, rx, ry, rh)):
        raise Ch6Error(f"t and robot pose must be finite, got t={obs.t!r}, robot={obs.robot!r}")
    s = obs.sighting
    if s is None:
        k = state.lost
        heading0 = rh if k == 0 else state.search_heading
        cmd = search_command(k, heading0, params)
        state = replace(
            state, pending=None, lost=k + 1, search_heading=heading0, searches=state.searches + 1
        )
        return state, Search(cmd, k)
    xy = sighted_xy(params, obs.robot, s)
    pose = (xy[0], xy[1], _heading(params, state, obs.robot, s, xy))
    reached = False
    if state.pending is not None:
        state, s_next = _learn(params, state, state.pending, pose)
        reached = is_behavior_goal(s_next)
    g = state.goal
    if g is None or reached or math.dist(g, xy) > params.regoal_mm:
        found = goal(xy, config.trajectory, params.m_mm, config.closed)
        g = (found.x, found.y)
    direction, dist = _goal_geometry(pose, g)
    bs = behavior_state(pose[2], direction, dist, params)
    m, _ = epsilon_greedy(state.q_behavior[bs - 1], params.epsilon_behavior, rng)
    search = inner_search(
        state.q_action[m], goal_rates(state.tries[m], state.successes[m]),
        start_cell(pose, (rx, ry), params), rng, params,
    )  # fmt: skip
    qa = (*state.q_action[:m], search.q, *state.q_action[m + 1 :])
    target = action_position(pose, search.cell, params)
    state = replace(
        state, q_action=qa, pending=Pending(bs, m, search.cell, pose, g), goal=g, insect=pose,
        lost=0, iterations=state.iterations + 1,
    )  # fmt: skip
    return state, Act(target, m, search.cell, bs, g, pose, search.walk)


def behavior_value_sums(state: HierState) -> tuple[float, ...]:
    """Per behaviour state, the sum of its Q-values: Fig. 6.5-(a)'s "sum of total rewards of each state"."""
    return tuple(float(v) for v in np.asarray(state.q_behavior).sum(axis=1))


@dataclass(frozen=True, slots=True)
class HierAgent:
    """The learner as an agent of :func:`briq.sim.ch6.run_ch6`: ``decide`` and ``new_episode``."""

    config: HierConfig
    rng: np.random.Generator

    def decide(self, state: HierState, obs: Ch6Observation) -> tuple[HierState, Act | Search]:
        return hier_step(self.config, state, obs, self.rng)

    def new_episode(self, state: HierState) -> HierState:
        """A new start: the last action's outcome is never seen; the goal and the insect are new."""
        return _restarted(state)


def _restarted(state: HierState) -> HierState:
    return replace(state, pending=None, goal=None, insect=None, lost=0)


def hier_in_progress(state: HierState) -> bool:
    """Whether an observation came since the episode's start (:meth:`HierAgent.new_episode`):
    the insect was seen, or is being searched for."""
    return state.insect is not None or state.lost > 0


def end_hier_episode(config: HierConfig, state: HierState, result: str) -> HierState:
    """Close the episode in progress as :meth:`HierAgent.new_episode` starts the next.

    Chapter 6 tallies no results: ``result`` is only checked. Raises :class:`Ch6Error`
    for a ``result`` that is none of ``RESULTS`` or when no episode is in progress.
    """
    if result not in RESULTS:
        raise Ch6Error(f"result must be one of {', '.join(RESULTS)}, got {result!r}")
    if not hier_in_progress(state):
        raise Ch6Error("no episode in progress (no observation since its start): nothing to end")
    return _restarted(state)


# ----------------------------------------------------------------------------- persistence

SCHEMA = "briq.hier/1"


class HierStateError(ValueError):
    """A saved hierarchical state that cannot be loaded; says what and where."""


def hier_to_dict(state: HierState, config: HierConfig) -> dict[str, Any]:
    """A JSON-ready dict of everything learned and counted, and the parameters it was learned under.

    :func:`hier_from_dict` checks the parameters and the trajectory against its config.
    The pending action, the goal and the last seen insect are kept, so that a
    process restarted mid-run goes on where it stopped.
    """
    p = state.pending
    return {
        "schema": SCHEMA,
        "params": {f.name: _plain(getattr(config.params, f.name)) for f in fields(config.params)},
        "trajectory": [list(q) for q in config.trajectory],
        "closed": config.closed,
        "q_behavior": state.q_behavior.tolist(),
        "q_action": [q.tolist() for q in state.q_action],
        "tries": [list(r) for r in state.tries],
        "successes": [list(r) for r in state.successes],
        "pending": None
        if p is None
        else {
            "state": p.state,
            "motion": p.motion,
            "cell": p.cell,
            "before": list(p.before),
            "goal": list(p.goal),
        },
        "goal": None if state.goal is None else list(state.goal),
        "insect": None if state.insect is None else list(state.insect),
        "lost": state.lost,
        "search_heading": state.search_heading,
        "iterations": state.iterations,
        "searches": state.searches,
    }


def _plain(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


MAX_Q = 1e6
"""The largest value a saved table may hold. Rewards are 0 or 1 and Γ < 1, so a learned
value stays below 1 / (1 - Γ) (6.7 at Γ = 0.85); a file holding more was not written
by a learner, and its sums would overflow (#22: 1e308 made ``values`` infinite)."""


def _table(raw: Any, shape: tuple[int, int], where: str, problems: list[str]) -> FloatArray:
    try:
        q = np.array(raw, dtype=np.float64)
    except (TypeError, ValueError):
        q = np.zeros(0)
    if q.shape != shape or not np.isfinite(q).all() or (q.size and np.abs(q).max() > MAX_Q):
        problems.append(
            f"{where} must be a {shape[0]} x {shape[1]} table of finite numbers within ±{MAX_Q:g}"
        )
        return zero_table(*shape)
    q.setflags(write=False)
    return q


def _counts(raw: Any, where: str, problems: list[str]) -> tuple[tuple[int, ...], ...]:
    ok = isinstance(raw, list) and len(raw) == len(MOTIONS)
    ok = ok and all(isinstance(r, list) and len(r) == N_CELLS for r in raw)
    ok = ok and all(type(v) is int and 0 <= v <= MAX_COUNT for r in raw for v in r)
    if not ok:
        problems.append(f"{where} must be {len(MOTIONS)} lists of {N_CELLS} counts >= 0")
        return init_hier().tries
    return tuple(tuple(r) for r in raw)


def _point(raw: Any, n: int, where: str, problems: list[str]) -> tuple[float, ...] | None:
    if raw is None:
        return None
    ok = isinstance(raw, list) and len(raw) == n
    if not ok or not all(is_finite_number(v) for v in raw):
        problems.append(f"{where} must be null or {n} finite numbers, got {show(raw)}")
        return None
    return tuple(float(v) for v in raw)


def hier_from_dict(d: Any, config: HierConfig) -> HierState:
    """The state :func:`hier_to_dict` wrote, checked against ``config``; every problem at once."""
    if not isinstance(d, dict):
        raise HierStateError(f"expected an object, got {type(d).__name__}")
    if d.get("schema") != SCHEMA:
        raise HierStateError(f"schema must be {SCHEMA!r}, got {d.get('schema')!r}")
    problems: list[str] = []
    want = hier_to_dict(init_hier(), config)
    for key in ("params", "trajectory", "closed"):
        if d.get(key) != want[key]:
            problems.append(f"{key} differ from this configuration's (it was learned under others)")
    qb = _table(d.get("q_behavior"), (N_BEHAVIOR_STATES, len(MOTIONS)), "q_behavior", problems)
    raw_qa = d.get("q_action")
    if not (isinstance(raw_qa, list) and len(raw_qa) == len(MOTIONS)):
        problems.append(f"q_action must be {len(MOTIONS)} tables")
        raw_qa = [None] * len(MOTIONS)
    qa = tuple(
        _table(q, (N_CELLS, len(SUB_ACTIONS)), f"q_action[{k}]", problems)
        for k, q in enumerate(raw_qa)
    )
    tries = _counts(d.get("tries"), "tries", problems)
    succ = _counts(d.get("successes"), "successes", problems)
    if any(s > t for rs, rt in zip(succ, tries, strict=True) for s, t in zip(rs, rt, strict=True)):
        problems.append("successes must not exceed tries")
    pending = None
    rp = d.get("pending")
    if rp is not None:
        try:
            s, m, c = rp["state"], rp["motion"], rp["cell"]
            before = _point(rp["before"], 3, "pending.before", problems)
            g = _point(rp["goal"], 2, "pending.goal", problems)
            if not all(type(v) is int for v in (s, m, c)):  # "3", 1.9 and true are no index
                raise ValueError
            if not (1 <= s <= N_BEHAVIOR_STATES and 0 <= m < len(MOTIONS) and 0 <= c < N_CELLS):
                raise ValueError
            if before is not None and g is not None:
                pending = Pending(s, m, c, (before[0], before[1], before[2]), (g[0], g[1]))
        except (KeyError, TypeError, ValueError):
            problems.append(f"pending must be null or a valid pending action, got {show(rp)}")
    goal_xy = _point(d.get("goal"), 2, "goal", problems)
    insect = _point(d.get("insect"), 3, "insect", problems)
    ints = {key: count(d, key, problems) for key in ("lost", "iterations", "searches")}
    sh: Any = d.get("search_heading")
    if not is_finite_number(sh):
        problems.append(f"search_heading must be a finite number, got {show(sh)}")
        sh = 0.0
    if problems:
        raise HierStateError("; ".join(problems))
    return HierState(
        qb, qa, tries, succ, pending,
        None if goal_xy is None else (goal_xy[0], goal_xy[1]),
        None if insect is None else (insect[0], insect[1], insect[2]),
        ints["lost"], float(sh), ints["iterations"], ints["searches"],
    )  # fmt: skip


# ----------------------------------------------------------------------------- the agent interface
# This module is a briq.agents.agent.Agent.

init = init_hier
step = hier_step
end_episode = end_hier_episode
in_progress = hier_in_progress
to_dict = hier_to_dict
from_dict = hier_from_dict
