"""A chapter of briq defined outside briq (#22): the proof that a new chapter is one module.

Mode ``toy``: a robot faces a lamp that is on (1) or off (0) and learns to press the
button that matches it. Its table is 2 × 2 (lamp × button), a one-step Q-learning
update (reward 1 for the matching button, else 0), ε-greedy choice; an episode is
``steps`` presses, which the chapter ends itself (``ended_by: briq``).

An observation is ``{"type": "observation", "t": s, "robots": [{"id": ...}], "lamp":
0 | 1}``; the reply is ``actions`` with the button pressed. The simulator's stage
(:class:`LampStage`) flips the lamp at random between presses. Registered through the
entry-point group ``briq.chapters`` (``toy_chapter-0.1.dist-info/entry_points.txt``
beside this package), it is served by ``briq step``, ``briq state show`` and ``briq
sim`` with no line of briq changed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from briq.codec import is_finite_number, show
from briq.geometry.arena import Arena
from briq.protocol import ChapterError, ProtocolError, Setup, parse_reply
from briq.protocol.messages import identifier, mapping, message_id, message_to_dict, number
from briq.protocol.replies import episode_end_reply, hello_reply
from briq.sim.episode import Campaign, enter_episode
from briq.sim.model import REST, Insect, Robot, SimParams
from briq.sim.world import World

SCHEMA = "toy.lamp/1"
LAMP = Arena(
    name="lamp", size_mm=(100.0, 100.0), grid=(1, 1),
    walls=((0.0, 0.0, 100.0, 0.0), (100.0, 0.0, 100.0, 100.0), (100.0, 100.0, 0.0, 100.0),
           (0.0, 100.0, 0.0, 0.0)),
    restricted=frozenset(), goal=frozenset(), subgoals=(), transitions=(), start_area=1,
    insect_start=(50.0, 50.0, 0.0), robot_start=(20.0, 50.0, 0.0),
)  # fmt: skip
"""The toy's platform: a box round the lamp (the simulator's loop wants an arena)."""


@dataclass(frozen=True, slots=True)
class ToyConfig:
    alpha: float = 0.5
    epsilon: float = 0.1
    steps: int = 4


@dataclass(frozen=True, slots=True)
class ToyBrain:
    q: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))
    episode: int = 0
    presses: int = 0  # in this episode
    pending: tuple[int, int] | None = None  # (lamp, button) of the last press
    t: float | None = None  # the last observation's time in this episode


@dataclass(frozen=True, slots=True)
class LampObservation:
    t: float
    lamp: int
    robot_ids: tuple[Any, ...]
    id: Any = None


def _config(raw: Any, source: str) -> ToyConfig:
    if raw is None:
        return ToyConfig()
    if not isinstance(raw, Mapping):
        raise ChapterError(f"{source}: expected a table")
    problems = [f"unknown field {k!r}" for k in raw if k not in ("alpha", "epsilon", "steps")]
    for key in ("alpha", "epsilon"):
        v = raw.get(key, 0.5)
        if not is_finite_number(v) or not 0.0 <= v <= 1.0:
            problems.append(f"{key} must be in [0, 1], got {show(v)}")
    steps = raw.get("steps", 4)
    if type(steps) is not int or not 1 <= steps <= 1000:
        problems.append(f"steps must be an integer in [1, 1000], got {show(steps)}")
    if problems:
        raise ChapterError(f"{source}: " + "; ".join(problems))
    return ToyConfig(float(raw.get("alpha", 0.5)), float(raw.get("epsilon", 0.1)), steps)


def _reply_actions(brain: ToyBrain, robot: Any, button: int) -> dict[str, Any]:
    return {"type": "actions", "episode": brain.episode, "iteration": brain.presses,
            "actions": [{"robot": robot, "button": button}]}  # fmt: skip


@dataclass(frozen=True, slots=True)
class LampRun:
    """The lamp stage's episode under way (the loop's Run)."""

    episode: int
    insect_no: int
    reactivity: float
    campaign: Campaign
    world: World  # only its clock and the pool's habituation matter here
    t0: float
    lamp: int
    path: tuple[tuple[float, float], ...] = ()
    iterations: int = 0
    stop: str | None = None


@dataclass(frozen=True, slots=True)
class LampStage:
    """The toy's world: the lamp flips with probability ``flip`` between presses, a press
    takes a second, an episode times out after ``limit`` presses."""

    flip: float = 0.3
    limit: int = 50
    params: SimParams = SimParams()  # noqa: RUF009 (frozen): the insect pool's, the clock's
    ends_at_once: tuple[str, ...] = ("time-out",)
    arena: Arena = LAMP

    def begin(
        self, campaign: Campaign, episode: int, t0: float, rng: np.random.Generator
    ) -> LampRun:
        campaign, k, react = enter_episode(campaign, episode, self.params, rng)
        clock = Insect(50.0, 50.0, 0.0, REST, 0.0, react, campaign.habituation, t0)
        world = World(clock, Robot(20.0, 50.0, 0.0), (), t0)
        return LampRun(episode, k, react, campaign, world, t0, int(rng.integers(2)))

    def observe(self, run: LampRun, rng: np.random.Generator) -> tuple[LampRun, LampObservation]:
        return run, LampObservation(run.world.insect.t, run.lamp, ("hand",))

    def step_record(self, run: LampRun, reply: dict[str, Any]) -> dict[str, Any]:
        return {"type": "step", "episode": run.episode, "insect_no": run.insect_no,
                "t": run.world.insect.t, "lamp": run.lamp, "reply": reply}  # fmt: skip

    def acts(self, reply: dict[str, Any]) -> bool:
        return reply.get("type") == "actions"

    def header(self) -> dict[str, Any]:
        return {}

    def judge(self, run: LampRun, result: str, reason: str) -> str | None:
        return None  # the lamp has no goal: the toy's controller ends its episodes itself

    def act(self, run: LampRun, reply: dict[str, Any], rng: np.random.Generator) -> LampRun:
        clock = run.world.insect
        world = run.world._replace(insect=clock._replace(t=clock.t + 1.0))
        lamp = 1 - run.lamp if rng.random() < self.flip else run.lamp
        n = run.iterations + 1
        return replace(run, world=world, lamp=lamp, iterations=n,
                       stop="time-out" if n >= self.limit else None)  # fmt: skip


@dataclass(frozen=True, slots=True)
class LampExperiment:
    """``briq experiment toy``: the learner against no learning (ε = 1) over seeds; the
    share of presses that matched the lamp in each."""

    takes: frozenset[str] = frozenset({"episodes"})

    def run(self, setup: Any, mapper: Any) -> tuple[list[str], bytes]:
        from briq import codec
        from briq.protocol import Controller, ControllerParams, ControllerState
        from briq.sim import run_episodes

        episodes = setup.episodes or 20
        rows = []
        for k in range(setup.seeds):
            row = {"seed_index": k}
            for name, config in (("learner", ToyConfig()), ("no learning", ToyConfig(epsilon=1.0))):
                recs: list[dict[str, Any]] = []
                params = ControllerParams(CHAPTER, "toy", config, k)
                run_episodes(Controller(params, np.random.default_rng([setup.seed, k])),
                             ControllerState(ToyBrain()), LampStage(), episodes,
                             np.random.default_rng([setup.seed, k, 1]), on_record=recs.append)  # fmt: skip
                acts = [r for r in recs if r["type"] == "step" and r["reply"]["type"] == "actions"]
                hits = sum(r["reply"]["actions"][0]["button"] == r["lamp"] for r in acts)
                row[name] = hits / max(1, len(acts))
            rows.append(row)
        mean = {m: float(np.mean([r[m] for r in rows])) for m in ("learner", "no learning")}
        lines = [f"briq experiment toy: {setup.seeds} seeds x {episodes} episodes",
                 f"matched presses: learner {mean['learner']:.3f}, no learning {mean['no learning']:.3f}"]  # fmt: skip
        return lines, "".join(codec.dumps(r) + "\n" for r in rows).encode("utf-8")


@dataclass(frozen=True, slots=True)
class LampTask:
    """The toy's task: the state is the lamp (2), the actions the buttons (2); a press is
    rewarded 1 if it matched the lamp, and an episode ends after ``steps`` presses."""

    steps: int = 4
    n_states: int = 2
    n_actions: int = 2

    def perceive(self, lamp: int) -> int:
        return lamp

    def reward(self, lamp: int, button: int) -> float:
        return float(button == lamp)

    def terminal(self, presses: int) -> bool:
        return presses >= self.steps


@dataclass(frozen=True, slots=True)
class LampEnvState:
    run: LampRun
    presses: int = 0
    end: str | None = None


@dataclass(frozen=True, slots=True)
class LampCore:
    """The toy's environment (briq.envs._core.EnvCore), over the lamp stage."""

    task: LampTask
    stage: LampStage = LampStage()

    n_actions: int = 2

    @property
    def observation_space(self) -> Any:
        from briq.envs._core import ObsSpace

        return ObsSpace(n=self.task.n_states)

    def reset(self, state: LampEnvState | None, rng: np.random.Generator, fresh: bool) -> Any:
        from briq.sim.episode import start_campaign

        if fresh or state is None:
            campaign, episode, t0 = start_campaign(self.stage.params, rng), 0, 0.0
        else:
            run = state.run
            campaign, episode, t0 = run.campaign, run.episode + 1, run.world.insect.t
        new = LampEnvState(self.stage.begin(campaign, episode, t0, rng))
        return new, self.task.perceive(new.run.lamp), {"episode": episode}

    def step(self, state: LampEnvState | None, action: int, rng: np.random.Generator) -> Any:
        from briq.envs._core import EnvError

        if state is None or state.end is not None:
            raise EnvError("no episode under way: call reset() first")
        reward = self.task.reward(state.run.lamp, action)
        run = self.stage.act(state.run, {"type": "actions"}, rng)
        presses = state.presses + 1
        done = self.task.terminal(presses)
        end = "presses" if done else run.stop
        new = LampEnvState(run, presses, end)
        info = {"episode": run.episode, "presses": presses, "end": end}
        truncated = end == "time-out"
        return new, self.task.perceive(run.lamp), reward, done, truncated, info

    def action_mask(self, state: Any) -> Any:
        return np.ones(2, dtype=np.bool_)

    def render(self, state: LampEnvState) -> str:
        return f"lamp {'on' if state.run.lamp else 'off'}, {state.presses} presses\n"


class ToyChapter:
    """The toy chapter behind briq's protocol interface (:class:`briq.protocol.Chapter`)."""

    def env_core(self, mode: str, options: Mapping[str, Any], n_robots: int) -> LampCore:
        """Gymnasium's view of the toy: one robot; the option ``steps`` (presses an episode)."""
        unknown = [k for k in options if k != "steps"]
        if unknown or n_robots != 1:
            raise ChapterError(
                f"task toy: one robot and the option steps only, got {sorted(options)}"
            )
        return LampCore(LampTask(**options))

    name = "toy"
    modes: Mapping[str, str] = MappingProxyType({"toy": "a lamp to match (tests/plugins)"})

    def configure(self, mode: str, setup: Setup) -> ToyConfig:
        for option, given in (("--arena", setup.arena), ("--rulebase", setup.rulebase)):
            if given is not None:
                raise ChapterError(f"{option}: mode toy has none, got {given!r}")
        if setup.explain:
            raise ChapterError("--explain: mode toy has no fuzzy reward")
        return _config(setup.config, setup.config_source)

    def n_robots(self, config: ToyConfig) -> int:
        return 1

    def init(self, config: ToyConfig) -> ToyBrain:
        return ToyBrain()

    def parse_observation(self, config: ToyConfig, obj: Mapping[str, Any]) -> LampObservation:
        msg_id = message_id(obj)
        t = number("observation", obj, "t")
        robots = obj.get("robots")
        if not isinstance(robots, list) or len(robots) != 1:
            raise ProtocolError(f"observation.robots: mode toy has 1 robot, got {show(robots)}")
        r = mapping("observation.robots[0]", robots[0])
        rid = identifier("observation.robots[0].id", r.get("id"))
        lamp = obj.get("lamp")
        if lamp not in (0, 1) or isinstance(lamp, bool):
            raise ProtocolError(f"observation.lamp: expected 0 or 1, got {show(lamp)}")
        return LampObservation(t, int(lamp), (rid,), msg_id)

    def encode(self, config: ToyConfig, message: Any) -> dict[str, Any]:
        if not isinstance(message, LampObservation):
            return message_to_dict(message)
        out = {"type": "observation", "t": message.t, "robots": [{"id": message.robot_ids[0]}],
               "lamp": message.lamp}  # fmt: skip
        return out if message.id is None else {**out, "id": message.id}

    def check_reply(self, config: ToyConfig, obj: Any) -> dict[str, Any]:
        if not (isinstance(obj, dict) and obj.get("type") == "actions"):
            return parse_reply(obj)
        actions = obj.get("actions")
        if not (isinstance(actions, list) and len(actions) == 1 and isinstance(actions[0], dict)):
            raise ProtocolError(f"actions.actions: expected one action, got {show(actions)}")
        if actions[0].get("button") not in (0, 1):
            raise ProtocolError(
                f"actions.actions[0].button: expected 0 or 1, got {show(actions[0].get('button'))}"
            )
        return obj

    def stage(
        self, config: ToyConfig, sim: Mapping[str, Any] | None, source: str = "sim-config"
    ) -> LampStage:
        if sim is not None:
            raise ChapterError(f"{source}: mode toy's stage takes no parameters")
        return LampStage()

    run_length: tuple[int | None, int | None] = (10, None)  # briq run's default episodes

    @property
    def experiments(self) -> Mapping[str, Any]:
        return {"toy": LampExperiment()}

    def keeps(self, record: dict[str, Any]) -> bool:
        return False

    def run_report(
        self, mode: str, config: ToyConfig, stage: Any, seed: int, first_episode: int,
        episodes: list[Any], brain: ToyBrain, kept: list[dict[str, Any]],
    ) -> list[str]:  # fmt: skip
        matched = sum(brain.q[k][k] > brain.q[k][1 - k] for k in (0, 1))
        return [f"briq run: mode {mode}, seed {seed}, {len(episodes)} episodes, "
                f"{sum(e.iterations for e in episodes)} presses",
                f"the table presses the matching button for {matched} of 2 lamp states"]  # fmt: skip

    def sim_report(
        self, config: ToyConfig, stage: Any, episodes: list[Any], kept: list[dict[str, Any]],
        compare: str | None,
    ) -> list[str]:  # fmt: skip
        return [f"{len(episodes)} episodes, {sum(e.iterations for e in episodes)} presses"]

    thesis_columns: tuple[str, ...] = ()

    def hello(self, params: Any, brain: ToyBrain) -> dict[str, Any]:
        return hello_reply(params.mode, LAMP, brain.episode, params.seed, None)

    def in_progress(self, brain: ToyBrain) -> bool:
        return brain.t is not None

    def episode(self, brain: ToyBrain) -> int:
        return brain.episode

    def _closed(self, brain: ToyBrain) -> ToyBrain:
        return ToyBrain(brain.q, brain.episode + 1)

    def end(
        self, params: Any, brain: ToyBrain, msg: Any, robot_ids: Any
    ) -> tuple[ToyBrain, dict[str, Any]]:
        reply = episode_end_reply(
            msg.result, msg.reason, brain.episode, brain.presses, msg.id, True
        )
        return self._closed(brain), reply

    def observe(
        self, params: Any, brain: ToyBrain, msg: LampObservation, rng: np.random.Generator
    ) -> tuple[ToyBrain, dict[str, Any]]:
        config: ToyConfig = params.config
        if brain.t is not None and msg.t < brain.t:
            raise ProtocolError(f"observation.t: went backwards: {msg.t!r} after {brain.t!r}")
        q = [list(row) for row in brain.q]
        if brain.pending is not None:  # the last press is rewarded: 1 if it matched the lamp
            lamp, button = brain.pending
            q[lamp][button] += config.alpha * (float(button == lamp) - q[lamp][button])
        table = (q[0][0], q[0][1]), (q[1][0], q[1][1])
        if brain.presses >= config.steps:  # the episode is over: briq ends it
            reply = {"type": "episode_end", "result": "success", "reason": "presses",
                     "episode": brain.episode, "iterations": brain.presses, "ended_by": "briq"}  # fmt: skip
            return self._closed(replace(brain, q=table)), reply
        row = q[msg.lamp]
        explore = rng.random() < config.epsilon
        button = int(rng.integers(2)) if explore else int(row[1] > row[0])
        new = ToyBrain(table, brain.episode, brain.presses + 1, (msg.lamp, button), msg.t)
        return new, _reply_actions(new, msg.robot_ids[0], button)

    def learner_to_dict(self, config: ToyConfig, brain: ToyBrain) -> dict[str, Any]:
        return {"schema": SCHEMA, "q": [list(r) for r in brain.q], "episode": brain.episode,
                "presses": brain.presses,
                "pending": None if brain.pending is None else list(brain.pending)}  # fmt: skip

    def state_fields(self, brain: ToyBrain) -> dict[str, Any]:
        return {"t": brain.t}

    def from_saved(self, config: ToyConfig, saved: Mapping[str, Any]) -> ToyBrain:
        d = saved.get("learner")
        if not isinstance(d, dict) or d.get("schema") != SCHEMA:
            raise ValueError(f"learner: expected a {SCHEMA} table, got {show(d)}")
        q = d.get("q")
        ok = (isinstance(q, list) and len(q) == 2
              and all(isinstance(r, list) and len(r) == 2 and all(is_finite_number(v) for v in r) for r in q))  # fmt: skip
        if not ok:
            raise ValueError(f"learner.q: expected 2 x 2 finite numbers, got {show(q)}")
        for key in ("episode", "presses"):
            if type(d.get(key)) is not int or d[key] < 0:
                raise ValueError(f"learner.{key}: expected a count, got {show(d.get(key))}")
        p = d.get("pending")
        if p is not None and not (
            isinstance(p, list) and len(p) == 2 and all(v in (0, 1) and type(v) is int for v in p)
        ):
            raise ValueError(f"learner.pending: expected null or [lamp, button], got {show(p)}")
        t = saved.get("t")
        if t is not None and not is_finite_number(t):
            raise ValueError(f"t: expected null or a finite number, got {show(t)}")
        table = (float(q[0][0]), float(q[0][1])), (float(q[1][0]), float(q[1][1]))
        pending = None if p is None else (p[0], p[1])
        return ToyBrain(table, d["episode"], d["presses"], pending, None if t is None else float(t))

    def migrate(self, saved: Mapping[str, Any]) -> Mapping[str, Any]:
        return saved

    def conflicts(self, config: ToyConfig, saved: Mapping[str, Any]) -> list[str]:
        return []

    def saved_config(self, mode: str, saved: Mapping[str, Any]) -> ToyConfig:
        return ToyConfig()

    def summary(self, config: ToyConfig, brain: ToyBrain) -> dict[str, Any]:
        return {"episodes": brain.episode, "episode_in_progress": self.in_progress(brain),
                "q": [list(r) for r in brain.q]}  # fmt: skip

    def summary_lines(self, s: Mapping[str, Any]) -> list[str]:
        return [f"state file {s['file']}", f"mode {s['mode']}, seed {s['seed']}, {s['updates']} updates",
                f"episodes {s['episodes']}; q {s['q']}"]  # fmt: skip


CHAPTER = ToyChapter()
