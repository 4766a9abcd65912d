"""One loop for every agent: episodes of the closed loop on the simulator.

:func:`run_episode` plays the arena, the insect and the robot to an *agent*: any
object with ``respond(state, message) -> (state, reply)`` that answers the
protocol's messages (:mod:`briq.protocol`) with its replies as dicts. The same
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
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any, Protocol, TypeVar

import numpy as np

from briq.codec import show
from briq.geometry.arena import Arena
from briq.protocol.messages import EpisodeEnd, Message, ObservationMsg
from briq.sim.model import SimParams, day_factor, draw_reactivity
from briq.sim.world import Pose, World, pose, run_actions, start_world
from briq.tasks.observation import Observation, Snapshot

ROBOT_ID = "epuck1"
"""The first robot's id; robot k (1-based) is ``f"epuck{k}"`` (:func:`robot_ids`)."""
S = TypeVar("S")


class LoopError(Exception):
    """The agent answered something the loop cannot use; says what."""


class Agent(Protocol[S]):
    """Answers protocol messages; ``state`` is whatever the agent carries between them."""

    def respond(self, state: S, message: Message) -> tuple[S, dict[str, Any]]: ...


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


def _target(reply: dict[str, Any]) -> tuple[tuple[float, float], bool]:
    try:
        return _action(reply["actions"][0])
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise LoopError(f"controller's actions reply has no usable target ({exc!r})") from None


def _targets(
    reply: dict[str, Any], ids: Sequence[str]
) -> tuple[tuple[tuple[float, float], ...], tuple[bool, ...]]:
    """Each robot's (target, spray) from an ``actions`` reply, in the order of ``ids``.

    One robot takes the reply's first action, whatever its id (chapter 4, as
    before); several need exactly one action per id.
    """
    if len(ids) == 1:
        target, spray = _target(reply)
        return (target,), (spray,)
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


def run_episode(
    agent: Agent[S],
    state: S,
    arena: Arena,
    params: SimParams,
    campaign: Campaign,
    episode: int,
    t0: float,
    rng: np.random.Generator,
    on_record: Record | None = None,
) -> tuple[EpisodeRecord, S, Campaign]:
    """One episode of the closed loop; ``on_record`` gets one dict per message exchanged."""
    run = begin_episode(arena, params, campaign, episode, t0, rng)
    ids = robot_ids(params.n_robots)

    def end_it(result: str, reason: str, extra: dict[str, Any]) -> None:
        nonlocal state
        state, end = agent.respond(state, EpisodeEnd(result, reason))
        end = _checked(end)
        if on_record is not None:
            on_record({"type": "sim_end", "episode": episode, "reply": end, **extra})

    while True:
        p = pose(run.world)
        state, reply = agent.respond(state, observation_message(p, run.spray))
        reply = _checked(reply)
        if on_record is not None:
            step = {"type": "step", "episode": episode, "insect_no": run.insect_no, "t": p.t,
                    "insect": list(p.insect), "robot": list(p.robot), "path": _path(run.path),
                    "reply": reply}  # fmt: skip
            if p.others:
                step["others"] = [list(o) for o in p.others]
            on_record(step)
        if reply.get("type") == "episode_end":
            result, reason = str(reply.get("result")), str(reply.get("reason"))
            break
        stop = run.stop
        if stop is not None or reply.get("type") != "actions":
            # The simulator saw the end (or the agent went on past it): it ends the episode.
            result = stop_result(stop) if stop is not None else "failure"
            reason = stop or f"unexpected reply type {reply.get('type')!r}"
            end_it(result, reason, {})
            break
        targets, sprays = _targets(reply, ids)
        run = advance(run, targets, sprays, arena, params, rng)
        if run.stop in ENDS_AT_ONCE:
            result, reason = stop_result(run.stop), run.stop
            end_it(result, reason, {"path": _path(run.path)})
            break
        # goal/restricted: the next observation lets the agent see it
    rec, campaign = close_episode(run, result, reason, params)
    if on_record is not None:
        on_record({"type": "episode", **rec.to_dict()})
    return rec, state, campaign


def run_episodes(
    agent: Agent[S],
    state: S,
    arena: Arena,
    params: SimParams,
    episodes: int,
    rng: np.random.Generator,
    first_episode: int = 0,
    on_record: Record | None = None,
    on_episode: Callable[[EpisodeRecord], None] | None = None,
) -> tuple[list[EpisodeRecord], S]:
    """``episodes`` episodes of the closed loop, the simulator drawing from ``rng``.

    Returns the records and the agent's state after the last episode. The clock
    runs on across episodes, with ``rest_between_s`` between them.
    """
    campaign = start_campaign(params, rng)
    out = []
    t = 0.0
    for e in range(first_episode, first_episode + episodes):
        rec, state, campaign = run_episode(
            agent, state, arena, params, campaign, e, t, rng, on_record
        )
        out.append(rec)
        t = next_start(rec, params)
        if on_episode is not None:
            on_episode(rec)
    return out, state
