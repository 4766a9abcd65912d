"""Chapter 6's task: the behaviour level, the action level and its inner search, the lost insect.

Thesis §6.3, Fig. 6.3 (SPEC.md §5). Every number the thesis does not print lives in
``briq/data/ch6.toml``, marked as briq's reading, and is a field of :class:`Ch6Params`.

- **Behaviour level**: 8 states (:func:`behavior_state`) from 7 angular sections of
  (goal direction − insect heading), the central section split by the distance to
  the goal: state 1 = central and near (the goal state), 2 = central and far,
  3–5 = goal to the left (counter-clockwise) by growing angle, 6–8 = to the right.
  Its actions are the five motions (:data:`MOTIONS`).
- **Action level**: per motion, 21 cells = 7 angular sections of (robot direction −
  insect heading) × 3 distance ranges (:func:`action_cell`, :func:`cell_centre`,
  cell = 3 · section + range). :func:`inner_search` is the inner process: a virtual
  walk over the cells with 9 sub-actions (8 compass moves, "choose this cell") and
  at most ``sub_steps`` sub-steps, Q-learning on the way (eq. 2.5).
- **Lost insect**: :func:`search_command`, a pure schedule of headings and camera
  elevations.

Both levels learn with :func:`briq.rl.q_update` and choose with
:func:`briq.rl.epsilon_greedy` (α = 0.9, Γ = 0.85, thesis §6.4).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from itertools import pairwise
from typing import Any, NamedTuple

import numpy as np

from briq.arguments import instance, point, real
from briq.data import Kind, load
from briq.rl.qtable import FloatArray, epsilon_greedy, q_update

MOTIONS = ("turn left", "turn left & go", "go ahead", "turn right & go", "turn right")
TURN_LEFT, LEFT_GO, GO_AHEAD, RIGHT_GO, TURN_RIGHT = range(5)
N_BEHAVIOR_STATES = 8
GOAL_STATE = 1
N_SECTIONS = 7
N_RANGES = 3
N_CELLS = N_SECTIONS * N_RANGES
# Sub-actions of the inner walk: (Δsection, Δrange); "left" is counter-clockwise, "up" farther.
MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (-1, 1), (1, -1), (-1, -1))
SUB_ACTIONS = ("up", "down", "left", "right", "up-left", "up-right", "down-left", "down-right",
               "choose")  # fmt: skip
CHOOSE = 8


class Ch6Error(ValueError):
    """Chapter 6 parameters or inputs that cannot be used; says which and why."""


@dataclass(frozen=True, slots=True)
class Ch6Params:
    """Chapter 6's numbers (``briq/data/ch6.toml`` gives each one's source)."""

    r1_mm: float = 20.0
    l_mm: float = 30.0
    h1_mm: float = 60.0
    m_mm: float = 120.0
    near_mm: float = 50.0
    regoal_mm: float = 240.0
    section_edges_deg: tuple[float, float, float] = (15.0, 45.0, 90.0)
    go_mm: float = 20.0
    ahead_deg: float = 20.0
    side_deg: float = 100.0
    turn_deg: float = 20.0
    ranges_mm: tuple[float, float, float, float] = (70.0, 110.0, 150.0, 190.0)
    sub_steps: int = 12
    alpha: float = 0.9
    gamma: float = 0.85
    epsilon_behavior: float = 0.1
    epsilon_action: float = 0.2
    turn_step_deg: float = 45.0
    elevation_start_deg: float = 20.0
    elevation_step_deg: float = 15.0
    elevation_max_deg: float = 65.0

    def problems(self) -> list[str]:
        """Every problem of these parameters (empty when they can be used)."""
        p: list[str] = []
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            if f.name == "sub_steps":
                if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                    p.append(f"sub_steps must be a positive integer, got {v!r}")
            elif not all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
                for x in vals
            ):
                p.append(f"{f.name} must be finite numbers, got {v!r}")
        if p:
            return p
        for name in ("l_mm", "h1_mm", "m_mm", "near_mm", "go_mm", "turn_step_deg"):
            if not getattr(self, name) > 0.0:
                p.append(f"{name} must be > 0, got {getattr(self, name)!r}")
        if self.r1_mm < 0.0 or self.elevation_step_deg < 0.0:
            p.append("r1_mm and elevation_step_deg must be >= 0")
        if self.regoal_mm < self.m_mm:
            p.append(f"regoal_mm must be >= m_mm ({self.m_mm!r}), got {self.regoal_mm!r}")
        for name, seq, hi in (
            ("section_edges_deg", self.section_edges_deg, 180.0),
            ("ranges_mm", self.ranges_mm, math.inf),
        ):
            if not (seq[0] > 0.0 and all(a < b for a, b in pairwise(seq))):
                p.append(f"{name} must be positive and strictly increasing, got {list(seq)}")
            elif not seq[-1] < hi:
                p.append(f"{name} must stay below {hi!r}, got {list(seq)}")
        if not 0.0 < self.ahead_deg < self.side_deg <= 180.0:
            p.append(
                f"need 0 < ahead_deg < side_deg <= 180, got {self.ahead_deg!r}, {self.side_deg!r}"
            )
        if not 0.0 < self.turn_deg <= 180.0:
            p.append(f"turn_deg must be in (0, 180], got {self.turn_deg!r}")
        for name in ("alpha", "gamma", "epsilon_behavior", "epsilon_action"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                p.append(f"{name} must be in [0, 1], got {getattr(self, name)!r}")
        if not 0.0 < self.elevation_start_deg <= self.elevation_max_deg < 90.0:
            p.append(
                "need 0 < elevation_start_deg <= elevation_max_deg < 90, got "
                f"{self.elevation_start_deg!r}, {self.elevation_max_deg!r}"
            )
        return p


_GROUPS = ("camera", "goal", "behavior", "motion", "action", "learning", "search")
_SUFFIXLESS = {"sub_steps", "alpha", "gamma", "epsilon_behavior", "epsilon_action",
               "section_edges_deg", "ranges_mm"}  # fmt: skip


def ch6_params_from_dict(d: Mapping[str, Any], base: Ch6Params | None = None) -> Ch6Params:
    """Override ``base`` with ``ch6.toml``'s tables (or a flat mapping of field names).

    Unknown keys, ill-typed values and out-of-range values are refused, every problem
    at once, each naming its field and value.
    """
    base = Ch6Params() if base is None else base
    if not isinstance(d, Mapping):
        raise Ch6Error(f"chapter 6 parameters: expected a table, got {type(d).__name__}")
    flat: dict[str, Any] = {}
    problems: list[str] = []
    for k, v in d.items():
        if k in _GROUPS:
            if not isinstance(v, Mapping):
                problems.append(f"{k}: expected a table, got {v!r}")
            else:
                flat.update(v)
        else:
            flat[k] = v
    known = {f.name: f for f in fields(Ch6Params)}
    kw: dict[str, Any] = {}
    for k, v in flat.items():
        if k not in known:
            problems.append(f"{k}: unknown parameter (known: {', '.join(sorted(known))})")
            continue
        old = getattr(base, k)
        if isinstance(old, tuple):
            if not (
                isinstance(v, list | tuple)
                and len(v) == len(old)
                and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
            ):
                problems.append(f"{k}: expected {len(old)} numbers, got {v!r}")
            else:
                kw[k] = tuple(float(x) for x in v)
        elif isinstance(old, int):
            if isinstance(v, bool) or not isinstance(v, int):
                problems.append(f"{k}: expected an integer, got {v!r}")
            else:
                kw[k] = v
        elif isinstance(v, bool) or not isinstance(v, int | float):
            problems.append(f"{k}: expected a number, got {v!r}")
        else:
            kw[k] = float(v)
    if problems:
        raise Ch6Error("; ".join(problems))
    out = Ch6Params(**{f: kw.get(f, getattr(base, f)) for f in known})
    problems = out.problems()
    if problems:
        raise Ch6Error("; ".join(problems))
    return out


def _ch6_params_from_data(d: Any, source: str) -> Ch6Params:
    try:
        return ch6_params_from_dict(d)
    except Ch6Error as exc:
        raise Ch6Error(f"{source}: {exc}") from None


def _ch6_error(source: str, problem: str) -> Ch6Error:
    return Ch6Error(f"{source}: {problem}")


CH6_PARAMS: Kind[Ch6Params] = Kind(
    "chapter 6 parameter set", "briq.data", ("ch6",), (".toml", ".json"),
    _ch6_params_from_data, _ch6_error,
)  # fmt: skip
"""Chapter 6's parameters as shipped-or-file data (:func:`briq.data.load`); a file gives
every field it names over :class:`Ch6Params`' defaults."""


def load_ch6_params() -> Ch6Params:
    """The shipped ``briq/data/ch6.toml`` (briq's reading of chapter 6's unprinted numbers)."""
    return load(CH6_PARAMS, "ch6")


def _rel(angle_deg: float) -> float:
    """An angle difference in (−180, 180]."""
    if not math.isfinite(angle_deg):
        raise Ch6Error(f"angle must be finite, got {angle_deg!r}")
    a = (angle_deg + 180.0) % 360.0 - 180.0
    return 180.0 if a == -180.0 else a


# ----------------------------------------------------------------------------- behaviour level


def behavior_state(
    insect_heading_deg: float, goal_dir_deg: float, goal_dist: float, params: Ch6Params
) -> int:
    """The behaviour state 1…8 (Fig. 6.3-(c)); 1 is the goal state (module docstring).

    δ = goal direction − heading in (−180°, 180°]; with edges e1 < e2 < e3, the central
    section is |δ| ≤ e1 (state 1 if ``goal_dist < near_mm``, else 2), then
    (e1, e2], (e2, e3], (e3, 180°] to the left (states 3, 4, 5) and the same to the
    right (6, 7, 8); δ = 180° is state 5.

    >>> p = Ch6Params()
    >>> behavior_state(0.0, 10.0, 30.0, p), behavior_state(0.0, 10.0, 80.0, p), behavior_state(0.0, 300.0, 9.0, p)
    (1, 2, 7)
    """
    real("insect_heading_deg", insect_heading_deg, Ch6Error)
    real("goal_dir_deg", goal_dir_deg, Ch6Error)
    real("goal_dist", goal_dist, Ch6Error, finite=False)
    instance("params", params, Ch6Params, Ch6Error)
    if not (math.isfinite(goal_dist) and goal_dist >= 0.0):
        raise Ch6Error(f"goal_dist must be a finite distance >= 0, got {goal_dist!r}")
    d = _rel(goal_dir_deg - insect_heading_deg)
    e1, e2, e3 = params.section_edges_deg
    a = abs(d)
    if a <= e1:
        return GOAL_STATE if goal_dist < params.near_mm else 2
    k = 0 if a <= e2 else 1 if a <= e3 else 2
    return (3 if d > 0.0 else 6) + k


def is_behavior_goal(state: int) -> bool:
    """The behaviour level's goal condition: near the goal and heading at it (state 1)."""
    return state == GOAL_STATE


def classify_motion(
    before: tuple[float, float, float], after: tuple[float, float, float], params: Ch6Params
) -> int | None:
    """Which of the five :data:`MOTIONS` the insect did between two poses (x, y, heading), or None.

    Displaced by at least ``go_mm``: the displacement's direction relative to the old
    heading decides (within ±``ahead_deg``: go ahead; up to ``side_deg`` left or right:
    turn & go; farther back: none). Otherwise a turn of at least ``turn_deg`` is a
    turn left (counter-clockwise) or right; less is none (Fig. 6.3-(a)'s shaded areas).

    >>> p = Ch6Params()
    >>> classify_motion((0, 0, 0), (50, 2, 0), p), classify_motion((0, 0, 0), (0, 0, 40), p)
    (2, 0)
    """
    point("before", before, Ch6Error, 3)
    point("after", after, Ch6Error, 3)
    instance("params", params, Ch6Params, Ch6Error)
    (x0, y0, h0), (x1, y1, h1) = before, after
    dx, dy = x1 - x0, y1 - y0
    if math.hypot(dx, dy) >= params.go_mm:
        rel = _rel(math.degrees(math.atan2(dy, dx)) - h0)
        if abs(rel) <= params.ahead_deg:
            return GO_AHEAD
        if abs(rel) <= params.side_deg:
            return LEFT_GO if rel > 0.0 else RIGHT_GO
        return None
    turn = _rel(h1 - h0)
    if turn >= params.turn_deg:
        return TURN_LEFT
    if turn <= -params.turn_deg:
        return TURN_RIGHT
    return None


# ----------------------------------------------------------------------------- action level


def _section_width() -> float:
    return 360.0 / N_SECTIONS


def action_cell(
    insect_pose: tuple[float, float, float], robot_xy: tuple[float, float], params: Ch6Params
) -> int | None:
    """The cell 0…20 the robot is in around the insect (Fig. 6.3-(d)), None outside the ranges.

    Section k (0…6) is centred at k · 360°/7 counter-clockwise from the insect's
    heading; the range index j (0…2) is the interval [edge_j, edge_j+1) of
    ``ranges_mm`` holding the distance (the last one closed). Cell = 3 k + j.
    """
    point("insect_pose", insect_pose, Ch6Error, 3)
    point("robot_xy", robot_xy, Ch6Error)
    instance("params", params, Ch6Params, Ch6Error)
    x, y, h = insect_pose
    dx, dy = robot_xy[0] - x, robot_xy[1] - y
    dist = math.hypot(dx, dy)
    if not math.isfinite(dist) or not math.isfinite(h):
        raise Ch6Error(f"poses must be finite, got insect {insect_pose!r}, robot {robot_xy!r}")
    edges = params.ranges_mm
    if not edges[0] <= dist <= edges[-1]:
        return None
    j = 0 if dist < edges[1] else 1 if dist < edges[2] else 2
    rel = (math.degrees(math.atan2(dy, dx)) - h) % 360.0
    w = _section_width()
    k = int(((rel + w / 2.0) % 360.0) // w) % N_SECTIONS
    return N_RANGES * k + j


def cell_centre(cell: int, params: Ch6Params) -> tuple[float, float]:
    """(angle from the heading in degrees, distance in mm) of a cell's centre: its action position."""
    if not (
        isinstance(cell, int | np.integer) and not isinstance(cell, bool) and 0 <= cell < N_CELLS
    ):
        raise Ch6Error(f"cell must be an integer in [0, {N_CELLS}), got {cell!r}")
    instance("params", params, Ch6Params, Ch6Error)
    k, j = divmod(int(cell), N_RANGES)
    e = params.ranges_mm
    return k * _section_width(), 0.5 * (e[j] + e[j + 1])


def action_position(
    insect_pose: tuple[float, float, float], cell: int, params: Ch6Params
) -> tuple[float, float]:
    """The floor point (mm) of a cell's centre around the insect."""
    ang, dist = cell_centre(cell, params)
    a = math.radians(insect_pose[2] + ang)
    return insect_pose[0] + dist * math.cos(a), insect_pose[1] + dist * math.sin(a)


def move(cell: int, sub_action: int) -> int:
    """The cell after one compass sub-action: sections wrap round, ranges stop at the ends."""
    k, j = divmod(cell, N_RANGES)
    dk, dj = MOVES[sub_action]
    j2 = j + dj
    if not 0 <= j2 < N_RANGES:
        j2 = j
    return N_RANGES * ((k + dk) % N_SECTIONS) + j2


def goal_rates(tries: Any, successes: Any) -> dict[int, float]:
    """{cell: success rate} of one motion's goal cells: those where spraying ever produced it."""
    t = np.asarray(tries).tolist()
    s = np.asarray(successes).tolist()
    return {c: s[c] / t[c] for c in range(len(t)) if s[c] > 0}


class InnerSearch(NamedTuple):
    """What the inner process found: the updated table, the cell, the way it walked."""

    q: FloatArray
    cell: int
    walk: tuple[int, ...]  # the cells visited, start first
    chose: bool  # the walk ended with "choose" (else the sub-steps ran out)


def inner_search(
    q_action: FloatArray,
    goals: Mapping[int, float],
    start_cell: int,
    rng: np.random.Generator,
    params: Ch6Params,
) -> InnerSearch:
    """The inner process of one motion's action level (thesis §6.3): a virtual walk, Q-learning on the way.

    From ``start_cell`` the walk takes at most ``sub_steps`` ε-greedy sub-actions
    (``epsilon_action``) on ``q_action`` (21 cells × 9 sub-actions). A compass move
    earns 0; "choose" ends the walk and earns 1 in a goal cell, 0 elsewhere; each is
    a :func:`briq.rl.q_update` with α, Γ of ``params``. ``goals`` maps goal cells to
    their success rates: if the walk met one or more, the result is the one with the
    highest rate (the first met on a tie), else the cell the walk ended in.
    """
    if q_action.shape != (N_CELLS, len(SUB_ACTIONS)):
        raise Ch6Error(f"q_action must be {N_CELLS} x {len(SUB_ACTIONS)}, got {q_action.shape}")
    cell_centre(start_cell, params)  # checks it
    cell = int(start_cell)
    walk = [cell]
    chose = False
    q = q_action
    for _ in range(params.sub_steps):
        a, _ = epsilon_greedy(q[cell], params.epsilon_action, rng)
        if a == CHOOSE:
            r = 1.0 if cell in goals else 0.0
            q = q_update(q, cell, a, r, cell, alpha=params.alpha, gamma=params.gamma, terminal=True)
            chose = True
            break
        nxt = move(cell, a)
        q = q_update(q, cell, a, 0.0, nxt, alpha=params.alpha, gamma=params.gamma)
        cell = nxt
        walk.append(cell)
    met = [c for c in dict.fromkeys(walk) if c in goals]
    if met:
        cell = max(met, key=lambda c: goals[c])  # max keeps the first of equals
    return InnerSearch(q, cell, tuple(walk), chose)


# ----------------------------------------------------------------------------- lost insect


class SearchCommand(NamedTuple):
    """Turn the robot to ``heading_deg`` and tilt the camera to ``elevation_deg`` (azimuth 0)."""

    heading_deg: float
    elevation_deg: float


def search_command(k: int, start_heading_deg: float, params: Ch6Params) -> SearchCommand:
    """The k-th (0-based) command of the lost-insect search (thesis §6.3).

    A full turn in steps of ``turn_step_deg`` at one elevation, then the elevation
    raised by ``elevation_step_deg`` (up to ``elevation_max_deg``), then all over again.

    >>> [tuple(search_command(k, 90.0, Ch6Params())) for k in (0, 1, 8)]
    [(90.0, 20.0), (135.0, 20.0), (90.0, 35.0)]
    """
    if isinstance(k, bool) or not isinstance(k, int) or k < 0:
        raise Ch6Error(f"k must be an integer >= 0, got {k!r}")
    real("start_heading_deg", start_heading_deg, Ch6Error)
    instance("params", params, Ch6Params, Ch6Error)
    per_turn, n_elev = _search_grid(params)
    turn, level = k % per_turn, (k // per_turn) % n_elev
    return SearchCommand(
        (math.fmod(start_heading_deg, 360.0) + turn * params.turn_step_deg) % 360.0,  # exact turns
        params.elevation_start_deg + level * params.elevation_step_deg,
    )


def _search_grid(params: Ch6Params) -> tuple[int, int]:
    """(headings per turn, elevations) of the search schedule."""
    per_turn = max(1, math.ceil(360.0 / params.turn_step_deg - 1e-9))
    n_elev = 1
    if params.elevation_step_deg > 0.0:
        span = params.elevation_max_deg - params.elevation_start_deg
        n_elev += int(span / params.elevation_step_deg + 1e-9)
    return per_turn, n_elev


def search_cycle(params: Ch6Params) -> int:
    """How many commands one full search (every heading at every elevation) takes."""
    per_turn, n_elev = _search_grid(params)
    return per_turn * n_elev


# ----------------------------------------------------------------------------- observations and decisions

Pose3 = tuple[float, float, float]


class Sighting(NamedTuple):
    """What the camera reports when it sees the insect."""

    azimuth_deg: float
    elevation_deg: float
    contour: tuple[tuple[float, float], ...] | None = None


class Ch6Observation(NamedTuple):
    """One observation of chapter 6: time, the robot's pose, the sighting or None."""

    t: float
    robot: Pose3
    sighting: Sighting | None


class Ch6ObservationMsg(NamedTuple):
    """An observation of mode ch6 as a protocol message: the robot's id and the message's."""

    observation: Ch6Observation
    robot_ids: tuple[Any, ...]
    id: Any = None


class Act(NamedTuple):
    """Go to ``target`` and spray: the chosen motion and cell, and what they were chosen from."""

    target: tuple[float, float]
    motion: int
    cell: int
    state: int
    goal: tuple[float, float]
    insect: Pose3
    walk: tuple[int, ...]


class Search(NamedTuple):
    """The insect is not seen: turn and tilt the camera (the ``k``-th search command)."""

    command: SearchCommand
    k: int
