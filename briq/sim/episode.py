"""One loop for every agent: episodes of the closed loop on the simulator.

:func:`run_episode` plays a *stage* (:class:`Stage`: chapters 4 and 5's arena,
:class:`ArenaStage`; chapter 6's camera and track, :class:`briq.sim.ch6.CameraStage`)
to an *agent*: any object with ``respond(state, message) -> (state, reply)`` that
answers the protocol's messages (:mod:`briq.protocol`) with its replies as dicts. The same
loop serves the learning controller in process
(:class:`briq.protocol.Controller`), the scripted policies
(:class:`briq.sim.policies.PolicyAgent`) and any controller command over a pipe
(``briq sim``, whose agent encodes the messages as JSON lines).

Per iteration the loop sends an observation (with ``spray_start``) and drives the
robot to the reply's target. It ends the episode itself, with an ``episode_end``
message, for what only it can see: a collision or the 25-minute limit (failures),
or a goal or restricted cell that the agent did not end the episode for.

With ``params.n_robots`` > 1 (chapter 5) the observations carry every robot (ids
``epuck1``, ``epuck2``, …, :func:`robot_ids`) and the agent's ``actions`` reply must
hold one action per robot, matched by its ``robot`` id; the robots spray together
(:func:`briq.sim.world.run_actions`).

The loop's pieces are functions of their own, so that :mod:`briq.envs` steps the
same episode one action at a time: :func:`begin_episode` (the day's insect at its
start), :func:`advance` (one iteration), :func:`close_episode` (the record and the
pool for the next episode) and :func:`next_start` (the clock after the rest).

The insect pool follows Tables 4.2–4.4: ``n_insects`` individuals, each with its
own reactivity, used in blocks of ``episodes_per_day`` episodes that form one
"day" with its own reactivity factor; habituation carries over within a day
(recovering during ``rest_between_s`` between episodes) and is gone the next day.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any, Protocol, TypeVar

import numpy as np

from briq.codec import show
from briq.geometry.arena import Arena
from briq.protocol.messages import EpisodeEnd, ObservationMsg
from briq.sim.model import SimParams, day_factor, draw_reactivity
from briq.sim.world import Pose, World, cell_stop, pose, run_actions, start_world
from briq.tasks.observation import Observation, Snapshot

ROBOT_ID = "epuck1"
"""The first robot's id; robot k (1-based) is ``f"epuck{k}"`` (:func:`robot_ids`)."""
S = TypeVar("S")


class LoopError(Exception):
    """The agent answered something the loop cannot use; says what."""


class Agent(Protocol[S]):
    """Answers protocol messages; ``state`` is whatever the agent carries between them."""

    def respond(self, state: S, message: Any) -> tuple[S, dict[str, Any]]: ...


class Run(Protocol):
    """What the loop reads of a stage's episode under way (:class:`EpisodeRun` is chapter
    4 and 5's): the episode, its insect, the world, the clock's start, the insect's path
    over the last action, the actions taken, and why the last one stopped early."""

    @property
    def episode(self) -> int: ...
    @property
    def insect_no(self) -> int: ...
    @property
    def reactivity(self) -> float: ...
    @property
    def campaign(self) -> Campaign: ...
    @property
    def world(self) -> World: ...
    @property
    def t0(self) -> float: ...
    @property
    def path(self) -> tuple[tuple[float, float], ...]: ...
    @property
    def iterations(self) -> int: ...
    @property
    def stop(self) -> str | None: ...


R = TypeVar("R", bound=Run)


class Stage(Protocol[R]):
    """A world the loop plays an agent on (#22): the insect pool's parameters, an
    episode's start, the observation the agent gets, what its reply does.

    :class:`ArenaStage` is chapters 4 and 5's (the arena, the insect, the robots);
    :class:`briq.sim.ch6.CameraStage` chapter 6's (a track, the robot's own camera). A
    stage draws from the simulator's generator in the order the loop calls it, so the
    same seed plays the same world whatever the agent does with its own.
    """

    @property
    def params(self) -> SimParams: ...

    @property
    def arena(self) -> Arena:
        """The platform as the insect model's arena (its walls)."""
        ...

    @property
    def ends_at_once(self) -> tuple[str, ...]:
        """The stops that end the episode before the agent sees another observation."""
        ...

    def begin(self, campaign: Campaign, episode: int, t0: float, rng: np.random.Generator) -> R:
        """Episode ``episode`` (0-based) of the pool at time ``t0``: the day's insect at its start."""
        ...

    def observe(self, run: R, rng: np.random.Generator) -> tuple[R, Any]:
        """The agent's observation now (a protocol message), and the run after taking it."""
        ...

    def step_record(self, run: R, reply: dict[str, Any]) -> dict[str, Any]:
        """The ``step`` record of the observation just taken and its reply."""
        ...

    def acts(self, reply: dict[str, Any]) -> bool:
        """Whether ``reply`` is one the stage carries out (else the loop ends the episode)."""
        ...

    def header(self) -> dict[str, Any]:
        """What a run's log says of the stage in its first line, beside the run's own
        fields (what a plot of the log needs; often nothing)."""
        ...

    def act(self, run: R, reply: dict[str, Any], rng: np.random.Generator) -> R:
        """Carry out the agent's reply (LoopError if it cannot be); ``stop`` says why it ended early."""
        ...

    def judge(self, run: R, result: str, reason: str) -> str | None:
        """Why the simulator cannot take an agent's end of the episode now (``result``
        for ``reason``), or None when it agrees: the simulator keeps the score (#25), so
        a success it does not see, or an end only it gives, is the agent's error."""
        ...


Record = Callable[[dict[str, Any]], None]


@dataclass(frozen=True, slots=True)
class Campaign:
    """The insect pool over a run of episodes (module docstring)."""

    reactivity: tuple[float, ...]
    day: int = -1
    day_factor: float = 1.0
    habituation: float = 0.0  # of the day's insect


@dataclass(frozen=True, slots=True)
class EpisodeRecord:
    """How one episode went: a plain record for tables, plots and pandas."""

    episode: int
    result: str  # "success" or "failure" (or what the agent ended it with)
    reason: str  # "goal", "restricted", "collision", "time-out", or the agent's
    iterations: int
    lap_s: float
    insect: int
    t_end: float
    reactivity: float  # the insect's reactivity that episode (its own factor x the day's)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def start_campaign(params: SimParams, rng: np.random.Generator) -> Campaign:
    """A new insect pool: each individual's reactivity drawn once."""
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
        campaign = replace(campaign, day=day, day_factor=day_factor(rng, params), habituation=0.0)
    k = insect_of(episode, params)
    return campaign, k, campaign.reactivity[k] * campaign.day_factor


def leave_episode(campaign: Campaign, habituation: float, params: SimParams) -> Campaign:
    """Carry the insect's habituation, rested for ``rest_between_s``, to the day's next episode."""
    recovered = habituation * math.exp(-params.rest_between_s / params.insect.recovery_s)
    return replace(campaign, habituation=recovered)


def sim_rng(seed: int, first_episode: int) -> np.random.Generator:
    """The simulator's generator: its own stream of ``seed``, distinct from the learner's.

    A run continued from a saved state (``first_episode > 0``) gets a fresh stream,
    so continuing does not replay the worlds already seen.
    """
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1, first_episode)))


def robot_ids(n: int) -> tuple[str, ...]:
    """The ids of ``n`` robots in the protocol's messages: ``epuck1``, ``epuck2``, …

    >>> robot_ids(2)
    ('epuck1', 'epuck2')
    """
    return tuple(f"epuck{k}" for k in range(1, n + 1))


def observation_message(p: Pose, spray: Pose | None) -> ObservationMsg:
    """The protocol's observation for a camera pose (and the spray's start, t_s): every robot."""
    start = (
        None
        if spray is None
        else Snapshot(spray.t, spray.insect, spray.robot[:2], tuple(o[:2] for o in spray.others))
    )
    if not p.others:
        obs = Observation(p.t, p.insect, p.robot[:2], start, p.robot[2])
        return ObservationMsg(obs, (ROBOT_ID,))
    others = tuple(o[:2] for o in p.others)
    headings = tuple(o[2] for o in p.others)
    obs = Observation(p.t, p.insect, p.robot[:2], start, p.robot[2], others, headings)
    return ObservationMsg(obs, robot_ids(1 + len(p.others)))


def _checked(reply: Any) -> dict[str, Any]:
    if not isinstance(reply, dict):
        raise LoopError(f"controller replied with {type(reply).__name__}, not an object")
    if reply.get("type") == "error":
        raise LoopError(f"controller refused a simulator line: {reply.get('error')}")
    return reply


def _action(action: Any) -> tuple[tuple[float, float], bool]:
    x, y = float(action["target"]["x"]), float(action["target"]["y"])
    return (x, y), bool(action.get("spray", True))


def _targets(
    reply: dict[str, Any], ids: Sequence[str]
) -> tuple[tuple[tuple[float, float], ...], tuple[bool, ...]]:
    """Each robot's (target, spray) from an ``actions`` reply, in the order of ``ids``:
    exactly one action per robot the simulator has, one robot or several (#25: an
    action for a robot it does not have is the controller's error, in every chapter)."""
    actions = reply.get("actions")
    if not isinstance(actions, list):
        raise LoopError(f"controller's actions reply has no actions list, got {show(actions)}")
    by_id: dict[str, tuple[tuple[float, float], bool]] = {}
    for i, action in enumerate(actions):
        rid = action.get("robot") if isinstance(action, dict) else None
        if not isinstance(rid, str) or rid not in ids:
            raise LoopError(
                f"controller's actions[{i}] is for robot {show(rid)}, not one of {', '.join(ids)}"
            )
        if rid in by_id:
            raise LoopError(f"controller's actions reply has two actions for robot {rid!r}")
        try:
            by_id[rid] = _action(action)
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise LoopError(
                f"controller's action for robot {rid!r} has no usable target ({exc!r})"
            ) from None
    missing = [r for r in ids if r not in by_id]
    if missing:
        raise LoopError(f"controller's actions reply has no action for robot {', '.join(missing)}")
    return tuple(by_id[r][0] for r in ids), tuple(by_id[r][1] for r in ids)


def _path(path: tuple[tuple[float, float], ...]) -> list[list[float]]:
    return [list(q) for q in path]


ENDS_AT_ONCE = ("collision", "time-out")
"""What ends an episode inside an iteration, before the agent sees another observation."""


def stop_result(stop: str) -> str:
    """The result of an episode the simulator ends for ``stop``: a success at the goal,
    a failure otherwise (a collision, the time-out, a restricted cell)."""
    return "success" if stop == "goal" else "failure"


@dataclass(frozen=True, slots=True)
class EpisodeRun:
    """The simulator's side of one episode under way: what :func:`run_episode` carries
    from one iteration to the next (and :mod:`briq.envs` between two ``step`` calls).

    ``spray`` is the poses when the last action's spray began (t_s, None before the
    first action or when the iteration stopped before the spray); ``path`` the insect's
    positions over the last action; ``stop`` why the last iteration stopped early.
    """

    episode: int
    insect_no: int
    reactivity: float
    campaign: Campaign
    world: World
    t0: float
    path: tuple[tuple[float, float], ...]
    spray: Pose | None = None
    iterations: int = 0
    stop: str | None = None


def begin_episode(
    arena: Arena,
    params: SimParams,
    campaign: Campaign,
    episode: int,
    t0: float,
    rng: np.random.Generator,
) -> EpisodeRun:
    """Episode ``episode`` (0-based) of the pool at time ``t0``: the day's insect at its start."""
    campaign, k, react = enter_episode(campaign, episode, params, rng)
    world = start_world(arena, react, campaign.habituation, t0, params=params)
    return EpisodeRun(episode, k, react, campaign, world, t0, ((world.insect.x, world.insect.y),))


def advance(
    run: EpisodeRun,
    targets: Sequence[tuple[float, float]],
    sprays: Sequence[bool],
    arena: Arena,
    params: SimParams,
    rng: np.random.Generator,
) -> EpisodeRun:
    """One iteration: every robot to its target, spray, wait (:func:`briq.sim.world.run_actions`)."""
    it = run_actions(run.world, targets, arena, params, rng, sprays=sprays)
    return replace(
        run,
        world=it.world,
        spray=it.spray_start,
        path=it.path,
        iterations=run.iterations + 1,
        stop=it.stop,
    )


def close_episode(
    run: EpisodeRun, result: str, reason: str, params: SimParams
) -> tuple[EpisodeRecord, Campaign]:
    """The episode's record, and the pool as the day's next episode finds it."""
    t_end = run.world.insect.t
    rec = EpisodeRecord(
        run.episode, result, reason, run.iterations, t_end - run.t0, run.insect_no, t_end,
        run.reactivity,
    )  # fmt: skip
    return rec, leave_episode(run.campaign, run.world.insect.habituation, params)


def next_start(rec: EpisodeRecord, params: SimParams) -> float:
    """When the next episode begins: ``rest_between_s`` after this one ended."""
    return rec.t_end + params.rest_between_s


@dataclass(frozen=True, slots=True)
class ArenaStage:
    """Chapters 4 and 5's stage: the arena, the insect and ``params.n_robots`` robots; the
    agent's ``actions`` reply drives each robot to its target, all spray, wait
    (:func:`advance`). A goal or restricted cell the insect entered is shown to the agent
    in one more observation (it ends the episode itself, or the loop does)."""

    arena: Arena
    params: SimParams
    ends_at_once: tuple[str, ...] = ENDS_AT_ONCE

    def begin(
        self, campaign: Campaign, episode: int, t0: float, rng: np.random.Generator
    ) -> EpisodeRun:
        return begin_episode(self.arena, self.params, campaign, episode, t0, rng)

    def observe(
        self, run: EpisodeRun, rng: np.random.Generator
    ) -> tuple[EpisodeRun, ObservationMsg]:
        return run, observation_message(pose(run.world), run.spray)

    def step_record(self, run: EpisodeRun, reply: dict[str, Any]) -> dict[str, Any]:
        p = pose(run.world)
        step = {"type": "step", "episode": run.episode, "insect_no": run.insect_no, "t": p.t,
                "insect": list(p.insect), "robot": list(p.robot), "path": _path(run.path),
                "reply": reply}  # fmt: skip
        if p.others:
            step["others"] = [list(o) for o in p.others]
        return step

    def acts(self, reply: dict[str, Any]) -> bool:
        return reply.get("type") == "actions"

    def header(self) -> dict[str, Any]:
        return {}

    def act(self, run: EpisodeRun, reply: dict[str, Any], rng: np.random.Generator) -> EpisodeRun:
        targets, sprays = _targets(reply, robot_ids(self.params.n_robots))
        return advance(run, targets, sprays, self.arena, self.params, rng)

    def judge(self, run: EpisodeRun, result: str, reason: str) -> str | None:
        """A success needs the insect in the goal, a ``restricted`` end in a restricted
        cell, as the simulator sees it now; a collision and the time-out are the
        simulator's to say. Another end (the agent's own budget, ``max_iterations``,
        ``max_seconds``, or its operator's abort) is the agent's to make, never a success."""
        where = cell_stop(run.world.insect, self.arena)
        insect = run.world.insect
        at = f"the simulator's insect at ({insect.x:.0f}, {insect.y:.0f}) mm"
        if result == "success" and where != "goal":
            return f"{at} is not in the goal"
        if reason in ("goal", "restricted") and where != reason:
            return (
                f"{at} is not in a {reason} cell"
                if reason == "restricted"
                else f"{at} is not in the goal"
            )
        if reason in self.ends_at_once:
            return f"a {reason} is the simulator's to see, and it saw none"
        return None


BUDGET = "budget"
"""Why :func:`run_episode` ended an episode when its ``budget`` of actions was spent."""


def run_episode(
    agent: Agent[S],
    state: S,
    stage: Stage[Any],
    campaign: Campaign,
    episode: int,
    t0: float,
    rng: np.random.Generator,
    on_record: Record | None = None,
    budget: int | None = None,
) -> tuple[EpisodeRecord, S, Campaign]:
    """One episode of the closed loop on ``stage``; ``on_record`` gets one dict per message
    exchanged. With a ``budget``, the episode ends (``aborted``, reason ``budget``) once
    that many actions were taken, before another observation."""
    run = stage.begin(campaign, episode, t0, rng)

    def end_it(result: str, reason: str, extra: dict[str, Any]) -> None:
        nonlocal state
        state, end = agent.respond(state, EpisodeEnd(result, reason))
        end = _checked(end)
        if on_record is not None:
            on_record({"type": "sim_end", "episode": episode, "reply": end, **extra})

    while True:
        if budget is not None and run.iterations >= budget:
            result, reason = "aborted", BUDGET
            end_it(result, reason, {"path": _path(run.path)})
            break
        run, message = stage.observe(run, rng)
        state, reply = agent.respond(state, message)
        reply = _checked(reply)
        if on_record is not None:
            on_record(stage.step_record(run, reply))
        if reply.get("type") == "episode_end":
            result, reason = str(reply.get("result")), str(reply.get("reason"))
            problem = stage.judge(run, result, reason)
            if problem is not None:
                raise LoopError(
                    f"the agent ended episode {episode + 1} as {result} ({reason}) after "
                    f"{run.iterations} iteration(s), but {problem}"
                )
            break
        stop = run.stop
        if stop is not None or not stage.acts(reply):
            # The simulator saw the end (or the agent went on past it): it ends the episode.
            result = stop_result(stop) if stop is not None else "failure"
            reason = stop or f"unexpected reply type {reply.get('type')!r}"
            end_it(result, reason, {})
            break
        run = stage.act(run, reply, rng)
        if run.stop in stage.ends_at_once:
            result, reason = stop_result(run.stop), run.stop
            end_it(result, reason, {"path": _path(run.path)})
            break
        # goal/restricted: the next observation lets the agent see it
    rec, campaign = close_episode(run, result, reason, stage.params)
    if on_record is not None:
        on_record({"type": "episode", **rec.to_dict()})
    return rec, state, campaign


def run_episodes(
    agent: Agent[S],
    state: S,
    stage: Stage[Any],
    episodes: int | None,
    rng: np.random.Generator,
    first_episode: int = 0,
    on_record: Record | None = None,
    on_episode: Callable[[EpisodeRecord], None] | None = None,
    *,
    iterations: int | None = None,
) -> tuple[list[EpisodeRecord], S]:
    """``episodes`` episodes of the closed loop on ``stage``, the simulator drawing from ``rng``;
    or, with ``iterations``, episodes until that many actions were taken in all (the last
    one ended for the ``budget``; chapter 6's run); or both, whichever comes first.

    Returns the records and the agent's state after the last episode. The clock
    runs on across episodes, with ``rest_between_s`` between them.
    """
    if episodes is None and iterations is None:
        raise ValueError("run_episodes: give episodes, iterations or both")
    for name, v in (("episodes", episodes), ("iterations", iterations)):
        if v is not None and (type(v) is not int or v < 0):
            raise ValueError(f"{name} must be a non-negative integer, got {show(v)}")
    campaign = start_campaign(stage.params, rng)
    out: list[EpisodeRecord] = []
    t, e, done = 0.0, first_episode, 0
    while (episodes is None or len(out) < episodes) and (iterations is None or done < iterations):
        left = None if iterations is None else iterations - done
        rec, state, campaign = run_episode(
            agent, state, stage, campaign, e, t, rng, on_record, left
        )
        out.append(rec)
        done += rec.iterations
        t, e = next_start(rec, stage.params), e + 1
        if on_episode is not None:
            on_episode(rec)
    return out, state


class ActPairs:
    """Pairs each ``actions`` step of the loop's records (:func:`briq.sim.run_episode`) with
    the insect's path over that action, which the record after it carries."""

    def __init__(self) -> None:
        self.acted: dict[str, Any] | None = None

    def feed(self, rec: dict[str, Any]) -> tuple[dict[str, Any], list[list[float]]] | None:
        """The next record; (the actions step, its path) once the path is known."""
        pair = None
        if self.acted is not None and "path" in rec:
            pair, self.acted = (self.acted, rec["path"]), None
        if rec["type"] == "step" and rec["reply"].get("type") == "actions":
            self.acted = rec
        return pair


def act_paths(records: Iterable[dict[str, Any]]) -> list[list[list[float]]]:
    """The insect's path over each action of a run, in order, from the loop's records."""
    pairs = ActPairs()
    return [pair[1] for rec in records if (pair := pairs.feed(rec)) is not None]
