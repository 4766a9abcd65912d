"""Robots learning together: Algorithms 4 and 5 as pure steps over chapter 5's task.

``params`` (a :class:`TeamConfig`) stay apart from what the team learned (a
:class:`Team`), as for one robot (:mod:`briq.agents.tabular`)::

    team = init_team(config)
    team, decision = team_step(config, team, observation, rng)   # per observation
    team = end_team_episode(config, team, result)                 # per episode

Every robot k keeps one Q-table per field l (the insect's area, SPEC.md §4): ``q`` is
shaped (robots, fields, states, actions). One observation, in the stages of one
robot's step (:func:`briq.agents.agent.observe`, the skeleton both share; this
module gives stages 2 and 3):

1. check it (:func:`briq.tasks.check_observation`; it must carry ``n_robots`` robots),
   perceive (area, field, sub-goal, state: :class:`briq.tasks.ch5.Ch5Task`);
2. reward each robot's previous action with its own (Δd, Δe) (eq. 5.2, 5.3, Table 5.1)
   and update its table of the field the action was chosen in (eq. 5.1; the next
   state's value is read from the same field's table, as eq. 5.1 prints it, even when
   the action moved the insect into another area); the reward is also recorded for
   the expertise measures of (k, l) (eq. 5.10–5.14);
3. unless the episode ended, choose each robot's next action ε-greedily in turn, in
   an order drawn at random each iteration (:func:`random_order`), each robot
   among the action points the robots before it left free
   (:meth:`~briq.tasks.ch5.Ch5Task.allowed_actions`: masked, never retried).

:func:`end_team_episode` is the end of Algorithm 4, whatever ended the episode (a
success, a failure, or a shim's ``aborted``, whose rewards were earned too): it
tallies the result, computes
every robot's expertise score per field from the rewards recorded (eq. 5.10–5.21) and,
with ``share`` (Experiment B), gives every robot the score-weighted mean of the
robots' tables per field (Algorithm 5, eq. 5.22–5.23); without it (Experiment A, the
control group) the scores are computed and reported but the tables stay apart.
The measures cover the episode just ended (``measures_over = "episode"``: "During
each episode, the expertise measurement part stores every robot's specific
criteria", §5.2.1) or, with ``"run"``, every reward since the team was created: the
episode's rewards as with ``"episode"``, and the earlier episodes' summed per robot and
field (:class:`~briq.agents.expertise.RewardSums`, ``Team.history``), so that a step,
an episode's end and the state file cost as much after a long run as after one
episode.
α, Γ, ε follow chapter 5's schedules by episode (eq. 5.24, 5.25; SPEC.md §2).
The module is an agent of :class:`briq.agents.agent.Agent` (``team.step`` is
:func:`team_step`, ``team.end_episode`` :func:`end_team_episode`, …).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from briq.agents.agent import BaseDecision, close, observe
from briq.agents.agent import in_progress as in_progress  # the agent interface's
from briq.agents.common import (
    LearnerError,
    Progress,
    index,
    progress_dict,
    progress_from,
    q_from,
    real,
    reals,
    refuse,
    schedule_problems,
    schedules_from,
    snapshot_from,
    unknown_keys,
)
from briq.agents.expertise import (
    ExpertiseError,
    RewardSums,
    add_rewards,
    empty_sums,
    expertise_score,
    measures_with,
    scores_of,
    share_knowledge,
)
from briq.arguments import instance
from briq.codec import is_finite_number, show
from briq.fuzzy.loading import load_rulebase
from briq.fuzzy.rulebase import RuleBase
from briq.rl.qtable import epsilon_greedy, q_update
from briq.rl.schedules import PRESETS, Schedule, Schedules
from briq.tasks.ch4 import Percept, task_changes
from briq.tasks.ch5 import Ch5Task
from briq.tasks.observation import MAX_ROBOTS, Observation, Snapshot

FloatArray = npt.NDArray[np.float64]
SCHEMA = "briq.team/2"
OLD_SCHEMAS = ("briq.team/1",)
"""Earlier schemas :func:`team_from_dict` still reads (``briq.team/1``: no ``history``)."""
MEASURES_OVER = ("episode", "run")


@dataclass(frozen=True, slots=True)
class TeamConfig:
    """A team's parameters: its task, schedules, size, and whether it shares (defaults: Exp. B)."""

    task: Ch5Task = field(default_factory=Ch5Task)
    schedules: Schedules = PRESETS["ch5"]
    n_robots: int = 2
    share: bool = True
    delta: float = 0.0
    expertise: RuleBase = field(default_factory=lambda: load_rulebase("expertise_ch5"))
    measures_over: str = "episode"

    def problems(self) -> list[str]:
        """Every reason this config cannot run (empty when it can)."""
        p = self.task.problems() + schedule_problems(self.schedules)
        n = self.n_robots
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ROBOTS:
            p.append(f"n_robots must be an integer in [1, {MAX_ROBOTS}], got {show(n)}")
        if not isinstance(self.share, bool):
            p.append(f"share must be true or false, got {show(self.share)}")
        if not (is_finite_number(self.delta) and -1.0 <= self.delta <= 1.0):
            p.append(f"delta must be a number in [-1, 1], got {show(self.delta)}")
        if self.measures_over not in MEASURES_OVER:
            p.append(
                f"measures_over must be one of {', '.join(MEASURES_OVER)}, got {self.measures_over!r}"
            )
        if not isinstance(self.expertise, RuleBase):
            p.append(f"expertise must be a rule base, got {type(self.expertise).__name__}")
        elif len(self.expertise.inputs) != 3:
            p.append(
                f"expertise rule base must take three inputs (avg, cnt, pst), got {len(self.expertise.inputs)}"
            )
        return p


@dataclass(frozen=True, slots=True)
class TeamPending:
    """The robots' actions under way: chosen at ``at`` in ``state`` of field ``field``."""

    at: Snapshot
    state: int
    field: int
    actions: tuple[int, ...]
    goal: tuple[float, float]


Rewards = tuple[tuple[tuple[float, ...], ...], ...]
"""rewards[k][l]: robot k's rewards in field l, in order."""


@dataclass(frozen=True, slots=True, eq=False)
class Team(Progress):
    """What a team has learned and counted; ``q`` is a read-only float64 array shaped
    (robots, fields, states, actions). Compare ``team_to_dict`` forms, not teams. Its
    episode counters and tallies are a :class:`~briq.agents.common.Progress`'s.

    ``rewards`` are the episode's; ``history`` sums the earlier episodes' rewards when
    the measures cover the run (``measures_over = "run"``), None when there are none.
    """

    q: FloatArray
    rewards: Rewards
    pending: TeamPending | None = None
    scores: tuple[tuple[float, ...], ...] | None = (
        None  # the last episode end's, per robot and field
    )
    shared: bool = False  # whether the last episode end shared the tables
    history: RewardSums | None = None  # the earlier episodes' rewards, summed


@dataclass(frozen=True, slots=True)
class TeamDecision(BaseDecision):
    """What one observation led to: the field, and per-robot tuples in the observation's
    robot order, beside the percept of a :class:`~briq.agents.agent.BaseDecision`."""

    field: int
    actions: tuple[int, ...] | None
    targets: tuple[tuple[float, float], ...] | None
    explored: tuple[bool, ...] | None
    order: tuple[int, ...] | None  # the robots in the order they chose
    rewards: tuple[float, ...] | None
    dd: tuple[float, ...] | None
    de: tuple[float, ...] | None


def _value(config: TeamConfig, name: str, team: Team) -> float:
    s: Schedule = getattr(config.schedules, name)
    return s.value_at(team.episode)


def _empty_rewards(config: TeamConfig) -> Rewards:
    return tuple(tuple(() for _ in config.task.fields) for _ in range(config.n_robots))


def init_team(config: TeamConfig | None = None) -> Team:
    """A fresh team: every table 0 (every action a tie), no rewards, episode 0."""
    cfg = TeamConfig() if config is None else instance("config", config, TeamConfig, LearnerError)
    refuse(cfg.problems())
    t = cfg.task
    q = np.zeros((cfg.n_robots, t.n_fields, t.n_states, t.n_actions))
    q.setflags(write=False)
    return Team(q=q, rewards=_empty_rewards(cfg), area=t.arena.start_area)


def _check(config: TeamConfig, team: Team, observation: Observation) -> None:
    n, n_fields = config.n_robots, config.task.n_fields
    if team.q.shape[:2] != (n, n_fields):
        raise LearnerError(
            f"the team's tables are for {team.q.shape[0]} robot(s) x {team.q.shape[1]} field(s), "
            f"the config has {n} x {n_fields}"
        )
    if len(observation.robots) != n:
        raise LearnerError(
            f"the team drives {n} robot(s), the observation has {len(observation.robots)}"
        )


_Learned = tuple[Rewards, tuple[float, ...], tuple[float, ...], tuple[float, ...]]
"""What learning from the robots' actions gave: the rewards recorded, and τ, Δd, Δe per robot."""


def _learn(
    config: TeamConfig, team: Team, pend: TeamPending, start: Snapshot, now: Snapshot,
    seen: Percept, terminal: bool,
) -> tuple[FloatArray, _Learned]:  # fmt: skip
    task, n, q = config.task, config.n_robots, team.q
    out = [task.reward(start, now, pend.goal, k) for k in range(n)]
    taus = tuple(o[0] for o in out)
    a, g = _value(config, "alpha", team), _value(config, "gamma", team)
    new_q = q.copy()
    for k in range(n):
        new_q[k, pend.field] = q_update(
            q[k, pend.field], pend.state, pend.actions[k], taus[k], seen.state,
            alpha=a, gamma=g, terminal=terminal,
        )  # fmt: skip
    new_q.setflags(write=False)
    rewards = tuple(
        tuple((*r, taus[k]) if f == pend.field else r for f, r in enumerate(team.rewards[k]))
        for k in range(n)
    )
    return new_q, (rewards, taus, tuple(o[1] for o in out), tuple(o[2] for o in out))


_Chosen = tuple[TeamPending, tuple[tuple[float, float], ...], tuple[bool, ...], tuple[int, ...]]
"""The robots' next actions (as pending), their targets, whether each explored, the order."""


def _choose(
    config: TeamConfig, team: Team, q: FloatArray, seen: Percept, observation: Observation,
    now: Snapshot, rng: np.random.Generator,
) -> _Chosen:  # fmt: skip
    task, n = config.task, config.n_robots
    fld = task.field_of(seen.area)
    order = random_order(n, rng)
    eps = _value(config, "epsilon", team)
    chosen: dict[int, tuple[int, bool]] = {}
    taken: tuple[int, ...] = ()
    for k in order:
        free = task.allowed_actions(seen, taken) if taken else None  # None: every point
        if free is not None and not free:
            raise LearnerError(
                f"no action point is left for robot {k} after {list(taken)}: "
                f"separation_mm {task.separation_mm!r} is too large for {n} robots"
            )
        act, exp = epsilon_greedy(q[k, fld, seen.state], eps, rng, free)
        chosen[k] = (act, exp)
        taken += (act,)
    actions = tuple(chosen[k][0] for k in range(n))
    xy = (observation.insect[0], observation.insect[1])
    targets = tuple(task.action_target(xy, a) for a in actions)
    pending = TeamPending(now, seen.state, fld, actions, seen.goal)
    return pending, targets, tuple(chosen[k][1] for k in range(n)), order


def team_step(
    config: TeamConfig, team: Team, observation: Observation, rng: np.random.Generator
) -> tuple[Team, TeamDecision]:
    """One observation → each robot's reward and update, and the robots' next actions."""
    o = observe(
        config, team, observation, rng,
        end_call="end_team_episode", learn=_learn, choose=_choose, check=_check,
    )  # fmt: skip
    rewards, taus, dds, des = (team.rewards, None, None, None) if o.learned is None else o.learned
    pending, targets, explored, order = (None, None, None, None) if o.chosen is None else o.chosen
    new = Team(  # not dataclasses.replace: this is the hot path, and replace costs 20 us
        q=o.q, rewards=rewards, pending=pending, scores=team.scores, shared=team.shared,
        history=team.history, **o.progress,
    )  # fmt: skip
    decision = TeamDecision(
        **o.decision, field=config.task.field_of(o.decision["area"]),
        actions=None if pending is None else pending.actions, targets=targets,
        explored=explored, order=order, rewards=taus, dd=dds, de=des,
    )  # fmt: skip
    return new, decision


def random_order(n: int, rng: np.random.Generator) -> tuple[int, ...]:
    """A uniformly random order of robots 0…n−1 (Fisher–Yates on ``rng.random()`` draws:
    n − 1 of them, a quarter of ``rng.permutation``'s cost for two robots)."""
    order = list(range(n))
    for i in range(n - 1, 0, -1):
        j = min(int(rng.random() * (i + 1)), i)
        order[i], order[j] = order[j], order[i]
    return tuple(order)


def team_scores(config: TeamConfig, team: Team) -> FloatArray:
    """Every robot's expertise score per field from the rewards recorded (eq. 5.10–5.21).

    Shaped (robots, fields); a (k, l) with no reward has measures 0 (Algorithm 5). The
    rewards are the episode's and, with a ``history``, the earlier ones it sums.
    """
    if team.history is None:
        return scores_of(team.rewards, config.delta, config.expertise)
    if team.history.delta != config.delta:
        raise LearnerError(
            f"the team's summed rewards were counted with delta {team.history.delta!r}, "
            f"the config has {config.delta!r}"
        )
    avg, cnt, pst = measures_with(team.history, team.rewards)
    return np.asarray(expertise_score(avg, cnt, pst, config.expertise), dtype=np.float64)


def _run_history(config: TeamConfig, team: Team) -> RewardSums:
    """The team's history with the episode's rewards added."""
    n, f = config.n_robots, config.task.n_fields
    start = empty_sums(n, f, config.delta) if team.history is None else team.history
    return add_rewards(start, team.rewards)


def end_team_episode(config: TeamConfig, team: Team, result: str) -> Team:
    """Close the episode: tally, score every robot per field, share if ``config.share``.

    Raises :class:`~briq.agents.common.LearnerError` when no episode is in progress.
    An action still pending (an aborted episode) is dropped unrewarded.
    """
    closed = close(team, result, config.task.arena.start_area)
    scores = team_scores(config, team)
    q = share_knowledge(team.q, scores) if config.share else team.q
    run = config.measures_over == "run"
    return replace(
        team,
        q=q,
        rewards=_empty_rewards(config),
        history=_run_history(config, team) if run else None,
        scores=tuple(tuple(float(v) for v in row) for row in scores),
        shared=config.share,
        **closed,
    )


# ----------------------------------------------------------------------------- persistence


def team_to_dict(team: Team, config: TeamConfig) -> dict[str, Any]:
    """A JSON-ready dict of everything the team learned and counted, and what under.

    The sharing, arena, rule bases and team size are recorded beside the learning;
    :func:`team_from_dict` checks them.
    """
    return {
        "schema": SCHEMA,
        "share": config.share,
        "arena": config.task.arena.name,
        "rulebase": config.task.rulebase.name,
        "expertise": config.expertise.name,
        "robots": config.n_robots,
        "q": team.q.tolist(),
        "rewards": [[list(r) for r in rk] for rk in team.rewards],
        "scores": None if team.scores is None else [list(r) for r in team.scores],
        "shared": team.shared,
        "history": None if team.history is None else _history_dict(team.history),
        **progress_dict(team),
    }


def _rewards_from(raw: Any, config: TeamConfig, problems: list[str]) -> Rewards:
    n, f = config.n_robots, config.task.n_fields
    try:
        if not (isinstance(raw, list) and len(raw) == n):
            raise TypeError
        out = []
        for rk in raw:
            if not (isinstance(rk, list) and len(rk) == f):
                raise TypeError
            rows = []
            for r in rk:
                if not isinstance(r, list):
                    raise TypeError
                vals = tuple(real(v) for v in r)
                if any(not -1.0 <= v <= 1.0 for v in vals):
                    raise ValueError
                rows.append(vals)
            out.append(tuple(rows))
        return tuple(out)
    except (TypeError, ValueError):
        problems.append(
            f"rewards must be {n} x {f} lists of rewards in [-1, 1] (robots x fields), got {show(raw)}"
        )
        return _empty_rewards(config)


def _history_dict(h: RewardSums) -> dict[str, Any]:
    return {
        "delta": h.delta,
        "count": [list(r) for r in h.count],
        "total": [[list(p) for p in r] for r in h.total],
        "above": [list(r) for r in h.above],
        "positive": [[list(p) for p in r] for r in h.positive],
    }


def _history_from(raw: Any, config: TeamConfig, problems: list[str]) -> RewardSums | None:
    """A saved :func:`_history_dict`: counts, sums within their bounds, δ the config's."""
    if raw is None:
        return None
    n, f = config.n_robots, config.task.n_fields

    def grid(v: Any, read: Any) -> tuple[tuple[Any, ...], ...]:
        if not (isinstance(v, list) and len(v) == n):
            raise TypeError
        rows = tuple(tuple(read(x) for x in r) if isinstance(r, list) else () for r in v)
        if any(len(r) != f for r in rows):
            raise TypeError
        return rows

    def pair(v: Any) -> tuple[float, float]:
        a, b = reals(v, 2)
        return a, b

    try:
        if not (isinstance(raw, dict) and set(raw) == set(HISTORY_KEYS)):
            raise TypeError
        h = RewardSums(
            real(raw["delta"]), grid(raw["count"], index), grid(raw["total"], pair),
            grid(raw["above"], index), grid(raw["positive"], pair),
        )  # fmt: skip
    except (TypeError, ValueError):
        problems.append(
            f"history must be null or {{{', '.join(HISTORY_KEYS)}}} with {n} x {f} counts "
            f"and (hi, lo) sums, got {show(raw)}"
        )
        return None
    for k in range(n):
        for ell in range(f):
            m, c = h.count[k][ell], h.above[k][ell]
            t, p = sum(h.total[k][ell]), sum(h.positive[k][ell])
            if not (m >= 0 and 0 <= c <= m and abs(t) <= m and abs(p) <= m):
                problems.append(
                    f"history[{k}][{ell}]: count {m}, above {c}, total {t!r}, positive {p!r} "
                    "are not the sums of rewards in [-1, 1]"
                )
                return None
    if not any(any(r) for r in h.count):
        return empty_sums(n, f, config.delta)  # no reward: δ does not matter
    if h.delta != config.delta:
        problems.append(
            f"history was counted with delta {h.delta!r}, not {config.delta!r}: its summed "
            "rewards cannot be counted again (resume with the same delta)"
        )
        return None
    return h


HISTORY_KEYS = ("delta", "count", "total", "above", "positive")


def _scores_from(
    raw: Any, config: TeamConfig, problems: list[str]
) -> tuple[tuple[float, ...], ...] | None:
    if raw is None:
        return None
    n, f = config.n_robots, config.task.n_fields
    try:
        if not (isinstance(raw, list) and len(raw) == n):
            raise TypeError
        out = tuple(reals(r, f) for r in raw)
        if any(v < 0 for r in out for v in r):
            raise ValueError
        return out
    except (TypeError, ValueError):
        problems.append(f"scores must be null or {n} x {f} numbers >= 0, got {show(raw)}")
        return None


def _pending_from(p: Any, config: TeamConfig, problems: list[str]) -> TeamPending | None:
    if p is None:
        return None
    task, n = config.task, config.n_robots
    try:
        snap, goal = snapshot_from(p["at"]), reals(p["goal"], 2)
        acts = p["actions"]
        if not isinstance(acts, list):
            raise TypeError
        pending = TeamPending(
            snap, index(p["state"]), index(p["field"]), tuple(index(a) for a in acts),
            (goal[0], goal[1]),
        )  # fmt: skip
    except (KeyError, TypeError, ValueError, IndexError, AttributeError):
        problems.append(
            "pending must be null or {at: {t, insect, robot, others}, state, field, actions, goal} "
            f"of numbers (integer state, field and actions), got {show(p)}"
        )
        return None
    if not (
        0 <= pending.state < task.n_states
        and 0 <= pending.field < task.n_fields
        and len(pending.actions) == n
        and len(pending.at.others) == n - 1
        and all(0 <= a < task.n_actions for a in pending.actions)
    ):
        problems.append(
            f"pending: state {pending.state}, field {pending.field}, actions {list(pending.actions)} "
            f"or its {1 + len(pending.at.others)} robot(s) do not fit the task"
        )
    return pending


def team_from_dict(d: Any, config: TeamConfig) -> Team:
    """Rebuild a team saved by :func:`team_to_dict`; every problem is named.

    The state must have this schema (or ``briq.team/1``, whose reward lists become the
    summary with ``measures_over = "run"``) and have been written for the same sharing,
    arena, team size and rule bases as ``config``; the tables must have the task's
    shape and be finite.
    """
    instance("config", config, TeamConfig, LearnerError)
    if not isinstance(d, dict):
        raise LearnerError(f"team state must be an object, got {type(d).__name__}")
    schema = d.get("schema")
    if schema != SCHEMA and schema not in OLD_SCHEMAS:
        raise LearnerError(f"schema must be {SCHEMA!r}, got {show(schema)}")
    task = config.task
    problems: list[str] = []
    for key, want in (
        ("share", config.share),
        ("arena", task.arena.name),
        ("robots", config.n_robots),
        ("rulebase", task.rulebase.name),
        ("expertise", config.expertise.name),
    ):
        if d.get(key) != want or type(d.get(key)) is not type(want):
            problems.append(f"state was written for {key} {show(d.get(key))}, not {show(want)}")
    refuse(problems)
    shape = (config.n_robots, task.n_fields, task.n_states, task.n_actions)
    q = q_from(d.get("q"), shape, problems)
    rewards = _rewards_from(d.get("rewards"), config, problems)
    scores = _scores_from(d.get("scores"), config, problems)
    shared = d.get("shared")
    if not isinstance(shared, bool):
        problems.append(f"shared must be true or false, got {show(shared)}")
        shared = False
    if schema == SCHEMA:
        history = _history_from(d.get("history"), config, problems)
    else:
        rewards, history = _migrated(config, rewards)
    progress = progress_from(d, task.arena, problems)
    pending = _pending_from(d.get("pending"), config, problems)
    refuse(problems)
    return Team(
        q=q, rewards=rewards, pending=pending, scores=scores, shared=shared, history=history,
        **progress,
    )  # fmt: skip


def _migrated(config: TeamConfig, rewards: Rewards) -> tuple[Rewards, RewardSums | None]:
    """A ``briq.team/1``'s rewards (every one since the start, with ``"run"``) as /2 keeps them.

    With ``measures_over = "run"`` they become the summary (the measures are the same, to
    about 1e-15); with ``"episode"`` they are the episode's, as they were.
    """
    if config.measures_over != "run":
        return rewards, None
    try:
        sums = add_rewards(empty_sums(config.n_robots, config.task.n_fields, config.delta), rewards)
    except ExpertiseError:  # pragma: no cover - _rewards_from has checked them
        return rewards, None
    return _empty_rewards(config), sums


team_episode_in_progress = in_progress
"""Whether an observation has started an episode that :func:`end_team_episode` has not closed."""

# ----------------------------------------------------------------------------- config files

TEAM_KEYS = ("alpha", "gamma", "epsilon", "max_iterations", "max_seconds", "delta", "measures_over")


def team_config_from_dict(d: Any, base: TeamConfig) -> TeamConfig:
    """``base`` with a config file's keys applied (every problem reported at once).

    Keys: ``alpha``, ``gamma``, ``epsilon`` (a number or ``{start, delta, floor}``, as
    for one robot), ``max_iterations``, ``max_seconds``, ``delta`` (δ of eq. 5.11,
    5.13) and ``measures_over`` (``"episode"`` or ``"run"``).
    """
    instance("base", base, TeamConfig, LearnerError)
    problems = unknown_keys(d, TEAM_KEYS, " for a team")
    schedules = schedules_from(d, base.schedules, problems)
    budget = {k: d[k] for k in ("max_iterations", "max_seconds") if k in d}
    task = replace(base.task, **task_changes(budget, problems))
    changes: dict[str, Any] = {}
    if "delta" in d:
        if is_finite_number(d["delta"]):
            changes["delta"] = float(d["delta"])
        else:
            problems.append(f"delta: expected a finite number, got {show(d['delta'])}")
    if "measures_over" in d:
        changes["measures_over"] = d["measures_over"]
    cfg = replace(
        base,
        task=task,
        schedules=schedules,
        **changes,
    )
    refuse(problems + cfg.problems())
    return cfg


# ----------------------------------------------------------------------------- the agent interface
# With in_progress, this module is a briq.agents.agent.Agent.

init = init_team
step = team_step
end_episode = end_team_episode
to_dict = team_to_dict
from_dict = team_from_dict
