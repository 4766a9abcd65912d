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
from briq.sim.world import Pose, pose, run_actions, start_world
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
    campaign, k, react = enter_episode(campaign, episode, params, rng)
    world = start_world(arena, react, campaign.habituation, t0, params=params)
    ids = robot_ids(params.n_robots)
    spray: Pose | None = None
    path: tuple[tuple[float, float], ...] = ((world.insect.x, world.insect.y),)
    iterations = 0
    stop: str | None = None

    def end_it(result: str, reason: str, extra: dict[str, Any]) -> None:
        nonlocal state
        state, end = agent.respond(state, EpisodeEnd(result, reason))
        end = _checked(end)
        if on_record is not None:
            on_record({"type": "sim_end", "episode": episode, "reply": end, **extra})

    while True:
        p = pose(world)
        state, reply = agent.respond(state, observation_message(p, spray))
        reply = _checked(reply)
        if on_record is not None:
            step = {"type": "step", "episode": episode, "insect_no": k, "t": p.t,
                    "insect": list(p.insect), "robot": list(p.robot), "path": _path(path),
                    "reply": reply}  # fmt: skip
            if p.others:
                step["others"] = [list(o) for o in p.others]
            on_record(step)
        if reply.get("type") == "episode_end":
            result, reason = str(reply.get("result")), str(reply.get("reason"))
            break
        if stop is not None or reply.get("type") != "actions":
            # The simulator saw the end (or the agent went on past it): it ends the episode.
            result = "success" if stop == "goal" else "failure"
            reason = stop or f"unexpected reply type {reply.get('type')!r}"
            end_it(result, reason, {})
            break
        targets, sprays = _targets(reply, ids)
        it = run_actions(world, targets, arena, params, rng, sprays=sprays)
        iterations += 1
        world, spray, path = it.world, it.spray_start, it.path
        if it.stop in ("collision", "time-out"):
            result, reason = "failure", it.stop
            end_it(result, reason, {"path": _path(path)})
            break
        stop = it.stop  # goal/restricted: the next observation lets the agent see it
    t_end = world.insect.t
    rec = EpisodeRecord(episode, result, reason, iterations, t_end - t0, k, t_end, react)
    if on_record is not None:
        on_record({"type": "episode", **rec.to_dict()})
    return rec, state, leave_episode(campaign, world.insect.habituation, params)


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
        t = rec.t_end + params.rest_between_s
        if on_episode is not None:
            on_episode(rec)
    return out, state
