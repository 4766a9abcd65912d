"""``briq step --mode ch6``: chapter 6's messages, replies and controller, as pure functions.

The framing, ``hello``, ``episode_end`` and the error replies are protocol version 1's
(:mod:`briq.protocol.messages`, docs/protocol.md). What chapter 6 changes:

- an ``observation`` carries the robot's pose (with its heading, required) and, in
  place of the insect, what the on-board camera reports: ``"camera": {"azimuth":
  deg, "elevation": deg, "contour": [[x, y], ...]}`` when it sees the insect (the
  contour optional, at least 8 points), ``"camera": null`` (or no ``camera``) when
  it does not;
- the reply is ``actions`` (go to ``target`` and spray; the chosen motion, cell,
  behaviour state and goal) or ``search`` (turn to ``heading`` and tilt the camera
  to ``elevation`` at azimuth 0, do not spray).

:func:`handle_ch6` is pure: ``(params, state, message, rng) -> (state, reply)``; a
message that cannot be taken raises one of :data:`briq.protocol.BAD_MESSAGE` and
changes nothing. Its platform and time checks are chapter 4's
(:func:`briq.tasks.observation.check_on_platform`, :func:`~briq.tasks.observation.check_time`):
the robot and the floor point the camera sees must lie on the platform, and ``t``
must not go back within an episode. A shim's ``episode_end`` with no observation
since the last one changes nothing (``ended_by: none``), as in chapters 4 and 5.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np

from briq._version import __version__
from briq.agents.common import MAX_COUNT, count
from briq.agents.hierarchical import (
    HierAgent,
    HierConfig,
    HierState,
    HierStateError,
    hier_from_dict,
    hier_step,
    init_hier,
    sighted_xy,
)
from briq.codec import is_finite_number, show
from briq.geometry.camera import CameraError
from briq.geometry.contour import ContourError
from briq.geometry.trajectory import TrajectoryError
from briq.protocol.controller import counted
from briq.protocol.messages import (
    PROTOCOL_VERSION,
    EpisodeEnd,
    Hello,
    ProtocolError,
    _id,
    _num,
    _obj,
    _show,
    parse_message,
)
from briq.protocol.replies import episode_end_reply
from briq.tasks.ch6 import MOTIONS, Act, Ch6Error, Ch6Observation, Sighting
from briq.tasks.observation import ObservationError, check_on_platform, check_time

MODE = "ch6"


@dataclass(frozen=True, slots=True)
class Ch6ObservationMsg:
    observation: Ch6Observation
    robot_id: Any
    id: Any = None


Ch6Message = Hello | EpisodeEnd | Ch6ObservationMsg


@dataclass(frozen=True, slots=True)
class Ch6ControllerParams:
    """What a chapter-6 controller runs with: the learner's config, the track's name and size, the seed."""

    config: HierConfig
    track: str
    size_mm: tuple[float, float]
    seed: int | None = None


@dataclass(frozen=True, slots=True)
class Ch6ControllerState:
    """The learner, the robot's id once seen, the last observation's time in this episode
    (None until its first: an episode is in progress once it is not None)."""

    hier: HierState
    robot_id: Any = None
    t: float | None = None
    episodes: int = 0  # episodes the shim ended
    updates: int = 0  # lines that changed the state (the failed-save message names it)


def init_ch6_state() -> Ch6ControllerState:
    return Ch6ControllerState(init_hier())


def _contour(raw: Any) -> tuple[tuple[float, float], ...]:
    where = "observation.camera.contour"
    if not isinstance(raw, list):
        raise ProtocolError(f"{where}: expected a list of [x, y], got {_show(raw)}")
    out = []
    for i, p in enumerate(raw):
        if not (isinstance(p, list) and len(p) == 2):
            raise ProtocolError(f"{where}[{i}]: expected [x, y], got {_show(p)}")
        xy = _num(f"{where}[{i}]", {"x": p[0]}, "x"), _num(f"{where}[{i}]", {"y": p[1]}, "y")
        out.append(xy)
    return tuple(out)


def parse_ch6_message(obj: Any) -> Ch6Message:
    """A decoded JSON value → a chapter-6 message (module docstring).

    ``hello``, ``episode_end`` and every error of a message that is no observation are
    :func:`briq.protocol.messages.parse_message`'s.
    """
    if not (isinstance(obj, dict) and obj.get("type") == "observation"):
        return cast(Hello | EpisodeEnd, parse_message(obj))
    msg_id = _id("id", obj["id"]) if "id" in obj else None
    t = _num("observation", obj, "t")
    robots = obj.get("robots")
    if not isinstance(robots, list) or len(robots) != 1:
        raise ProtocolError(
            f"observation.robots: mode ch6 drives 1 robot, expected [{{id, x, y, heading}}], got {_show(robots)}"
        )
    r = _obj("observation.robots[0]", robots[0])
    if "id" not in r:
        raise ProtocolError("observation.robots[0].id: missing (expected a string or a number)")
    rid = _id("observation.robots[0].id", r["id"])
    pose = tuple(_num("observation.robots[0]", r, k) for k in ("x", "y", "heading"))
    cam = obj.get("camera")
    sighting = None
    if cam is not None:
        c = _obj("observation.camera", cam)
        contour = _contour(c["contour"]) if c.get("contour") is not None else None
        sighting = Sighting(
            _num("observation.camera", c, "azimuth"),
            _num("observation.camera", c, "elevation"),
            contour,
        )
    if "insect" in obj:
        raise ProtocolError(
            "observation.insect: mode ch6 sees the insect through the camera only (send camera)"
        )
    return Ch6ObservationMsg(Ch6Observation(t, (pose[0], pose[1], pose[2]), sighting), rid, msg_id)


def _with_id(reply: dict[str, Any], msg_id: Any) -> dict[str, Any]:
    if msg_id is not None:
        reply["id"] = msg_id
    return reply


def hello_reply_ch6(
    params: Ch6ControllerParams, state: Ch6ControllerState, msg_id: Any
) -> dict[str, Any]:
    """The reply to ``hello``: who answers, in which mode, on which track."""
    cfg = params.config
    return _with_id(
        {
            "type": "hello", "briq": __version__, "protocol": PROTOCOL_VERSION, "mode": MODE,
            "episodes": state.episodes, "iterations": state.hier.iterations, "seed": params.seed,
            "track": {"name": params.track, "size_mm": list(params.size_mm), "closed": cfg.closed,
                      "points": [list(p) for p in cfg.trajectory]},
        },
        msg_id,
    )  # fmt: skip


def handle_ch6(
    params: Ch6ControllerParams,
    state: Ch6ControllerState,
    msg: Ch6Message,
    rng: np.random.Generator,
) -> tuple[Ch6ControllerState, dict[str, Any]]:
    """One message in, the new state and the reply out (module docstring); every reply
    carries ``updates``, counted as in every mode (:func:`briq.protocol.controller.counted`)."""
    return counted(state, *_answer(params, state, msg, rng))


def _answer(
    params: Ch6ControllerParams,
    state: Ch6ControllerState,
    msg: Ch6Message,
    rng: np.random.Generator,
) -> tuple[Ch6ControllerState, dict[str, Any]]:
    if isinstance(msg, Hello):
        return state, hello_reply_ch6(params, state, msg.id)
    if isinstance(msg, EpisodeEnd):
        in_progress = state.t is not None  # an observation was taken since the last end
        end = episode_end_reply(
            msg.result if in_progress else None, msg.reason, state.episodes,
            state.hier.iterations, msg.id, in_progress,
        )  # fmt: skip
        if not in_progress:
            return state, end
        hier = HierAgent(params.config, rng).new_episode(state.hier)
        return replace(state, hier=hier, t=None, episodes=state.episodes + 1), end
    obs = msg.observation
    if state.robot_id is not None and msg.robot_id != state.robot_id:
        raise ProtocolError(
            f"observation.robots[0].id: this controller drives {_show(state.robot_id)}, got {_show(msg.robot_id)}"
        )
    check_on_platform("robot", (obs.robot[0], obs.robot[1]), params.size_mm)
    check_time(obs.t, state.t)
    try:
        s = obs.sighting
        if s is not None:
            try:
                check_on_platform(
                    "insect", sighted_xy(params.config.params, obs.robot, s), params.size_mm
                )
            except ObservationError as exc:  # a reading off the track: refused, never "not seen"
                raise ProtocolError(
                    f"observation.camera (azimuth {s.azimuth_deg!r}, elevation {s.elevation_deg!r}): {exc}"
                ) from None
        hier, d = hier_step(params.config, state.hier, obs, rng)
    except (Ch6Error, CameraError, ContourError, TrajectoryError) as exc:
        raise ProtocolError(f"observation: {exc}") from None
    new = replace(state, hier=hier, robot_id=msg.robot_id, t=obs.t)
    if isinstance(d, Act):
        entry = {
            "robot": msg.robot_id, "target": {"x": d.target[0], "y": d.target[1]}, "spray": True,
            "motion": d.motion, "motion_name": MOTIONS[d.motion], "cell": d.cell,
            "behavior_state": d.state, "goal": {"x": d.goal[0], "y": d.goal[1]},
            "insect": {"x": d.insect[0], "y": d.insect[1], "heading": d.insect[2]},
        }  # fmt: skip
        reply: dict[str, Any] = {
            "type": "actions",
            "iteration": hier.iterations,
            "actions": [entry],
        }
    else:
        c = d.command
        entry = {"robot": msg.robot_id, "heading": c.heading_deg,
                 "camera": {"azimuth": 0.0, "elevation": c.elevation_deg}, "spray": False}  # fmt: skip
        reply = {"type": "search", "k": d.k, "actions": [entry]}
    return new, _with_id(reply, msg.id)


# ----------------------------------------------------------------------------- the state file


def ch6_state_from(saved: Mapping[str, Any], config: HierConfig) -> Ch6ControllerState:
    """Mode ch6's part of a state file (its learner, ``t``, ``episodes``), checked; the
    envelope is :func:`briq.protocol.state.resume`'s. Raises HierStateError naming each problem."""
    problems: list[str] = []
    t = saved.get("t")
    if t is not None and not is_finite_number(t):
        problems.append(f"t must be null or a finite number, got {show(t)}")
    episodes = count(saved, "episodes", problems)
    try:
        hier = hier_from_dict(saved.get("learner"), config)
    except HierStateError as exc:
        problems.insert(0, f"learner: {exc}")
    if problems:
        raise HierStateError("; ".join(problems))
    return Ch6ControllerState(hier, t=None if t is None else float(t), episodes=episodes)


def migrate_ch6_state(saved: Mapping[str, Any]) -> dict[str, Any]:
    """A ch6 state file as this briq writes it. One saved before #22 holds ``robot_id``
    (now ``robot_ids``, as in every mode) and no ``updates``, which were then exactly its
    observations and episode ends: ``iterations + searches + episodes``; and it kept the
    last ``t`` across an episode's end, which its learner shows (no pending action, goal,
    insect or search since): then ``t`` is null, the episode not begun."""
    out = dict(saved)
    if "robot_id" in out and "robot_ids" not in out:
        rid = out.pop("robot_id")
        out["robot_ids"] = None if rid is None else [rid]
    learner = out.get("learner")
    if "updates" not in out and isinstance(learner, dict):
        counts = [learner.get("iterations"), learner.get("searches"), out.get("episodes")]
        if all(type(c) is int and 0 <= c <= MAX_COUNT for c in counts):
            out["updates"] = sum(counts)
        if all(learner.get(k) is None for k in ("pending", "goal", "insect")) and (
            learner.get("lost") == 0
        ):
            out["t"] = None
    return out
