"""The closed loop on the simulator, spoken in ``briq step``'s protocol (docs/protocol.md).

The simulator plays the arena, the insect and the robot; a *controller* answers
protocol messages. :class:`InProcess` is ``briq step``'s own ``handle`` (what
``briq run`` uses); :class:`Pipe` is any controller command over its stdin and
stdout (what ``briq sim`` uses). Both see the same JSON lines, so the two
paths give the same run for the same seeds.

Per iteration the loop sends an ``observation`` (with ``spray_start``) and
drives the robot to the reply's target. It sends ``episode_end`` itself for
what only it can see: a collision or the 25-minute limit (failures), or a goal or
restricted cell the controller did not end the episode for.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Callable, Sequence
from typing import IO, Any, NamedTuple

import numpy as np

import briq
from briq import sim
from briq.cli import protocol as proto

ROBOT_ID = "epuck1"


class LoopError(Exception):
    """The controller answered something the loop cannot use (exit 1, one line)."""


class InProcess:
    """``briq step``'s handler, called directly: the same parse, step and reply as over a pipe."""

    def __init__(self, session: Any, explain: briq.RuleBase | None = None) -> None:
        self.session = session
        self.explain = explain

    def __call__(self, message: dict[str, Any]) -> dict[str, Any]:
        from briq.cli.step import BAD_LINE, handle

        try:
            reply, _ = handle(self.session, proto.dumps(message).encode("utf-8"), self.explain)
        except BAD_LINE as exc:
            return proto.error_reply(0, str(exc))
        return reply


class Pipe:
    """A controller command started as a child process, spoken to line by line."""

    def __init__(self, argv: Sequence[str]) -> None:
        try:
            self.proc = subprocess.Popen(
                list(argv), stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0
            )
        except OSError as exc:
            raise LoopError(f"cannot start {argv[0]!r}: {exc.strerror or exc}") from None
        self.argv = list(argv)

    def __call__(self, message: dict[str, Any]) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None  # Popen(PIPE)
        try:
            self.proc.stdin.write(proto.dumps(message).encode("utf-8") + b"\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            raise LoopError(
                f"controller {self.argv[0]!r} exited (code {self.proc.wait()})"
            ) from None
        line = self.proc.stdout.readline()
        if not line:
            raise LoopError(
                f"controller {self.argv[0]!r} closed its output (code {self.proc.wait()})"
            )
        try:
            reply = json.loads(line)
        except ValueError:
            raise LoopError(
                f"controller replied with a line that is not JSON: {line[:200]!r}"
            ) from None
        if not isinstance(reply, dict):
            raise LoopError(f"controller replied with {type(reply).__name__}, not an object")
        return reply

    def close(self) -> int:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        return self.proc.wait()


def _robot(r: tuple[float, float, float]) -> dict[str, Any]:
    return {"id": ROBOT_ID, "x": r[0], "y": r[1], "heading": r[2]}


def observation_message(p: sim.Pose, spray: sim.Pose | None) -> dict[str, Any]:
    """The protocol's observation for a camera pose (and the spray's start, t_s)."""
    msg: dict[str, Any] = {
        "type": "observation",
        "t": p.t,
        "insect": {"x": p.insect[0], "y": p.insect[1], "heading": p.insect[2]},
        "robots": [_robot(p.robot)],
    }
    if spray is not None:
        msg["spray_start"] = {
            "t": spray.t,
            "insect": {"x": spray.insect[0], "y": spray.insect[1], "heading": spray.insect[2]},
            "robots": [_robot(spray.robot)],
        }
    return msg


class Episode(NamedTuple):
    episode: int
    result: str
    reason: str
    iterations: int
    lap_s: float
    insect: int
    t_end: float


Controller = Callable[[dict[str, Any]], dict[str, Any]]
Record = Callable[[dict[str, Any]], None]


def _check(reply: dict[str, Any]) -> dict[str, Any]:
    if reply.get("type") == "error":
        raise LoopError(f"controller refused a simulator line: {reply.get('error')}")
    return reply


def sim_episode(
    controller: Controller,
    arena: briq.Arena,
    params: sim.SimParams,
    campaign: sim.Campaign,
    episode: int,
    t0: float,
    rng: np.random.Generator,
    record: Record | None = None,
) -> tuple[Episode, sim.Campaign]:
    """One episode of the closed loop; ``record`` gets one dict per line exchanged."""
    campaign, k, react = sim.enter_episode(campaign, episode, params, rng)
    world = sim.start_world(arena, react, campaign.habituation, t0)
    spray: sim.Pose | None = None
    path: tuple[tuple[float, float], ...] = ((world.insect.x, world.insect.y),)
    iterations = 0
    stop: str | None = None
    while True:
        p = sim.pose(world)
        reply = _check(controller(observation_message(p, spray)))
        if record is not None:
            record({"type": "step", "episode": episode, "insect_no": k, "t": p.t,
                    "insect": list(p.insect), "robot": list(p.robot), "path": [list(q) for q in path],
                    "reply": reply})  # fmt: skip
        if reply.get("type") == "episode_end":
            result, reason = str(reply.get("result")), str(reply.get("reason"))
            break
        if stop is not None or reply.get("type") != "actions":
            # The simulator saw the end (or the controller went on past it): it ends the episode.
            result = "success" if stop == "goal" else "failure"
            reason = stop or f"unexpected reply type {reply.get('type')!r}"
            end = _check(controller({"type": "episode_end", "result": result, "reason": reason}))
            if record is not None:
                record({"type": "sim_end", "episode": episode, "reply": end})
            break
        action = reply["actions"][0]
        target = (float(action["target"]["x"]), float(action["target"]["y"]))
        it = sim.run_action(
            world, target, arena, params, rng, spray=bool(action.get("spray", True))
        )
        iterations += 1
        world, spray, path = it.world, it.spray_start, it.path
        if it.stop in ("collision", "time-out"):
            result, reason = "failure", it.stop
            end = _check(controller({"type": "episode_end", "result": result, "reason": reason}))
            if record is not None:
                record(
                    {
                        "type": "sim_end",
                        "episode": episode,
                        "reply": end,
                        "path": [list(q) for q in path],
                    }
                )
            break
        stop = it.stop  # goal/restricted: the next observation lets the controller see it
    t_end = world.insect.t
    ep = Episode(episode, result, reason, iterations, t_end - t0, k, t_end)
    if record is not None:
        record({"type": "episode", **ep._asdict()})
    return ep, sim.leave_episode(campaign, world.insect.habituation, params)


def sim_rng(seed: int, first_episode: int) -> np.random.Generator:
    """The simulator's generator: its own stream of ``seed``, distinct from the learner's.

    A run continued from a state file (``first_episode > 0``) gets a fresh stream,
    so continuing does not replay the worlds already seen.
    """
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1, first_episode)))


def run_episodes(
    controller: Controller,
    arena: briq.Arena,
    params: sim.SimParams,
    episodes: int,
    rng: np.random.Generator,
    first_episode: int = 0,
    record: Record | None = None,
    progress: Callable[[Episode], None] | None = None,
) -> list[Episode]:
    """``episodes`` episodes of the closed loop, the simulator drawing from ``rng``."""
    campaign = sim.start_campaign(params, rng)
    out = []
    t = 0.0
    for e in range(first_episode, first_episode + episodes):
        ep, campaign = sim_episode(controller, arena, params, campaign, e, t, rng, record)
        out.append(ep)
        t = ep.t_end + params.rest_between_s
        if progress is not None:
            progress(ep)
    return out


def write_record(fh: IO[str]) -> Record:
    def rec(obj: dict[str, Any]) -> None:
        fh.write(proto.dumps(obj) + "\n")

    return rec
