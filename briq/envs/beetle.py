"""``BeetleEnv``: one robot enticing the simulated stag beetle, as a Gymnasium environment.

A thin shell over a chapter's :class:`briq.envs._core.EnvCore`, found through the
registry by the mode's name (``task``). Chapters 4 and 5's is the simulator's loop
pieces and the task's pure functions (:class:`briq.envs._core.ArenaCore`): ``reset``
begins an episode of the insect pool (:func:`briq.sim.episode.begin_episode`), ``step``
is one iteration of the closed loop (:func:`briq.sim.episode.advance`: drive to the
action point, spray, wait) and the task's perceive, reward and terminal.
docs/envs.md says every choice.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import numpy as np
import numpy.typing as npt

from briq.envs._deps import require

require("gymnasium", "briq.envs.BeetleEnv")
import gymnasium as gym  # noqa: E402
from gymnasium import spaces  # noqa: E402

from briq.envs._core import EnvCore, EnvError, check_action, env_core  # noqa: E402
from briq.sim.episode import sim_rng  # noqa: E402

Obs = Any
Act = int | np.integer[Any]


class BeetleEnv(gym.Env[Obs, Act]):
    """One robot of a chapter's task: chapter 4's (or chapter 5's, one robot), or an
    installed chapter's that offers an environment (#22).

    Args:
        task: a mode: ``"ch4"`` (maze of Fig. 4.1, 8 action points at 230 mm,
            25-minute episodes, Table 4.1's reward), ``"ch4-simple"`` (the same with
            Algorithm 3's), ``"ch5"`` or ``"ch5-noshare"`` (chapter 5's arena, 24 action
            points, Table 5.1, 15-minute episodes, one robot), or an installed
            chapter's mode (:mod:`briq.chapters.installed`) whose chapter has
            ``env_core`` (:class:`briq.envs._core.EnvCore`).
        reward: ``"fuzzy"`` (Table 4.1 / 5.1, eq. 4.3–4.8), ``"simple"`` (Algorithm 3,
            chapter 4 only) or ``"none"`` (0; Δd and Δe still in ``info``); None: the
            mode's own.
        observation: ``"pose"`` (None: the default): a ``Box`` of the insect's (x, y,
            heading), the robot's (x, y, heading) and the sub-goal's (x, y), mm and
            radians in [−π, π]; ``"state"``: the thesis' state index, ``Discrete(64)``.
        arena: an :class:`~briq.geometry.Arena`, a shipped arena's name or a file;
            None: the task's.
        sim_params: the simulator's parameters (None: chapter 4's calibration, or
            :func:`briq.sim.ch5_sim_params` with one robot for chapter 5).
        rulebase: the reward's rule base (a :class:`~briq.fuzzy.RuleBase` or a name).
        render_mode: None or ``"ansi"`` (the world as text).
        options: an installed chapter's own keyword arguments.

    Every argument but ``task`` and ``render_mode`` is the chapter's to take or refuse:
    those given (not None) are passed to its ``env_core``, which names a bad one.

    ``reset(seed=S)`` sets ``self.np_random`` to :func:`briq.sim.sim_rng` ``(S, 0)``, the
    stream ``briq run --seed S`` gives the simulator, and starts a new world (chapters 4
    and 5: a new insect pool); ``reset()`` without a seed goes on with it (the next
    episode, day, habituation and clock), as :func:`briq.sim.run_episodes` does.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}  # noqa: RUF012

    def __init__(
        self,
        task: str = "ch4",
        reward: str | None = None,
        observation: str | None = None,
        arena: Any = None,
        sim_params: Any = None,
        rulebase: Any = None,
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise EnvError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        given = {"reward": reward, "observation": observation, "arena": arena,
                 "sim_params": sim_params, "rulebase": rulebase, **options}  # fmt: skip
        self.core: EnvCore = env_core(
            task, {k: v for k, v in given.items() if v is not None}, n_robots=1
        )
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(self.core.n_actions)
        space = self.core.observation_space
        if space.n is not None:
            self.observation_space: spaces.Space[Any] = spaces.Discrete(space.n)
        elif space.low is not None and space.high is not None:
            self.observation_space = spaces.Box(space.low, space.high, dtype=np.float64)
        else:
            raise EnvError(f"task {task!r}: its observation space has neither n nor low and high")
        self._state: Any = None

    @property
    def task(self) -> Any:
        """The task the env computes with (:class:`~briq.tasks.Ch4Task` or ``Ch5Task``,
        or an installed chapter's)."""
        return self.core.task

    @property
    def setting(self) -> Any:
        """What an arena env (chapters 4 and 5) was made with (:class:`briq.envs._core.Setting`)."""
        return getattr(self.core, "setting", None)

    @property
    def env_state(self) -> Any:
        """The env's whole state (frozen; chapters 4 and 5: an :class:`~briq.envs.EnvState`,
        the pool, the episode under way, its end)."""
        return self._state

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self._np_random = sim_rng(seed, 0)
        self._state, obs, info = self.core.reset(self._state, self.np_random, seed is not None)
        return obs, info

    def step(self, action: Act) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        a = check_action(action, self.core.n_actions)
        self._state, obs, reward, terminated, truncated, info = self.core.step(
            self._state, a, self.np_random
        )
        return obs, reward, terminated, truncated, info

    def render(self) -> str | None:
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the env with render_mode='ansi'")
            return None
        if self._state is None:
            raise EnvError("render() before reset(): call reset() first")
        return self.core.render(self._state)

    def action_masks(self) -> npt.NDArray[np.bool_]:
        """The allowed actions now (chapters 4 and 5, one robot: all of them)."""
        return self.core.action_mask(self._state)
