"""``BeetleEnv``: one robot enticing the simulated stag beetle, as a Gymnasium environment.

A thin shell over the simulator's loop pieces and the task's pure functions
(:mod:`briq.envs._core`): ``reset`` begins an episode of the insect pool
(:func:`briq.sim.episode.begin_episode`), ``step`` is one iteration of the closed loop
(:func:`briq.sim.episode.advance`: drive to the action point, spray, wait) and the
task's perceive, reward and terminal. docs/envs.md says every choice.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import numpy as np
import numpy.typing as npt

from briq.envs._deps import require

require("gymnasium", "briq.envs.BeetleEnv")
import gymnasium as gym  # noqa: E402
from gymnasium import spaces  # noqa: E402

from briq.envs._core import (  # noqa: E402
    TRUNCATIONS,
    EnvError,
    EnvState,
    Setting,
    Task,
    check_action,
    info_of,
    make_setting,
    observation_of,
    observe,
    pose_bounds,
    render_text,
    reset_state,
)
from briq.fuzzy.rulebase import RuleBase  # noqa: E402
from briq.geometry.arena import Arena  # noqa: E402
from briq.sim.episode import advance, sim_rng  # noqa: E402
from briq.sim.model import SimParams  # noqa: E402
from briq.tasks.ch4 import STATES  # noqa: E402

Obs = npt.NDArray[np.float64] | np.int64
Act = int | np.integer[Any]


class BeetleEnv(gym.Env[Obs, Act]):
    """One robot, one simulated stag beetle: chapter 4's task (or chapter 5's, one robot).

    Args:
        task: ``"ch4"`` (maze of Fig. 4.1, 8 action points at 230 mm, 25-minute
            episodes) or ``"ch5"`` (chapter 5's arena, 24 action points, Table 5.1,
            15-minute episodes, one robot).
        reward: ``"fuzzy"`` (Table 4.1 / 5.1, eq. 4.3–4.8), ``"simple"`` (Algorithm 3,
            chapter 4 only) or ``"none"`` (0; Δd and Δe still in ``info``).
        observation: ``"pose"``: a ``Box`` of the insect's (x, y, heading), the robot's
            (x, y, heading) and the sub-goal's (x, y), mm and radians in [−π, π];
            ``"state"``: the thesis' state index, ``Discrete(64)``.
        arena: an :class:`~briq.geometry.Arena`, a shipped arena's name or a file;
            None: the task's.
        sim_params: the simulator's parameters (None: chapter 4's calibration, or
            :func:`briq.sim.ch5_sim_params` with one robot for ``task="ch5"``).
        rulebase: the reward's rule base (a :class:`~briq.fuzzy.RuleBase` or a name).
        render_mode: None or ``"ansi"`` (the grid as text).

    ``reset(seed=S)`` sets ``self.np_random`` to :func:`briq.sim.sim_rng` ``(S, 0)``, the
    stream ``briq run --seed S`` gives the simulator, and starts a new insect pool;
    ``reset()`` without a seed goes on with the pool (the next episode, day,
    habituation and clock), as :func:`briq.sim.run_episodes` does.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}  # noqa: RUF012

    def __init__(
        self,
        task: str = "ch4",
        reward: str = "fuzzy",
        observation: str = "pose",
        arena: Arena | str | None = None,
        sim_params: SimParams | None = None,
        rulebase: RuleBase | str | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise EnvError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        self.setting: Setting = make_setting(
            task, reward, observation, arena, sim_params, rulebase, n_robots=1
        )
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(self.setting.n_actions)
        if observation == "state":
            self.observation_space: spaces.Space[Any] = spaces.Discrete(STATES.n)
        else:
            low, high = pose_bounds(self.setting.arena, 1)
            self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self._state: EnvState | None = None

    @property
    def task(self) -> Task:
        """The task the env computes with (:class:`~briq.tasks.Ch4Task` or ``Ch5Task``)."""
        return self.setting.task

    @property
    def env_state(self) -> EnvState | None:
        """The env's whole state (frozen): the pool, the episode under way, its end."""
        return self._state

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self._np_random = sim_rng(seed, 0)
        self._state = reset_state(self._state, self.setting, self.np_random, seed is not None)
        return self._obs(), self._info(None)

    def step(self, action: Act) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        state = self._state
        if state is None or state.run is None or state.observation is None:
            raise EnvError("step() before reset(): call reset() first")
        if state.end is not None:
            raise EnvError(
                f"episode {state.run.episode} has ended ({state.end[0]}, {state.end[1]}): "
                "call reset()"
            )
        a = check_action(action, self.setting.n_actions)
        insect = state.observation.insect
        target = self.setting.task.action_target((insect[0], insect[1]), a)
        s = self.setting
        run = advance(state.run, (target,), (True,), s.arena, s.params, self.np_random)
        new, rewards = observe(state, run, s)
        self._state = new
        tau, dd, de = rewards[0]
        reward = 0.0 if s.reward == "none" else float(tau)
        info = self._info((dd, de))
        info["action"] = a
        info["target"] = target
        terminated = truncated = False
        if new.end is not None:
            truncated = new.end[1] in TRUNCATIONS
            terminated = not truncated
        return self._obs(), reward, terminated, truncated, info

    def render(self) -> str | None:
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the env with render_mode='ansi'")
            return None
        if self._state is None:
            raise EnvError("render() before reset(): call reset() first")
        return render_text(self.setting, self._state)

    def action_masks(self) -> npt.NDArray[np.bool_]:
        """The allowed actions (all of them: chapter 4 allows every point in every state,
        and one robot of chapter 5 has no other robot's point to avoid)."""
        return np.ones(self.setting.n_actions, dtype=np.bool_)

    # ------------------------------------------------------------------ helpers

    def _obs(self) -> Obs:
        return observation_of(self._state, self.setting, 0)

    def _info(self, changes: tuple[float, float] | None) -> dict[str, Any]:
        return info_of(self._state, self.setting, changes)
