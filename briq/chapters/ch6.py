"""Chapter 6: one robot with a camera on two servos learns, in two levels, to lead the
insect along a trajectory on ``track_ch6`` (mode ``ch6``).

The chapter is :data:`CH6`; its pieces live in their rooms: the task's geometry and
numbers (:mod:`briq.tasks.ch6`, ``briq/data/ch6.toml``), the hierarchical learner
(:mod:`briq.agents.hierarchical`), the track and the camera world (:mod:`briq.sim.ch6`).

What chapter 6 changes in the protocol (docs/protocol.md, "Mode ch6"):

- an ``observation`` carries the robot's pose (with its heading, required) and, in
  place of the insect, what the on-board camera reports: ``"camera": {"azimuth":
  deg, "elevation": deg, "contour": [[x, y], ...]}`` when it sees the insect (the
  contour optional, at least 8 points), ``"camera": null`` (or no ``camera``) when
  it does not;
- the reply is ``actions`` (go to ``target`` and spray; the chosen motion, cell,
  behaviour state and goal; with ``--explain``, ``values``: the behaviour level's
  value sums per state after this choice, Fig. 6.5-(a)) or ``search`` (turn to ``heading`` and tilt the camera
  to ``elevation`` at azimuth 0, do not spray);
- the robot and the floor point the camera sees must lie on the platform, and ``t``
  must not go back within an episode (chapter 4's
  :func:`~briq.tasks.observation.check_on_platform`, :func:`~briq.tasks.observation.check_time`).

``hello``, ``episode_end``, the robot id, the ``id`` echo and the update count are
:func:`briq.protocol.handle`'s, as in every mode.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from briq.agents.common import MAX_COUNT, count
from briq.agents.hierarchical import (
    HierConfig,
    HierState,
    HierStateError,
    behavior_value_sums,
    end_hier_episode,
    hier_from_dict,
    hier_step,
    hier_to_dict,
    init_hier,
    sighted_xy,
)
from briq.codec import is_finite_number, show
from briq.geometry.camera import CameraError
from briq.geometry.contour import ContourError
from briq.geometry.track import SHIPPED_TRACKS, Track, TrackError, load_track
from briq.geometry.trajectory import TrajectoryError
from briq.protocol.chapter import ChapterError, Setup
from briq.protocol.controller import ControllerParams
from briq.protocol.messages import (
    EpisodeEnd,
    ProtocolError,
    identifier,
    mapping,
    message_id,
    message_to_dict,
    number,
)
from briq.protocol.replies import episode_end_reply, hello_reply, parse_reply
from briq.tasks.ch6 import (
    MOTIONS,
    N_BEHAVIOR_STATES,
    N_CELLS,
    Act,
    Ch6Error,
    Ch6Observation,
    Ch6ObservationMsg,
    Sighting,
    ch6_params_from_dict,
    load_ch6_params,
)
from briq.tasks.observation import ObservationError, check_on_platform, check_time

if TYPE_CHECKING:
    from briq.sim.ch6 import CameraStage


@dataclass(frozen=True, slots=True)
class Ch6Config:
    """Mode ch6's config: the learner's (its numbers and the trajectory) and the track.

    With ``learn`` false the same agent learns nothing (α = 0, ε = 1 at both levels, the
    success counts forgotten at every step: random motions and random walks over the
    cells): :mod:`briq.experiments_ch6`'s baseline.
    """

    hier: HierConfig
    track: Track
    learn: bool = True


def learning_off(cfg: HierConfig) -> HierConfig:
    """The learner with learning off: α = 0, ε = 1 at both levels (the success counts are
    forgotten by :meth:`Ch6Chapter.observe`)."""
    p = replace(cfg.params, alpha=0.0, epsilon_behavior=1.0, epsilon_action=1.0)
    return HierConfig(p, cfg.trajectory, cfg.closed)


@dataclass(frozen=True, slots=True)
class Ch6Brain:
    """The learner, the last observation's time in this episode (None until its first:
    an episode is in progress once it is not None) and the episodes the shim ended."""

    hier: HierState
    t: float | None = None
    episodes: int = 0


def _contour(raw: Any) -> tuple[tuple[float, float], ...]:
    where = "observation.camera.contour"
    if not isinstance(raw, list):
        raise ProtocolError(f"{where}: expected a list of [x, y], got {show(raw)}")
    out = []
    for i, p in enumerate(raw):
        if not (isinstance(p, list) and len(p) == 2):
            raise ProtocolError(f"{where}[{i}]: expected [x, y], got {show(p)}")
        x, y = p
        if type(x) is not float or type(y) is not float:  # the codec yields finite floats
            x, y = number(f"{where}[{i}]", {"x": x}, "x"), number(f"{where}[{i}]", {"y": y}, "y")
        out.append((x, y))
    return tuple(out)


def parse_ch6_observation(obj: Mapping[str, Any]) -> Ch6ObservationMsg:
    """An ``observation`` object of mode ch6 → :class:`Ch6ObservationMsg` (module docstring)."""
    msg_id = message_id(obj)
    t = number("observation", obj, "t")
    robots = obj.get("robots")
    if not isinstance(robots, list) or len(robots) != 1:
        raise ProtocolError(
            f"observation.robots: mode ch6 drives 1 robot, expected [{{id, x, y, heading}}], got {show(robots)}"
        )
    r = mapping("observation.robots[0]", robots[0])
    if "id" not in r:
        raise ProtocolError("observation.robots[0].id: missing (expected a string or a number)")
    rid = identifier("observation.robots[0].id", r["id"])
    x, y, heading = (number("observation.robots[0]", r, k) for k in ("x", "y", "heading"))
    cam = obj.get("camera")
    sighting = None
    if cam is not None:
        c = mapping("observation.camera", cam)
        contour = _contour(c["contour"]) if c.get("contour") is not None else None
        sighting = Sighting(
            number("observation.camera", c, "azimuth"),
            number("observation.camera", c, "elevation"),
            contour,
        )
    if "insect" in obj:
        raise ProtocolError(
            "observation.insect: mode ch6 sees the insect through the camera only (send camera)"
        )
    return Ch6ObservationMsg(Ch6Observation(t, (x, y, heading), sighting), (rid,), msg_id)


def ch6_config(setup: Setup) -> Ch6Config:
    """The track (``setup.arena``; None means ``track_ch6``) and ``briq/data/ch6.toml``
    overridden by ``setup.config``; a ChapterError names the problem (and the file)."""
    if setup.rulebase is not None:
        raise ChapterError(f"--rulebase: mode ch6 has no rule base, got {setup.rulebase!r}")
    try:
        track = load_track(setup.arena or SHIPPED_TRACKS[0])
    except TrackError as exc:
        raise ChapterError(str(exc)) from None
    where = f"{setup.config_source}: " if setup.config is not None else ""
    params = load_ch6_params()
    try:
        if setup.config is not None:
            params = ch6_params_from_dict(setup.config, params)
        hier = HierConfig(params, track.points, track.closed)
    except (Ch6Error, ValueError) as exc:  # near_mm against m_mm is checked with the track
        raise ChapterError(f"{where}{exc}") from None
    return Ch6Config(hier, track)


def ch6_brain_from(saved: Mapping[str, Any], config: HierConfig) -> Ch6Brain:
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
    return Ch6Brain(hier, None if t is None else float(t), episodes)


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


def check_ch6_reply(obj: Any, size_mm: tuple[float, float]) -> dict[str, Any]:
    """A ch6 controller's reply, checked strictly (``briq sim``): ``hello``, ``episode_end``
    and ``error`` as every mode's (:func:`briq.protocol.parse_reply`); ``actions`` with one
    robot's target (within one platform size of the platform) and spray, its motion, cell
    and behaviour state in range; ``search`` with the heading and the camera's elevation.
    Returns ``obj`` unchanged, or raises ProtocolError naming the field."""
    typ = obj.get("type") if isinstance(obj, dict) else None
    if typ not in ("actions", "search"):
        return parse_reply(obj)
    assert isinstance(obj, dict)
    if "id" in obj and not (isinstance(obj["id"], str) or is_finite_number(obj["id"])):
        raise ProtocolError(f"{typ}.id: expected a string or a number, got {show(obj['id'])}")
    for key in ("updates", "saved_updates"):
        v = obj.get(key, 0)
        if type(v) is not int or not 0 <= v <= 2**53:
            raise ProtocolError(f"{typ}.{key}: expected an integer in [0, 2^53], got {show(v)}")
    actions = obj.get("actions")
    if not (isinstance(actions, list) and len(actions) == 1 and isinstance(actions[0], dict)):
        raise ProtocolError(f"{typ}.actions: expected one action (one robot), got {show(actions)}")
    a, where = actions[0], f"{typ}.actions[0]"
    if "robot" not in a:
        raise ProtocolError(f"{where}.robot: missing")
    counts: dict[str, tuple[Any, int, int]]
    reals: dict[str, Any]
    if typ == "search":
        counts = {"k": (obj.get("k"), 0, 2**53)}
        camera = a["camera"] if isinstance(a.get("camera"), dict) else {}
        reals = {"heading": a.get("heading"), "camera.elevation": camera.get("elevation")}
    else:
        counts = {
            "iteration": (obj.get("iteration"), 0, 2**53),
            "actions[0].motion": (a.get("motion"), 0, len(MOTIONS) - 1),
            "actions[0].cell": (a.get("cell"), 0, N_CELLS - 1),
            "actions[0].behavior_state": (a.get("behavior_state"), 1, N_BEHAVIOR_STATES),
        }
        target = a["target"] if isinstance(a.get("target"), dict) else {}
        reals = {"target.x": target.get("x"), "target.y": target.get("y")}
    spray = typ == "actions"
    for name, (v, lo, hi) in counts.items():
        if type(v) is not int or not lo <= v <= hi:
            raise ProtocolError(f"{typ}.{name}: expected an integer in [{lo}, {hi}], got {show(v)}")
    for name, v in reals.items():
        if not is_finite_number(v) or abs(v) > 1e300:
            raise ProtocolError(f"{where}.{name}: expected a finite number, got {show(v)}")
    if a.get("spray") is not spray:
        raise ProtocolError(
            f"{where}.spray: expected {str(spray).lower()}, got {show(a.get('spray'))}"
        )
    if typ == "search":  # the camera to azimuth 0 and an elevation it can take
        if camera.get("azimuth") != 0:
            raise ProtocolError(
                f"{where}.camera.azimuth: expected 0, got {show(camera.get('azimuth'))}"
            )
        if not 0.0 < float(reals["camera.elevation"]) < 90.0:
            raise ProtocolError(
                f"{where}.camera.elevation: expected a number in (0, 90), got {show(reals['camera.elevation'])}"
            )
    if typ == "actions":
        (w, h), x, y = size_mm, float(reals["target.x"]), float(reals["target.y"])
        if not (-w <= x <= 2 * w and -h <= y <= 2 * h):
            raise ProtocolError(
                f"{where}.target: ({x!r}, {y!r}) is more than the platform's size off the "
                f"[0, {w!r}] x [0, {h!r}] mm platform"
            )
    return obj


def _act_reply(d: Act, robot_id: Any, iterations: int) -> dict[str, Any]:
    entry = {
        "robot": robot_id, "target": {"x": d.target[0], "y": d.target[1]}, "spray": True,
        "motion": d.motion, "motion_name": MOTIONS[d.motion], "cell": d.cell,
        "behavior_state": d.state, "goal": {"x": d.goal[0], "y": d.goal[1]},
        "insect": {"x": d.insect[0], "y": d.insect[1], "heading": d.insect[2]},
    }  # fmt: skip
    return {"type": "actions", "iteration": iterations, "actions": [entry]}


CAMERA_FIELDS = {
    "cam_elevation_deg": "observation.camera.elevation",
    "cam_azimuth_deg": "observation.camera.azimuth",
    "robot_heading_deg": "observation.robots[0].heading",
    "robot_xy": "observation.robots[0]",
}
"""The observation's field behind each argument of eq. 6.1–6.2 (:func:`briq.geometry.camera.insect_xy`)."""


class Ch6Chapter:
    """Chapter 6 behind the protocol's interface (:class:`briq.protocol.chapter.Chapter`)."""

    name: str = "ch6"
    modes: Mapping[str, str] = MappingProxyType(
        {"ch6": "camera, hierarchical learning, trajectory (track_ch6)"}
    )

    def configure(self, mode: str, setup: Setup) -> Ch6Config:
        return ch6_config(setup)

    def n_robots(self, config: Ch6Config) -> int:
        return 1

    def init(self, config: Ch6Config) -> Ch6Brain:
        return Ch6Brain(init_hier())

    def parse_observation(self, config: Ch6Config, obj: Mapping[str, Any]) -> Ch6ObservationMsg:
        return parse_ch6_observation(obj)

    def encode(self, config: Ch6Config, message: Any) -> dict[str, Any]:
        if not isinstance(message, Ch6ObservationMsg):
            return message_to_dict(message)
        obs = message.observation
        x, y, heading = obs.robot
        robot = {"id": message.robot_ids[0], "x": x, "y": y, "heading": heading}
        out: dict[str, Any] = {"type": "observation", "t": obs.t, "robots": [robot]}
        s = obs.sighting
        out["camera"] = None if s is None else {
            "azimuth": s.azimuth_deg, "elevation": s.elevation_deg,
            **({} if s.contour is None else {"contour": [list(p) for p in s.contour]}),
        }  # fmt: skip
        if message.id is not None:
            out["id"] = message.id
        return out

    def check_reply(self, config: Ch6Config, obj: Any) -> dict[str, Any]:
        return check_ch6_reply(obj, config.track.size_mm)

    def stage(
        self, config: Ch6Config, sim: Mapping[str, Any] | None, source: str = "sim-config"
    ) -> CameraStage:
        from briq.sim.ch6 import CameraStage, Ch6SimParams  # where a stage is made (chapters.ch4)
        from briq.sim.model import SimError, sim_params_from_dict

        sp = Ch6SimParams()
        if sim is not None:
            try:
                sp = replace(sp, sim=sim_params_from_dict(sim, sp.sim))
            except SimError as exc:
                raise ChapterError(f"{source}: {exc}") from None
        return CameraStage(config.track, config.hier.params, sp)

    run_length: tuple[int | None, int | None] = (None, 747)  # the thesis' run (§6.4)
    block = 50  # actions per row of the distance table, about Fig. 6.4's blocks

    @property
    def experiments(self) -> Mapping[str, Any]:
        from briq.experiments_ch6 import CH6_DESIGN  # it uses this chapter

        return {"ch6": CH6_DESIGN}

    def keeps(self, record: dict[str, Any]) -> bool:
        return "path" in record  # each action's path, from the loop's records

    def run_report(
        self, mode: str, config: Ch6Config, stage: Any, seed: int, first_episode: int,
        episodes: list[Any], brain: Ch6Brain, kept: list[dict[str, Any]],
    ) -> list[str]:  # fmt: skip
        counts, *table = self.sim_report(config, stage, episodes, kept, None)
        lines = [f"briq run: mode {mode}, track {config.track.name}, seed {seed}, {counts}", *table]
        sums = behavior_value_sums(brain.hier)
        lines.append(
            "behaviour-state value sums (Fig. 6.5-(a)): " + " ".join(f"{v:.2f}" for v in sums)
        )
        return lines

    def sim_report(
        self, config: Ch6Config, stage: Any, episodes: list[Any], kept: list[dict[str, Any]],
        compare: str | None,
    ) -> list[str]:  # fmt: skip
        """The run's counts, then the insect's mean distance to the trajectory per block of
        :attr:`block` actions (Fig. 6.4), from each action's path in the loop's records."""
        from briq.experiments_ch6 import block_distances  # it uses this chapter
        from briq.sim.episode import act_paths

        track, n, block = config.track, sum(e.iterations for e in episodes), self.block
        searches = sum(r["type"] == "step" and r["reply"].get("type") == "search" for r in kept)
        lines = [
            f"{n} iterations, {len(episodes)} episodes, {searches} search commands",
            f"{'iterations':<12}mean distance of the insect's path to the trajectory (mm)",
        ]
        for b, d in enumerate(block_distances(act_paths(kept), track, block)):
            lines.append(f"{b * block + 1:>4}-{min((b + 1) * block, n):<7}{d:.0f}")
        return lines

    thesis_columns: tuple[str, ...] = ()  # Fig. 6.4 is a figure: no column to print beside

    def hello(self, params: ControllerParams, brain: Ch6Brain) -> dict[str, Any]:
        track, hier = params.config.track, params.config.hier
        return hello_reply(
            params.mode, None, brain.episodes, params.seed, None,
            iterations=brain.hier.iterations,
            track={"name": track.name, "size_mm": list(track.size_mm), "closed": hier.closed,
                   "points": [list(p) for p in hier.trajectory]},
        )  # fmt: skip

    def in_progress(self, brain: Ch6Brain) -> bool:
        return brain.t is not None  # an observation was taken since the last end

    def episode(self, brain: Ch6Brain) -> int:
        return brain.episodes

    def end(
        self, params: ControllerParams, brain: Ch6Brain, msg: EpisodeEnd, robot_ids: Any
    ) -> tuple[Ch6Brain, dict[str, Any]]:
        reply = episode_end_reply(
            msg.result, msg.reason, brain.episodes, brain.hier.iterations, msg.id, True
        )
        try:
            hier = end_hier_episode(params.config.hier, brain.hier, msg.result)
        except Ch6Error as exc:  # a state file whose learner shows no observation since its start
            raise ProtocolError(f"episode_end: {exc}") from None
        return Ch6Brain(hier, None, brain.episodes + 1), reply

    def observe(
        self,
        params: ControllerParams,
        brain: Ch6Brain,
        msg: Ch6ObservationMsg,
        rng: np.random.Generator,
    ) -> tuple[Ch6Brain, dict[str, Any]]:
        config, obs = params.config, msg.observation
        size = config.track.size_mm
        check_on_platform("robot", (obs.robot[0], obs.robot[1]), size)
        check_time(obs.t, brain.t)
        try:
            s = obs.sighting
            if s is not None:
                try:
                    check_on_platform("insect", sighted_xy(config.hier.params, obs.robot, s), size)
                except (
                    ObservationError
                ) as exc:  # a reading off the track: refused, never "not seen"
                    raise ProtocolError(
                        f"observation.camera (azimuth {s.azimuth_deg!r}, elevation {s.elevation_deg!r}): {exc}"
                    ) from None
            if config.learn:
                hier, d = hier_step(config.hier, brain.hier, obs, rng)
            else:
                hier, d = hier_step(learning_off(config.hier), brain.hier, obs, rng)
                zeros = init_hier()
                hier = replace(hier, tries=zeros.tries, successes=zeros.successes)
        except CameraError as exc:  # the reading outside eq. 6.1–6.2's domain: its field named
            field = CAMERA_FIELDS.get(exc.param or "")
            raise ProtocolError(
                f"observation: {exc}" if field is None else f"{field}: {exc.problem}"
            ) from None
        except (Ch6Error, ContourError, TrajectoryError) as exc:
            raise ProtocolError(f"observation: {exc}") from None
        new = replace(brain, hier=hier, t=obs.t)
        rid = msg.robot_ids[0]
        if isinstance(d, Act):
            reply = _act_reply(d, rid, hier.iterations)
            if params.explain:  # the behaviour level after this choice (Fig. 6.5-(a))
                reply["values"] = list(behavior_value_sums(hier))
            return new, reply
        c = d.command
        entry = {"robot": rid, "heading": c.heading_deg,
                 "camera": {"azimuth": 0.0, "elevation": c.elevation_deg}, "spray": False}  # fmt: skip
        return new, {"type": "search", "k": d.k, "actions": [entry]}

    def learner_to_dict(self, config: Ch6Config, brain: Ch6Brain) -> dict[str, Any]:
        return hier_to_dict(brain.hier, config.hier)

    def state_fields(self, brain: Ch6Brain) -> dict[str, Any]:
        return {"t": brain.t, "episodes": brain.episodes}

    def from_saved(self, config: Ch6Config, saved: Mapping[str, Any]) -> Ch6Brain:
        return ch6_brain_from(saved, config.hier)

    def migrate(self, saved: Mapping[str, Any]) -> Mapping[str, Any]:
        return migrate_ch6_state(saved)

    def conflicts(self, config: Ch6Config, saved: Mapping[str, Any]) -> list[str]:
        return []  # the learner's own check refuses other parameters or another trajectory

    def saved_config(self, mode: str, saved: Mapping[str, Any]) -> Ch6Config:
        """The shipped track and parameters, overridden by those the learner saved."""
        learned = saved.get("learner")
        params = learned.get("params") if isinstance(learned, dict) else None
        if not isinstance(params, dict):
            raise ChapterError("the learner holds no parameters")
        config = ch6_config(Setup(config=params, config_source="learner.params"))
        trajectory = learned.get("trajectory") if isinstance(learned, dict) else None
        closed = learned.get("closed") if isinstance(learned, dict) else None
        try:
            points = tuple((float(p[0]), float(p[1])) for p in trajectory or ())
            hier = HierConfig(config.hier.params, points, bool(closed))
        except (TypeError, ValueError, IndexError) as exc:
            raise ChapterError(f"learner.trajectory: {exc}") from None
        return Ch6Config(hier, config.track)

    def summary(self, config: Ch6Config, brain: Ch6Brain) -> dict[str, Any]:
        h = brain.hier
        shipped = config.hier.trajectory == config.track.points
        return {
            "track": config.track.name if shipped else None,  # None: another trajectory
            "trajectory_points": len(config.hier.trajectory),
            "episodes": brain.episodes,
            "episode_in_progress": self.in_progress(brain),
            "iterations": h.iterations,
            "searches": h.searches,
            "value_sums": list(behavior_value_sums(h)),
            "best_motion": [
                None if not row.any() else MOTIONS[int(np.argmax(row))] for row in h.q_behavior
            ],
            "tries": [sum(r) for r in h.tries],
            "successes": [sum(r) for r in h.successes],
        }

    def summary_lines(self, s: Mapping[str, Any]) -> list[str]:
        motions = ", ".join(
            f"{m} {k}/{n}" for m, k, n in zip(MOTIONS, s["successes"], s["tries"], strict=True)
        )
        return [
            f"state file {s['file']}",
            f"mode {s['mode']}, track {s['track'] or 'of another trajectory'} "
            f"({s['trajectory_points']} points), seed {s['seed']}",
            f"episodes {s['episodes']}" + (" (one in progress)" if s["episode_in_progress"] else "")
            + f"; {s['iterations']} iterations, {s['searches']} search commands, {s['updates']} updates",
            "behaviour-state value sums (Fig. 6.5-(a)): " + " ".join(f"{v:.2f}" for v in s["value_sums"]),
            "best motion per behaviour state (. = never): "
            + " ".join("." if m is None else m for m in s["best_motion"]),
            f"motions done / tried: {motions}",
        ]  # fmt: skip


CH6 = Ch6Chapter()
"""Chapter 6 (mode ``ch6``)."""
