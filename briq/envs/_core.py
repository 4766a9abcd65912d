"""What both environments share: their settings, observations, rewards and episode ends.

Pure functions over briq's own types (no Gymnasium here): the environments in
:mod:`briq.envs.beetle` and :mod:`briq.envs.parallel` are thin shells holding one
:class:`EnvState` between calls. Everything an iteration does is a call to the
simulator's loop pieces (:func:`briq.sim.episode.begin_episode`,
:func:`~briq.sim.episode.advance`, :func:`~briq.sim.episode.close_episode`) and to the
task's pure functions (``perceive``, ``reward``, ``terminal``, ``allowed_actions``,
``action_target``): no second copy of the dynamics or of the reward.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from briq.fuzzy.loading import load_rulebase
from briq.geometry.arena import Arena, load_arena, location_cell
from briq.sim.episode import (
    ENDS_AT_ONCE,
    Campaign,
    EpisodeRecord,
    EpisodeRun,
    advance,
    begin_episode,
    close_episode,
    next_start,
    observation_message,
    start_campaign,
    stop_result,
)
from briq.sim.model import SimParams
from briq.sim.world import Pose, pose, start_problems
from briq.tasks.ch4 import Ch4Task, Percept
from briq.tasks.ch5 import Ch5Task
from briq.tasks.observation import Observation

FloatArray = npt.NDArray[np.float64]
Task = Ch4Task | Ch5Task

REWARDS = ("fuzzy", "simple", "none")
OBSERVATIONS = ("pose", "state")
TRUNCATIONS = ("time-out", "max_seconds", "max_iterations")
"""End reasons that are a truncation (a time or iteration budget), not a termination."""


class EnvError(ValueError):
    """An environment asked for something it cannot be or do; says which field and value."""


@dataclass(frozen=True, slots=True)
class ObsSpace:
    """An observation space without Gymnasium: ``Discrete(n)`` when ``n`` is set, else a
    ``Box(low, high)`` of float64."""

    n: int | None = None
    low: FloatArray | None = None
    high: FloatArray | None = None


Step = tuple[Any, Any, float, bool, bool, dict[str, Any]]
"""What :meth:`EnvCore.step` returns: (state, observation, reward, terminated, truncated, info)."""


class EnvCore(Protocol):
    """A chapter's environment as :class:`briq.envs.BeetleEnv` drives it (#22): pure
    functions over the env's frozen state (the chapter's own type), Gymnasium's
    spaces described by briq's types. A chapter offers one with
    ``env_core(mode, options, n_robots)`` (:func:`env_core`); chapters 4 and 5's is
    :class:`ArenaCore`.
    """

    @property
    def task(self) -> Any:
        """The task the env computes with (the chapter's own type)."""
        ...

    @property
    def n_actions(self) -> int: ...

    @property
    def observation_space(self) -> ObsSpace: ...

    def reset(
        self, state: Any | None, rng: np.random.Generator, fresh: bool
    ) -> tuple[Any, Any, dict[str, Any]]:
        """(state, observation, info) of a new episode: of a new world if ``fresh`` (a
        seed was given) or there is none yet, else the world after ``state``'s episode."""
        ...

    def step(self, state: Any, action: int, rng: np.random.Generator) -> Step:
        """One action (checked: 0 ≤ action < n_actions) in the episode under way; an
        EnvError if none is (no reset, or it has ended)."""
        ...

    def action_mask(self, state: Any) -> npt.NDArray[np.bool_]:
        """The actions allowed now."""
        ...

    def render(self, state: Any) -> str:
        """The world as text."""
        ...


def env_core(task: str, options: Mapping[str, Any], n_robots: int) -> EnvCore:
    """The environment of mode ``task`` (a thesis mode or an installed chapter's,
    :mod:`briq.chapters.installed`) with ``options`` (the env's keyword arguments that
    were given) for ``n_robots`` robots; an EnvError names an unknown mode, a chapter
    with no environment, or a bad option."""
    from briq.chapters import installed
    from briq.protocol.chapter import ChapterError

    try:
        chapter = installed.chapter_of(task, "task")
    except ChapterError as exc:
        raise EnvError(str(exc)) from None
    if not hasattr(chapter, "env_core"):
        offered = [m for m, c in installed.registry().items() if hasattr(c, "env_core")]
        raise EnvError(
            f"task {task!r}: chapter {chapter.name} has no environment (these do: "
            f"{', '.join(offered)})"
        )
    try:
        core: EnvCore = chapter.env_core(task, options, n_robots)
    except ChapterError as exc:
        raise EnvError(str(exc)) from None
    return core


@dataclass(frozen=True, slots=True)
class Setting:
    """What an arena environment was made with, resolved: the task, the simulator, the choices."""

    task_name: str
    task: Task
    params: SimParams
    reward: str
    observation: str

    @property
    def arena(self) -> Arena:
        return self.task.arena

    @property
    def n_actions(self) -> int:
        return self.task.n_actions

    @property
    def n_robots(self) -> int:
        return self.params.n_robots


def make_setting(
    task_name: str,
    tasks: Mapping[str, Task],
    default_params: SimParams,
    options: Mapping[str, Any],
    n_robots: int,
) -> Setting:
    """Resolve an arena environment's options; every bad one is named in one :class:`EnvError`.

    ``tasks`` maps each reward the chapter offers to its task, the first the mode's own
    (chapter 4: ``"fuzzy"``, Table 4.1, ``"simple"``, Algorithm 3, ``"none"``;
    chapter 5: ``"fuzzy"``, Table 5.1, and ``"none"``: the thesis pairs Algorithm 3
    with chapter 4). ``"none"`` rewards 0 and still reports Δd and Δe. ``options``:
    ``reward``, ``observation`` (``"pose"``, ``"state"``), ``arena`` and ``rulebase``
    (objects, names or files), ``sim_params`` (replaces ``default_params``, whose
    ``n_robots`` is set to ``n_robots``; its ``n_robots`` must be ``n_robots``).
    """
    known = ("reward", "observation", "arena", "sim_params", "rulebase")
    problems = [f"task {task_name}: unknown option {k!r}" for k in options if k not in known]
    reward = options.get("reward") or next(iter(tasks))
    observation = options.get("observation") or OBSERVATIONS[0]
    if reward not in REWARDS:
        problems.append(f"reward must be one of {', '.join(REWARDS)}, got {reward!r}")
    elif reward not in tasks:
        problems.append(
            f"reward {reward!r} is not task {task_name}'s: it takes {', '.join(tasks)}"
            + (" (Algorithm 3, 'simple', is chapter 4's)" if reward == "simple" else "")
        )
    if observation not in OBSERVATIONS:
        problems.append(
            f"observation must be one of {', '.join(OBSERVATIONS)}, got {observation!r}"
        )
    if problems:
        raise EnvError("; ".join(problems))
    arena, rulebase = options.get("arena"), options.get("rulebase")
    the_arena = load_arena(arena) if isinstance(arena, str) else arena
    the_rb = load_rulebase(rulebase) if isinstance(rulebase, str) else rulebase
    t = tasks[reward]
    if the_arena is not None:
        t = replace(t, arena=the_arena)
    if the_rb is not None:
        t = replace(t, rulebase=the_rb)
    given = options.get("sim_params")
    params = replace(default_params, n_robots=n_robots) if given is None else given
    problems = t.problems() + params.problems()
    if params.n_robots != n_robots:
        problems.append(
            f"sim_params.n_robots must be {n_robots} for this environment, got {params.n_robots!r}"
        )
    if not problems:
        problems += start_problems(t.arena, params)
    if problems:
        raise EnvError("; ".join(problems))
    return Setting(task_name, t, params, reward, observation)


@dataclass(frozen=True, slots=True)
class EnvState:
    """Everything an environment holds between calls (frozen; the env swaps it whole).

    ``campaign``, ``next_episode`` and ``next_t0`` are the insect pool for the next
    reset (days, habituation, the clock); ``run`` the episode under way, ``percept``
    its last observation encoded by the task, ``end`` (result, reason) once it ended.
    """

    campaign: Campaign
    next_episode: int
    next_t0: float
    run: EpisodeRun | None = None
    observation: Observation | None = None
    percept: Percept | None = None
    end: tuple[str, str] | None = None
    record: EpisodeRecord | None = None


def fresh_pool(setting: Setting, rng: np.random.Generator) -> EnvState:
    """A new insect pool (each insect's reactivity drawn from ``rng``), episode 0 at t = 0."""
    return EnvState(start_campaign(setting.params, rng), 0, 0.0)


def pool_after(state: EnvState, setting: Setting) -> EnvState:
    """The pool for the next episode: the one under way closed (as ``aborted`` if it had
    not ended), its insect's habituation carried over, the clock past the rest."""
    if state.run is None:
        return state
    result, reason = state.end or ("aborted", "reset")
    rec, campaign = close_episode(state.run, result, reason, setting.params)
    return EnvState(campaign, state.run.episode + 1, next_start(rec, setting.params))


def start(state: EnvState, setting: Setting, rng: np.random.Generator) -> EnvState:
    """Begin the pool's next episode: the day's insect and the robots at their start poses."""
    run = begin_episode(
        setting.arena, setting.params, state.campaign, state.next_episode, state.next_t0, rng
    )
    obs = observation_message(pose(run.world), None).observation
    percept = setting.task.perceive(setting.arena.start_area, obs.insect)
    return replace(state, run=run, observation=obs, percept=percept, end=None, record=None)


def reset_state(
    state: EnvState | None, setting: Setting, rng: np.random.Generator, fresh: bool
) -> EnvState:
    """The state a ``reset`` begins: a new pool if ``fresh`` (a seed was given) or there is
    none yet, else the pool after the episode under way (:func:`pool_after`); then its
    next episode (:func:`start`)."""
    base = fresh_pool(setting, rng) if fresh or state is None else pool_after(state, setting)
    return start(base, setting, rng)


def _under_way(state: EnvState | None) -> tuple[EpisodeRun, Percept, EnvState]:
    if state is None or state.run is None or state.percept is None:
        raise EnvError("no episode under way: call reset() first")
    return state.run, state.percept, state


def observation_of(state: EnvState | None, setting: Setting, robot: int) -> FloatArray | np.int64:
    """Robot ``robot``'s observation: the thesis' state index, or the pose vector with the
    robot itself first (:func:`pose_vector`)."""
    run, pc, _ = _under_way(state)
    if setting.observation == "state":
        return np.int64(pc.state)
    return pose_vector(pose(run.world), robot, pc.goal)


def info_of(
    state: EnvState | None, setting: Setting, changes: tuple[float, float] | None
) -> dict[str, Any]:
    """What every robot's ``info`` holds: the protocol observation, the percept, the clock,
    the episode, the action mask (all ones), the end; Δd and Δe after an action."""
    run, pc, st = _under_way(state)
    info: dict[str, Any] = {
        "observation": st.observation,
        "state": pc.state,
        "area": pc.area,
        "cell": pc.cell,
        "subgoal": pc.goal,
        "t": run.world.insect.t,
        "episode": run.episode,
        "insect": run.insect_no,
        "iterations": run.iterations,
        "action_mask": np.ones(setting.n_actions, dtype=np.int8),
        "result": None if st.end is None else st.end[0],
        "end": None if st.end is None else st.end[1],
    }
    if changes is not None:
        info["dd"], info["de"] = changes
    return info


def observe(
    state: EnvState, run: EpisodeRun, setting: Setting
) -> tuple[EnvState, tuple[tuple[float, float, float], ...]]:
    """The state after ``run``'s last iteration: its observation, percept and end, and the
    (τ, Δd, Δe) of the action for each robot (eq. 4.1–4.2 / 5.2–5.3, the task's reward).

    t_s is the poses when the spray began, or the previous observation when the
    iteration stopped before the spray (as :func:`briq.agents.tabular.step` reads it);
    Δd is measured toward the sub-goal the action was chosen for.
    """
    if state.observation is None or state.percept is None:
        raise EnvError("no episode under way: call reset() first")
    obs = observation_message(pose(run.world), run.spray).observation
    t_s = obs.spray_start or state.observation.snapshot()
    now = obs.snapshot()
    goal = state.percept.goal
    task = setting.task
    rewards = tuple(task.reward(t_s, now, goal, k) for k in range(setting.n_robots))
    percept = task.perceive(state.percept.area, obs.insect)
    budget = task.terminal(percept, run.iterations, obs.t - run.t0)
    end = episode_end(run.stop, budget)
    return replace(state, run=run, observation=obs, percept=percept, end=end), rewards


def episode_end(stop: str | None, task_end: tuple[str, str] | None) -> tuple[str, str] | None:
    """(result, reason) if the episode ended, as :func:`briq.sim.run_episode` would end it.

    A collision or the simulator's time-out first (they end the iteration at once);
    then the task's own end at this observation (goal, restricted cell, budget); then
    a goal or restricted stop of the simulator the task did not see (none, with the
    task's own cells).
    """
    if stop is not None and stop in ENDS_AT_ONCE:
        return stop_result(stop), stop
    if task_end is not None:
        return task_end
    if stop is not None:
        return stop_result(stop), stop
    return None


def heading_rad(deg: float) -> float:
    """A heading in degrees as radians in [−π, π] (briq's angles are degrees in [0, 360)).

    >>> heading_rad(90.0), heading_rad(270.0) == -math.pi / 2
    (1.5707963267948966, True)
    """
    return math.remainder(math.radians(deg), math.tau)


def pose_bounds(arena: Arena, n_robots: int) -> tuple[FloatArray, FloatArray]:
    """(low, high) of the pose observation: the platform for positions, [−π, π] for headings.

    Layout: insect (x, y, heading), the robot (x, y, heading), each other robot
    (x, y, heading), the sub-goal (x, y): ``3 (1 + n_robots) + 2`` numbers.
    """
    w, h = arena.size_mm
    low = [0.0, 0.0, -math.pi] * (1 + n_robots) + [0.0, 0.0]
    high = [w, h, math.pi] * (1 + n_robots) + [w, h]
    return np.array(low, dtype=np.float64), np.array(high, dtype=np.float64)


def pose_vector(p: Pose, robot: int, goal: tuple[float, float]) -> FloatArray:
    """The pose observation of robot ``robot`` (0-based): :func:`pose_bounds`' layout, the
    other robots in id order."""
    robots = p.robots
    mine = [robots[robot], *(r for k, r in enumerate(robots) if k != robot)]
    values = [p.insect[0], p.insect[1], heading_rad(p.insect[2])]
    for x, y, hd in mine:
        values += [x, y, heading_rad(hd)]
    return np.array([*values, goal[0], goal[1]], dtype=np.float64)


def check_action(action: object, n_actions: int, who: str = "action") -> int:
    """``action`` as an int in 0…n_actions − 1 (a Python or numpy integer), else EnvError."""
    if isinstance(action, int | np.integer) and not isinstance(action, bool | np.bool_):
        a = int(action)
        if 0 <= a < n_actions:
            return a
    raise EnvError(f"{who} must be an integer in 0..{n_actions - 1}, got {action!r}")


def render_text(setting: Setting, state: EnvState) -> str:
    """The arena's grid as text, top row first: ``#`` restricted, ``G`` goal, ``s`` the
    sub-goal, ``B`` the beetle, ``1``, ``2``, … the robots; a status line below."""
    arena = setting.arena
    nx, ny = arena.grid
    rows = [["." for _ in range(nx)] for _ in range(ny)]
    for i, j in arena.restricted:
        rows[j][i] = "#"
    for i, j in arena.goal:
        rows[j][i] = "G"
    run = state.run
    if run is None:
        raise EnvError("no episode under way: call reset() first")
    p = pose(run.world)
    marks: list[tuple[tuple[float, float], str]] = []
    if state.percept is not None:
        marks.append((state.percept.goal, "s"))
    marks += [((x, y), str(k + 1)) for k, (x, y, _) in enumerate(p.robots)]
    marks.append(((p.insect[0], p.insect[1]), "B"))
    for (x, y), ch in marks:
        cx, cy = location_cell(min(max(x, 0.0), arena.size_mm[0]),
                               min(max(y, 0.0), arena.size_mm[1]), arena)  # fmt: skip
        rows[cy][cx] = ch
    status = f"episode {run.episode} t={p.t:.1f}s iterations={run.iterations}"
    if state.percept is not None:
        status += f" area={state.percept.area} state={state.percept.state}"
    if state.end is not None:
        status += f" end={state.end[0]} ({state.end[1]})"
    return "\n".join("".join(r) for r in reversed(rows)) + "\n" + status + "\n"


@dataclass(frozen=True, slots=True)
class ArenaCore:
    """Chapters 4 and 5's environment for one robot (:class:`EnvCore`): the simulator's
    loop pieces (:func:`briq.sim.episode.begin_episode`, :func:`~briq.sim.episode.advance`)
    and the task's pure functions, over an :class:`EnvState`."""

    setting: Setting

    @property
    def task(self) -> Task:
        return self.setting.task

    @property
    def n_actions(self) -> int:
        return self.setting.n_actions

    @property
    def observation_space(self) -> ObsSpace:
        if self.setting.observation == "state":
            return ObsSpace(n=self.task.n_states)
        low, high = pose_bounds(self.setting.arena, self.setting.n_robots)
        return ObsSpace(low=low, high=high)

    def reset(
        self, state: EnvState | None, rng: np.random.Generator, fresh: bool
    ) -> tuple[EnvState, Any, dict[str, Any]]:
        new = reset_state(state, self.setting, rng, fresh)
        return new, observation_of(new, self.setting, 0), info_of(new, self.setting, None)

    def step(self, state: EnvState | None, action: int, rng: np.random.Generator) -> Step:
        if state is None or state.run is None or state.observation is None:
            raise EnvError("step() before reset(): call reset() first")
        if state.end is not None:
            raise EnvError(
                f"episode {state.run.episode} has ended ({state.end[0]}, {state.end[1]}): "
                "call reset()"
            )
        s = self.setting
        insect = state.observation.insect
        target = s.task.action_target((insect[0], insect[1]), action)
        run = advance(state.run, (target,), (True,), s.arena, s.params, rng)
        new, rewards = observe(state, run, s)
        tau, dd, de = rewards[0]
        info = info_of(new, s, (dd, de))
        info["action"] = action
        info["target"] = target
        terminated = truncated = False
        if new.end is not None:
            truncated = new.end[1] in TRUNCATIONS
            terminated = not truncated
        reward = 0.0 if s.reward == "none" else float(tau)
        return new, observation_of(new, s, 0), reward, terminated, truncated, info

    def action_mask(self, state: EnvState | None) -> npt.NDArray[np.bool_]:
        """Every action (chapter 4 allows every point in every state, and one robot of
        chapter 5 has no other robot's point to avoid)."""
        return np.ones(self.setting.n_actions, dtype=np.bool_)

    def render(self, state: EnvState) -> str:
        return render_text(self.setting, state)
