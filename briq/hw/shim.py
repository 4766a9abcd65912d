"""The hardware shim: frames in, observations out, each reply carried out, safely.

``briq hw run ... -- briq step --mode ch4 --state brain.json`` (cli/hw.py) builds a
:class:`Hardware` (a camera, a clock, one driver and one pump per robot, the tracker) and calls
:func:`run`. One iteration of the protocol (docs/protocol.md; docs/hardware.md, "The
timing of one iteration"):

1. **Observe.** The tracker's poses now (both bodies found, the insect's heading told;
   a lost body is waited for, stopped, up to ``lost_s``) go out as an ``observation``,
   with ``spray_start``: the poses at the last spray, t_s.
2. **Drive.** The reply's action point moves with the insect, as the simulator's does
   (:func:`briq.sim.world.run_action`): each frame, the target is
   :func:`briq.sim.model.reachable_target` of the insect's pose plus the action's offset;
   the robot drives toward the simulator's plan (:func:`briq.hw.control.carrot`) with
   bounded speeds and accelerations (:func:`briq.hw.control.wheel_speeds`), until it is
   within ``arrive_mm``; then it turns to face the insect and stops. Between frames it
   is dead-reckoned from its wheels' commands.
3. **Spray.** Once every robot has arrived (or at ``travel_timeout_s``), the pump runs
   ``spray_s``: t_s is its answer's arrival; the poses then are ``spray_start``.
4. **Wait** ``react_s`` (the reaction), robots stopped; then the next observation. An
   insect entering a goal or restricted cell ends the iteration at once (the thesis'
   host computer stopped), as the simulator does.

**Chapter 6** (a :class:`Mode` with ``onboard``): the observation carries the robot's
pose and the on-board camera's reading (:class:`briq.hw.onboard.Onboard`, a frame every
tick, the servos tracking the insect), or ``camera: null``; a ``search`` reply turns the
robot in place and points the camera (:meth:`Shim.search`); an action is steps 2–4 with
chapter 6's reaction time. ``ShimParams.iterations`` is the run's budget of actions.

**Safety.** The robots are stopped (``D,0,0`` and ``S``), the log says why, and the
episode is ended to the controller when it can be told: on Ctrl-C (``operator stop``),
a controller that exits or is silent longer than ``reply_timeout_s``, tracking lost
longer than ``lost_s``, a target off the platform, robot and insect nearer than their
bodies' sizes (``collision``, a failure as in the thesis), and a robot, pump or
servo board that stops answering. Nothing raises past :func:`run`: it returns the exit code and why.

**Log.** ``record`` gets one JSON object per event, in the order they happened: the
``run`` header, every ``frame`` (poses or why lost; with ``truth`` on the emulated rig),
every wheel ``command``, every ``spray``, every ``line`` sent and its reply, a ``step``
per iteration (the insect's path) and an ``episode`` per episode end, as ``briq plot``
reads them; every ``stop`` with its reason.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import select
import subprocess
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from briq import codec
from briq.geometry.arena import Arena
from briq.hw.control import (
    LIMITS,
    Limits,
    carrot,
    face_speeds,
    integrate,
    limit,
    retreat_point,
    wheel_speeds,
)
from briq.hw.epuck import RobotError, steps_of
from briq.hw.onboard import Onboard
from briq.hw.pump import Pump, PumpError
from briq.hw.render import Pose3
from briq.hw.servo import ServoError
from briq.hw.tracker import Fix, Memory, Sighting, Tracker
from briq.sim.ch6 import CH6_ROBOT, Ch6SimParams
from briq.sim.episode import BUDGET, stop_result
from briq.sim.model import Insect, SimParams, contact_mm, interior_walls, reachable_target
from briq.sim.world import cell_end

Record = Callable[[dict[str, Any]], None]


@dataclass(frozen=True, slots=True)
class Mode:
    """What a controller's mode asks of the shim: how many robots; whether the insect comes
    through the robot's own camera (chapter 6: the observation carries the robot's pose and
    the camera's reading, or none, and a ``search`` reply is carried out) instead of the
    overhead tracker's pose; the reaction time, spray to observation, if not
    ``ShimParams.react_s``; and the episode's time limit, if the simulator sees it rather
    than the controller (chapter 6's 35 minutes: an observation after it ends the episode
    ``failure (time-out)``, as :class:`briq.sim.ch6.CameraStage` does)."""

    robots: int
    onboard: bool = False
    react_s: float | None = None
    max_episode_s: float | None = None


MODES = {
    "ch4": Mode(1),
    "ch4-simple": Mode(1),
    "ch5": Mode(2),
    "ch5-noshare": Mode(2),
    "ch6": Mode(
        1, onboard=True, react_s=CH6_ROBOT.react_s, max_episode_s=Ch6SimParams().sim.max_episode_s
    ),
}
"""The modes ``briq hw run`` drives (docs/hardware.md)."""


class Camera(Protocol):
    """A frame source: the newest grey frame (uint8, (h, w)), or None if none came."""

    def read(self) -> npt.NDArray[np.uint8] | None: ...

    def close(self) -> None: ...


class Clock(Protocol):
    """The loop's time: a wall clock for hardware, the rig's simulated time for the emulator."""

    def now(self) -> float: ...

    def sleep(self, dt_s: float) -> None: ...


class Robot(Protocol):
    """A robot's driver (:class:`briq.hw.epuck.Epuck` has these)."""

    def drive(self, left: int, right: int) -> None: ...

    def stop(self) -> None: ...

    def close(self) -> None: ...


@dataclass(frozen=True, slots=True)
class ShimParams:
    """The shim's timings and bounds (module docstring; docs/hardware.md)."""

    tick_s: float = 0.2  # one control step
    drive_frame_s: float = 0.0  # a frame every this while driving (0: every tick)
    wait_frame_s: float = 0.0  # a frame every this while waiting (0: every tick)
    lost_s: float = 2.5  # tracking lost longer than this stops the robot
    reply_timeout_s: float = 30.0
    spray_s: float = 0.5
    # spray start to the next observation (None: the rig's simulator parameters' robot.react_s)
    react_s: float | None = None
    travel_timeout_s: float = 20.0
    face_timeout_s: float = 4.0
    lookahead_s: float = 0.6
    episodes: int = 1
    between_s: float = (
        0.0  # robots stopped this long between episodes (the operator resets the platform)
    )
    max_refused: int = 3  # error replies in a row that end the run
    iterations: int | None = None  # the run's budget of actions (all episodes), None: none
    settle_s: float = 1.0  # after a search's turn, before the next observation (briq.sim.ch6's)
    # searches in a row without a sighting that lose the insect (None: a whole cycle of
    # briq/data/ch6.toml's schedule, briq.tasks.ch6.search_cycle)
    search_cycle: int | None = None
    max_episode_s: float | None = None  # the mode's time limit instead (Mode.max_episode_s)
    near_mm: float = 200.0  # an insect this near a robot is looked at as while driving
    # a waiting robot backs off from an insect nearer than this (None: the simulator's 110)
    retreat_mm: float | None = 130.0
    # robot and insect nearer than their bodies' contact by more than this are a collision:
    # the trackers' combined error (p99 about 2 mm each, docs/hardware.md), so that an
    # insect resting against a robot, as the simulator's does, is not read as one
    collision_margin_mm: float = 4.0

    def __post_init__(self) -> None:
        m = self.collision_margin_mm
        if isinstance(m, bool) or not isinstance(m, float | int) or not 0.0 <= m < math.inf:
            raise ValueError(f"collision_margin_mm must be a finite number >= 0, got {m!r}")


class ControllerGone(Exception):
    """The controller exited, closed its output, or said nothing in time."""


class Stop(Exception):
    """The safety layer stopped the robots: why, and how the episode ends."""

    def __init__(self, why: str, result: str = "aborted") -> None:
        super().__init__(why)
        self.why, self.result = why, result


class Ask(Protocol):
    def ask(self, msg: dict[str, Any]) -> dict[str, Any]: ...

    def close(self) -> int: ...


class ChildController:
    """The controller command as a child process, asked in lock-step over its pipes.

    stderr is the shim's (its messages reach the user); a reply that takes longer than
    ``timeout_s``, a closed output or an exit is :class:`ControllerGone`.
    """

    def __init__(self, argv: Sequence[str], timeout_s: float = 30.0) -> None:
        try:
            self.proc = subprocess.Popen(
                list(argv), stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0
            )
        except OSError as exc:
            raise ControllerGone(
                f"cannot start the controller {argv[0]!r}: {exc.strerror or exc}"
            ) from None
        self.timeout_s = timeout_s
        self._buf = b""

    def ask(self, msg: dict[str, Any]) -> dict[str, Any]:
        stdin, stdout = self.proc.stdin, self.proc.stdout
        if stdin is None or stdout is None:
            raise ControllerGone("no pipes to the controller")
        try:
            stdin.write((codec.dumps(msg) + "\n").encode())
            stdin.flush()
        except (BrokenPipeError, OSError):
            raise ControllerGone(
                f"the controller stopped reading (exit code {self.proc.poll()})"
            ) from None
        fd = stdout.fileno()
        while b"\n" not in self._buf:
            ready, _, _ = select.select([fd], [], [], self.timeout_s)
            if not ready:
                raise ControllerGone(f"the controller said nothing for {self.timeout_s:g} s")
            chunk = os.read(fd, 65536)
            if not chunk:
                code = self.proc.wait()
                raise ControllerGone(f"the controller exited (exit code {code})")
            self._buf += chunk
        line, self._buf = self._buf.split(b"\n", 1)
        try:
            reply = json.loads(line)
        except ValueError:
            raise ControllerGone(f"the controller's reply is not JSON: {line[:80]!r}") from None
        if not isinstance(reply, dict):
            raise ControllerGone(f"the controller's reply is not an object: {line[:80]!r}")
        return reply

    def close(self) -> int:
        if self.proc.stdin is not None:
            with contextlib.suppress(OSError):
                self.proc.stdin.close()
        try:
            return self.proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


class InProcessController:
    """``briq step --mode MODE --seed SEED`` in this process (:func:`briq.protocol.handle`):
    the same replies, without the pipes (the 20-seed agreement test and benchmark)."""

    def __init__(self, mode: str, seed: int) -> None:
        from briq.chapters import controller_params
        from briq.protocol import ControllerState

        self.params = controller_params(mode, seed=seed)
        self.state = ControllerState(self.params.chapter.init(self.params.config))
        self.rng = np.random.default_rng(seed)

    def ask(self, msg: dict[str, Any]) -> dict[str, Any]:
        from briq.protocol.controller import BAD_MESSAGE, handle, parse

        try:
            self.state, reply = handle(self.params, self.state, parse(self.params, msg), self.rng)
        except BAD_MESSAGE as exc:
            return {"type": "error", "error": str(exc)}
        out: dict[str, Any] = json.loads(codec.dumps(reply))  # as a pipe would carry it
        return out

    def close(self) -> int:
        return 0


@dataclass
class Hardware:
    """What the shim drives: the camera, its tracker, the clock, the robots and their pumps
    (``pumps[k]`` on ``robots[k]``)."""

    arena: Arena
    camera: Camera
    tracker: Tracker
    clock: Clock
    robots: list[Robot]
    pumps: list[Pump]
    params: SimParams = field(default_factory=SimParams)  # the planner's and the bodies' sizes
    reset: Callable[[], None] | None = None  # a new episode (the emulated rig only)
    truth: Callable[[], dict[str, Any]] | None = None  # the true poses (the emulated rig only)
    limits: Limits = LIMITS
    onboard: Onboard | None = None  # chapter 6's camera on its servos, on robots[0]


def target_problem(target: Any, arena: Arena, off_mm: float = 300.0) -> str | None:
    """Why a reply's target cannot be driven to (not a point, off the platform), or None.

    An action point near an edge may lie beyond it (the controller's points stand 230 mm
    from the insect); the robot then drives to the nearest point it can stand on, as the
    simulator does (:func:`briq.sim.model.reachable_target`). A target more than
    ``off_mm`` beyond the platform is no such point (a controller of another arena, a
    unit mistake) and is refused.

    >>> import briq
    >>> target_problem({"x": -305.0, "y": 10.0}, briq.load_arena("maze_ch4"))
    'target (-305.0, 10.0) is off the platform (0..2200 × 0..1800 mm) by more than 300 mm'
    >>> target_problem({"x": -5.0, "y": 10.0}, briq.load_arena("maze_ch4")) is None
    True
    """
    if not isinstance(target, dict):
        return f"target: expected {{x, y}}, got {target!r}"
    x, y = target.get("x"), target.get("y")
    if not (codec.is_finite_number(x) and codec.is_finite_number(y)):
        return f"target: expected finite x and y, got {target!r}"
    w, h = arena.size_mm
    fx, fy = float(x), float(y)  # type: ignore[arg-type]
    if not (-off_mm <= fx <= w + off_mm and -off_mm <= fy <= h + off_mm):
        return f"target ({x!r}, {y!r}) is off the platform (0..{w:g} × 0..{h:g} mm) by more than {off_mm:g} mm"
    return None


def too_close(robots: Sequence[Pose3], insect: Pose3, contact: float) -> int | None:
    """The first robot whose centre is nearer the insect's than ``contact`` mm, or None.

    >>> too_close([(0.0, 0.0, 0.0), (100.0, 0.0, 0.0)], (160.0, 0.0, 0.0), 67.0)
    1
    """
    for k, (x, y, _) in enumerate(robots):
        if math.hypot(x - insect[0], y - insect[1]) < contact:
            return k
    return None


def _pose_dict(p: Pose3) -> dict[str, float]:
    return {"x": round(p[0], 2), "y": round(p[1], 2), "heading": round(p[2] % 360.0, 2)}


class Shim:
    """One run of the shim (module docstring); :func:`run` is its entry."""

    def __init__(
        self,
        hw: Hardware,
        brain: Ask,
        sp: ShimParams,
        record: Record,
        ids: tuple[str, ...],
        mode: Mode | None = None,
    ) -> None:
        self.hw, self.brain, self.sp, self.record, self.ids = hw, brain, sp, record, ids
        self.mode = Mode(len(ids)) if mode is None else mode
        self.reading: tuple[float, float] | None = None  # the on-board camera's, now
        self.view_heading: float | None = None  # the robot's heading at the last on-board frame
        self.actions = 0  # actions carried out in the run (its budget: sp.iterations)
        self.memory = Memory()
        self.walls = interior_walls(hw.arena)
        self.collision_mm = contact_mm(hw.params) - sp.collision_margin_mm
        n = len(ids)
        self.robot_pose: list[Pose3 | None] = [None] * n
        self.robot_seen: list[float] = [-math.inf] * n
        self.insect: Pose3 | None = None
        self.insect_seen = -math.inf
        self.wheels: list[tuple[float, float]] = [(0.0, 0.0)] * n
        self.sent: list[tuple[int, int] | None] = [None] * n
        self.last_frame_t = -math.inf
        self.missed: list[float | None] = [None] * (n + 1)  # the insect's, each robot's first miss
        self.path: list[list[float]] = []
        self.frames = 0

    # ------------------------------------------------------------------ sensing
    def look(self) -> Sighting | None:
        """One frame through the tracker; the fused poses updated, the frame logged."""
        t = self.hw.clock.now()
        frame = self.hw.camera.read()
        self.last_frame_t = t
        if frame is None:
            self.record({"type": "frame", "t": round(t, 3), "lost": "no frame from the camera"})
            self.missed = [m if m is not None else t for m in self.missed]
            return None
        s, self.memory = self.hw.tracker.track(frame, t, self.memory)
        self.frames += 1
        rec: dict[str, Any] = {"type": "frame", "t": round(t, 3)}
        if isinstance(s.insect, Fix) and s.insect.heading is not None:
            self.insect, self.insect_seen = (s.insect.x, s.insect.y, s.insect.heading), t
            self.missed[0] = None
            rec["insect"] = _pose_dict(self.insect)
            self.path.append([round(s.insect.x, 1), round(s.insect.y, 1)])
        else:
            if self.missed[0] is None:
                self.missed[0] = t
            rec["insect"] = {
                "lost": s.insect.reason if not isinstance(s.insect, Fix) else "heading untold"
            }
        robots = []
        for k in range(len(self.ids)):
            seen = s.robots[k] if k < len(s.robots) else None
            if isinstance(seen, Fix) and seen.heading is not None:
                self.robot_pose[k], self.robot_seen[k] = (seen.x, seen.y, seen.heading), t
                self.missed[k + 1] = None
                robots.append({"id": self.ids[k], **_pose_dict(self.robot_pose[k])})  # type: ignore[arg-type]
            else:
                why = (
                    "not in the layout"
                    if seen is None
                    else getattr(seen, "reason", "heading untold")
                )
                robots.append({"id": self.ids[k], "lost": why})
        rec["robots"] = robots
        if self.hw.truth is not None:
            rec["truth"] = self.hw.truth()
        self.record(rec)
        return s

    def check(self) -> None:
        """The safety layer's checks (module docstring): a body missed by every frame since
        its first miss, for longer than ``lost_s`` (frames are taken every tick once a body
        is missed; no frame is no evidence), and robot and insect nearer than their bodies'
        sizes."""
        sp, t = self.sp, self.last_frame_t
        names = ["the insect", *(f"robot {i}" for i in self.ids)]
        for name, miss in zip(names, self.missed, strict=True):
            if miss is not None and t - miss > sp.lost_s:
                raise Stop(
                    f"{name} has not been tracked for {t - miss:.1f} s (more than {sp.lost_s:g} s)"
                )
        poses = [p for p in self.robot_pose if p is not None]
        if self.insect is not None:
            near = too_close(poses, self.insect, self.collision_mm)
            if near is not None:
                raise Stop(
                    f"collision: robot {self.ids[near]} within {self.collision_mm:g} mm of the insect",
                    "failure",
                )

    # ------------------------------------------------------------------ acting
    def command(self, k: int, left: float, right: float) -> None:
        steps = (steps_of(left), steps_of(right))
        self.wheels[k] = (left, right)
        if steps == self.sent[k]:
            return
        self.hw.robots[k].drive(*steps)
        self.sent[k] = steps
        self.record(
            {
                "type": "command",
                "t": round(self.hw.clock.now(), 3),
                "robot": self.ids[k],
                "left": steps[0],
                "right": steps[1],
            }
        )

    def stop_all(self, why: str) -> None:
        """Stop every robot and pump; each failure is logged, none raised."""
        for k, r in enumerate(self.hw.robots):
            try:
                r.stop()
                self.sent[k], self.wheels[k] = (0, 0), (0.0, 0.0)
            except RobotError as exc:
                self.record(
                    {
                        "type": "event",
                        "event": "stop failed",
                        "robot": self.ids[k],
                        "error": str(exc),
                    }
                )
        for p in self.hw.pumps:
            with contextlib.suppress(PumpError):
                p.stop()
        self.record({"type": "stop", "t": round(self.hw.clock.now(), 3), "why": why})

    def hold(self, k: int) -> None:
        """A robot that has arrived waits, backing away (facing the insect) from an insect
        nearer than ``retreat_mm``, as the simulator's does; else it stays stopped."""
        pose, insect, sp = self.robot_pose[k], self.insect, self.sp
        if pose is None or insect is None:
            self.command(k, 0.0, 0.0)
            return
        others = tuple(
            (p[0], p[1]) for j, p in enumerate(self.robot_pose) if j != k and p is not None
        )
        params = self.hw.params
        if sp.retreat_mm is not None:
            params = replace(params, robot=replace(params.robot, retreat_mm=sp.retreat_mm))
        back = retreat_point(
            pose, insect, self.hw.arena, params, self.walls, sp.lookahead_s, others
        )
        if back is None:
            self.command(k, *limit(0.0, 0.0, self.wheels[k], sp.tick_s, self.hw.limits))
        else:
            self.command(
                k,
                *wheel_speeds(pose, back, self.wheels[k], sp.tick_s, self.hw.limits, reverse=True),
            )

    def too_near(self, k: int) -> bool:
        """Whether the insect is nearer robot ``k`` than the retreat distance."""
        pose, insect = self.robot_pose[k], self.insect
        if pose is None or insect is None:
            return False
        reach = self.sp.retreat_mm or self.hw.params.robot.retreat_mm
        return math.hypot(pose[0] - insect[0], pose[1] - insect[1]) < reach

    def near(self) -> bool:
        """Whether the insect is within ``near_mm`` of a robot (frames are then taken every
        tick, whatever the phase: the robot may have to back off, or not drive into it)."""
        if self.insect is None:
            return False
        reach = self.sp.near_mm
        return any(
            p is not None and math.hypot(p[0] - self.insect[0], p[1] - self.insect[1]) < reach
            for p in self.robot_pose
        )

    def tick(self, frame_every: float) -> None:
        """One control step: the clock moves on, the robots' poses are dead-reckoned, and a
        frame is taken if one is due."""
        sp = self.sp
        self.hw.clock.sleep(sp.tick_s)
        for k, p in enumerate(self.robot_pose):
            if p is not None:
                self.robot_pose[k] = integrate(
                    p, *self.wheels[k], sp.tick_s, self.hw.limits.axle_mm
                )
        t = self.hw.clock.now()
        due = min(frame_every, self.sp.drive_frame_s) if self.near() else frame_every
        if any(m is not None for m in self.missed):
            due = 0.0  # a body missed: look every tick until it is found or the bound passes
        if t - self.last_frame_t >= due - 1e-9:
            self.look()
        self.check()
        self.view(sp.tick_s)

    def view(self, dt_s: float) -> None:
        """Chapter 6: one on-board frame, its reading kept (or None), the servos moved toward
        the insect by at most ``dt_s`` of their rate; logged as a ``view``."""
        onboard = self.hw.onboard
        if onboard is None or not self.mode.onboard:
            return
        pose = self.robot_pose[0]
        turned = 0.0
        if pose is not None and self.view_heading is not None:
            turned = (pose[2] - self.view_heading + 180.0) % 360.0 - 180.0
        self.view_heading = None if pose is None else pose[2]
        v = onboard.view(dt_s, turned)
        self.reading = v.reading
        rec: dict[str, Any] = {"type": "view", "t": round(self.hw.clock.now(), 3),
                               "pointing": [round(a, 2) for a in v.pointing]}  # fmt: skip
        if v.reading is not None:
            rec["camera"] = {"azimuth": round(v.reading[0], 3), "elevation": round(v.reading[1], 3)}
        else:
            rec["lost"] = v.why
        if self.hw.truth is not None:
            rec["truth"] = self.hw.truth()
        self.record(rec)

    def acquire(self) -> None:
        """Frames until every body is tracked (robots stopped), or :class:`Stop` after ``lost_s``."""
        t0 = self.hw.clock.now()
        if self.last_frame_t < t0:
            self.look()
        while self.insect_seen < t0 or min(self.robot_seen) < t0:
            if self.hw.clock.now() - t0 > self.sp.lost_s:
                unseen = ["the insect"] if self.insect_seen < t0 else []
                unseen += [
                    f"robot {i}" for i, s in zip(self.ids, self.robot_seen, strict=True) if s < t0
                ]
                raise Stop(f"{' and '.join(unseen)} not found in {self.sp.lost_s:g} s of frames")
            self.hw.clock.sleep(self.sp.tick_s)
            self.look()

    def observation(self, spray: dict[str, Any] | None) -> dict[str, Any]:
        poses = [p for p in self.robot_pose if p is not None]
        if self.insect is None or len(poses) != len(self.ids):
            raise Stop("no pose to observe")
        robots = [{"id": i, **_pose_dict(p)} for i, p in zip(self.ids, poses, strict=True)]
        msg: dict[str, Any] = {"type": "observation", "t": round(self.hw.clock.now(), 3)}
        if self.mode.onboard:  # chapter 6: the robot's own camera, not the overhead insect
            self.view(0.0)
            msg["robots"] = robots
            r = self.reading
            msg["camera"] = (
                None if r is None else {"azimuth": round(r[0], 3), "elevation": round(r[1], 3)}
            )
            return msg
        msg["insect"], msg["robots"] = _pose_dict(self.insect), robots
        if spray is not None:
            msg["spray_start"] = spray
        return msg

    def search(self, actions: list[dict[str, Any]]) -> None:
        """Chapter 6's ``search`` reply (as :func:`briq.sim.ch6.run_search`): the camera to
        azimuth 0 and the commanded elevation, the robot turned in place to the heading
        (``face_timeout_s`` at most), then ``settle_s`` stopped. The servos keep tracking
        an insect they see meanwhile."""
        hw, sp, lim = self.hw, self.sp, self.hw.limits
        try:
            entry = actions[0]
            heading = float(entry["heading"])
            elevation = float(entry["camera"]["elevation"])
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise Stop(f"the controller's search reply is not usable ({exc!r})") from None
        if not (math.isfinite(heading) and math.isfinite(elevation)):
            raise Stop(f"the controller's search reply is not finite: {entry!r}")
        if hw.onboard is not None:
            hw.onboard.point((0.0, elevation))
        a = math.radians(heading)
        t0 = hw.clock.now()
        while hw.clock.now() - t0 < sp.face_timeout_s:
            pose = self.robot_pose[0]
            if pose is None:
                raise Stop("no robot pose")
            ahead = (pose[0] + 1000.0 * math.cos(a), pose[1] + 1000.0 * math.sin(a))
            speeds = face_speeds(pose, ahead, self.wheels[0], sp.tick_s, lim)
            if speeds == (0.0, 0.0):
                break
            self.command(0, *speeds)
            self.tick(sp.drive_frame_s)
        self.command(0, 0.0, 0.0)
        t1 = hw.clock.now()
        while hw.clock.now() < t1 + sp.settle_s - 1e-9:
            self.hold(0)
            self.tick(sp.wait_frame_s)

    def iterate(self, actions: list[dict[str, Any]]) -> dict[str, Any] | None:
        """Drive, spray, wait (module docstring); the spray's poses, or None if the insect
        reached a goal or restricted cell first."""
        hw, sp, lim = self.hw, self.sp, self.hw.limits
        n = len(self.ids)
        by_id = {a.get("robot"): a for a in actions}
        insect0 = self.insect
        if insect0 is None:
            raise Stop("no insect pose")
        offsets: list[tuple[float, float] | None] = []
        sprays: list[bool] = []
        for rid in self.ids:
            a = by_id.get(rid)
            if a is None:
                offsets.append(None)
                sprays.append(False)
                continue
            why = target_problem(a.get("target"), hw.arena)
            if why is not None:
                raise Stop(why)
            tx, ty = float(a["target"]["x"]), float(a["target"]["y"])
            offsets.append((tx - insect0[0], ty - insect0[1]))
            sprays.append(bool(a.get("spray", True)))
        phase = ["drive" if offsets[k] is not None else "done" for k in range(n)]
        t_start = hw.clock.now()
        t_face = [math.inf] * n
        while True:
            where = None if self.insect is None else cell_end(*self.insect[:2], hw.arena)
            if where is not None:
                self.stop_all(f"the insect entered a {where} cell")
                return None
            now = hw.clock.now()
            if all(p == "done" for p in phase) or now - t_start >= sp.travel_timeout_s:
                break
            insect = self.insect
            if insect is None:
                raise Stop("no insect pose")
            bug = Insect(insect[0], insect[1], insect[2], 0, 0.0, 1.0, 0.0, 0.0)
            for k in range(n):
                pose = self.robot_pose[k]
                if pose is None or phase[k] == "done":
                    self.hold(k)
                    continue
                others = tuple(
                    (p[0], p[1]) for j, p in enumerate(self.robot_pose) if j != k and p is not None
                )
                if phase[k] == "drive" and self.too_near(k):
                    self.hold(k)  # first back off an insect this near: turning here would hit it
                elif phase[k] == "drive":
                    ox, oy = offsets[k] or (0.0, 0.0)
                    tgt = reachable_target(
                        bug, (insect[0] + ox, insect[1] + oy), hw.arena, hw.params, self.walls
                    )
                    if math.hypot(tgt[0] - pose[0], tgt[1] - pose[1]) <= lim.arrive_mm:
                        phase[k], t_face[k] = "face", now
                    else:
                        c = carrot(
                            pose,
                            tgt,
                            insect,
                            hw.arena,
                            hw.params,
                            self.walls,
                            sp.lookahead_s,
                            others,
                        )
                        if c is None:  # the way is blocked (the insect, another robot): wait
                            speeds = limit(0.0, 0.0, self.wheels[k], sp.tick_s, lim)
                        else:
                            speeds = wheel_speeds(pose, c, self.wheels[k], sp.tick_s, lim)
                        self.command(k, *speeds)
                if phase[k] == "face":
                    speeds = face_speeds(
                        pose, (insect[0], insect[1]), self.wheels[k], sp.tick_s, lim
                    )
                    if speeds == (0.0, 0.0) or now - t_face[k] >= sp.face_timeout_s:
                        phase[k] = "done"
                        speeds = (0.0, 0.0)
                    self.command(k, *speeds)
            self.tick(sp.drive_frame_s)
        for k in range(n):
            self.command(k, 0.0, 0.0)
        # spray: every robot at once, t_s the pump's answer
        self.look()
        for k in range(n):
            if sprays[k]:
                try:
                    hw.pumps[k].spray(sp.spray_s)
                except PumpError as exc:
                    raise Stop(f"the pump: {exc}") from None
                self.record(
                    {
                        "type": "spray",
                        "t": round(hw.clock.now(), 3),
                        "robot": self.ids[k],
                        "spray_s": sp.spray_s,
                    }
                )
        t_s = hw.clock.now()
        self.actions += 1
        poses = [p for p in self.robot_pose if p is not None]
        if self.insect is None or len(poses) != n:
            raise Stop("no pose at the spray")
        spray = {
            "t": round(t_s, 3),
            "insect": _pose_dict(self.insect),
            "robots": [
                {"id": i, "x": round(p[0], 2), "y": round(p[1], 2)}
                for i, p in zip(self.ids, poses, strict=True)
            ],
        }
        react_s = self.mode.react_s
        if react_s is None:
            react_s = hw.params.robot.react_s if sp.react_s is None else sp.react_s
        while hw.clock.now() < t_s + react_s - 1e-9:
            for k in range(n):
                self.hold(k)
            self.tick(sp.wait_frame_s)
            if self.insect is not None and cell_end(*self.insect[:2], hw.arena) is not None:
                return spray
        return spray


def run(hw: Hardware, brain: Ask, sp: ShimParams, record: Record) -> tuple[int, str]:
    """The shim's episodes (module docstring): returns (exit code, what ended the run)."""
    shim: Shim | None = None
    try:
        hello = brain.ask({"type": "hello"})
        record({"type": "line", "in": {"type": "hello"}, "out": hello})
        mode = hello.get("mode")
        why = refusal(hello, hw)
        if why is not None:
            record({"type": "refused", "why": why})
            return 2, why
        spec = MODES[str(mode)]
        n = spec.robots
        ids = tuple(f"epuck{k + 1}" for k in range(n))
        shim = Shim(hw, brain, sp, record, ids, spec)
        done = 0
        for episode in range(sp.episodes):
            if sp.iterations is not None and shim.actions >= sp.iterations:
                break
            if episode and sp.between_s > 0.0:
                record({"type": "pause", "t": round(hw.clock.now(), 3), "seconds": sp.between_s})
                hw.clock.sleep(sp.between_s)
            if hw.reset is not None:
                hw.reset()
            shim.memory, shim.path = Memory(), []
            shim.robot_pose = [None] * n
            shim.robot_seen = [-math.inf] * n
            shim.insect, shim.insect_seen = None, -math.inf
            shim.missed = [None] * (n + 1)
            shim.view_heading, shim.reading = None, None
            _episode(shim, episode, record)
            done += 1
        return 0, f"{done} episode(s) done" + (
            f", {shim.actions} action(s)" if sp.iterations is not None else ""
        )
    except ControllerGone as exc:
        if shim is not None:
            shim.stop_all(f"controller: {exc}")
        else:
            record({"type": "stop", "why": f"controller: {exc}"})
        return 1, f"controller: {exc}"
    except KeyboardInterrupt:
        if shim is not None:
            shim.stop_all("operator stop (Ctrl-C)")
            with contextlib.suppress(ControllerGone):
                brain.ask({"type": "episode_end", "result": "aborted", "reason": "operator stop"})
        return 130, "operator stop (Ctrl-C)"
    except (RobotError, ServoError) as exc:
        part = "servos" if isinstance(exc, ServoError) else "robot"
        if shim is not None:
            shim.stop_all(f"{part}: {exc}")
            with contextlib.suppress(ControllerGone):
                brain.ask(
                    {"type": "episode_end", "result": "aborted", "reason": f"{part} not answering"}
                )
        return 1, f"{part}: {exc}"


def refusal(hello: dict[str, Any], hw: Hardware) -> str | None:
    """Why the shim cannot drive the controller that said ``hello`` on ``hw``, or None: its
    mode (:data:`MODES`), its number of robots, its arena or track, an on-board camera."""
    mode = hello.get("mode")
    if hello.get("type") != "hello" or mode not in MODES:
        return f"the controller runs mode {mode!r}; briq hw run drives {', '.join(MODES)}"
    spec = MODES[str(mode)]
    n = spec.robots
    if len(hw.robots) != n or len(hw.pumps) != n:
        return f"mode {mode} drives {n} robot(s), {len(hw.robots)} given (with {len(hw.pumps)} pump(s))"
    for key in ("arena", "track"):
        place = hello.get(key, {})
        if isinstance(place, dict) and place.get("name") not in (None, hw.arena.name):
            return (
                f"the controller runs {key} {place.get('name')!r}, the shim {hw.arena.name!r}"
                f" (give --arena {place.get('name')})"
            )
    if spec.onboard and hw.onboard is None:
        return f"mode {mode} sees the insect through the robot's own camera: give --servo and --onboard-camera"
    return None


def _search_cycle(sp: ShimParams) -> int:
    if sp.search_cycle is not None:
        return sp.search_cycle
    from briq.tasks.ch6 import load_ch6_params, search_cycle

    return search_cycle(load_ch6_params())


def _episode(shim: Shim, episode: int, record: Record) -> None:
    hw, brain = shim.hw, shim.brain
    t0 = hw.clock.now()
    spray: dict[str, Any] | None = None
    refused = 0
    iterations = 0
    searches = 0  # in a row, since the insect was last seen
    try:
        while True:
            if shim.sp.iterations is not None and shim.actions >= shim.sp.iterations:
                raise Stop(BUDGET, "aborted")
            limit_s = shim.sp.max_episode_s or shim.mode.max_episode_s
            if limit_s is not None and hw.clock.now() - t0 >= limit_s:
                raise Stop("time-out", stop_result("time-out"))
            shim.acquire()
            msg = shim.observation(spray)
            reply = brain.ask(msg)
            record({"type": "line", "t": msg["t"], "in": msg, "out": reply})
            step = {"type": "step", "episode": episode, "iteration": iterations, "path": shim.path,
                    "reply": reply}  # fmt: skip
            poses = [[r["x"], r["y"]] for r in msg.get("robots", [])]
            if poses:  # the robots where they decided, as the simulator's step lines have them
                step.update(robot=poses[0], others=poses[1:])
            record(step)
            shim.path = shim.path[-1:]
            kind = reply.get("type")
            if kind == "error":
                refused += 1
                if refused >= shim.sp.max_refused:
                    raise Stop(
                        f"the controller refused {refused} lines in a row: {reply.get('error')}"
                    )
                spray = None
                shim.tick(0.0)
                continue
            refused = 0
            if kind == "episode_end":
                record({"type": "episode", "episode": episode, "result": reply.get("result"),
                        "reason": reply.get("reason"), "iterations": reply.get("iterations", iterations),
                        "lap_s": round(hw.clock.now() - t0, 3), "ended_by": "briq"})  # fmt: skip
                shim.stop_all(
                    f"episode {episode} ended by the controller: {reply.get('result')} ({reply.get('reason')})"
                )
                return
            actions = reply.get("actions")
            if kind == "search" and shim.mode.onboard and isinstance(actions, list):
                searches += 1
                if searches > _search_cycle(shim.sp):  # a whole search cycle without a sighting
                    raise Stop("lost", stop_result("lost"))
                shim.search(actions)
                spray = None
                continue
            searches = 0
            if kind != "actions" or not isinstance(actions, list):
                raise Stop(f"the controller's reply is no actions: {str(reply)[:120]}")
            iterations += 1
            spray = shim.iterate(actions)
    except Stop as stop:
        shim.stop_all(stop.why)
        end = brain.ask({"type": "episode_end", "result": stop.result, "reason": stop.why})
        record(
            {
                "type": "line",
                "in": {"type": "episode_end", "result": stop.result, "reason": stop.why},
                "out": end,
            }
        )
        record({"type": "episode", "episode": episode, "result": stop.result, "reason": stop.why,
                "iterations": end.get("iterations", iterations), "lap_s": round(hw.clock.now() - t0, 3),
                "ended_by": "shim"})  # fmt: skip
