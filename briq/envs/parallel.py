"""``BeetleParallelEnv``: chapter 5's two robots on one insect, PettingZoo's parallel API.

The agents are the protocol's robot ids (``epuck1``, ``epuck2``), each with
``Discrete(24)`` actions (8 directions × d1, d2, d3 = 230, 260, 290 mm) and its own
reward: Table 5.1 on robot k's (Δd, Δe) of eq. 5.2–5.3 (:meth:`briq.tasks.Ch5Task.reward`).
The simulator is :func:`briq.sim.ch5_sim_params` (four insects, 15-minute episodes);
one ``step`` is one iteration for both robots (:func:`briq.sim.episode.advance`: both
drive, spray together, wait), so the episode ends for both at once.

Two robots never take the same action point in one iteration (§5.3,
:meth:`~briq.tasks.Ch5Task.allowed_actions`). A parallel API lets both choose at once,
so the env settles a clash after the choice (:func:`settle_points`): when the two
points clash, the robots are put in a random order drawn from ``self.np_random``
(:func:`briq.agents.team.random_order`, the draw the team makes), the first keeps its
point and a later robot whose point is masked gets a uniformly random allowed one;
``infos[agent]["action"]`` is the point it took and ``infos[agent]["replaced"]`` says
whether it was changed. Without a clash nothing is drawn.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from briq.envs._deps import require

require("gymnasium", "briq.envs.BeetleParallelEnv")
require("pettingzoo", "briq.envs.BeetleParallelEnv")

from gymnasium import spaces  # noqa: E402
from pettingzoo import ParallelEnv  # noqa: E402

from briq.agents.team import random_order  # noqa: E402
from briq.envs._core import (  # noqa: E402
    TRUNCATIONS,
    EnvError,
    EnvState,
    Setting,
    check_action,
    env_core,
    info_of,
    observation_of,
    observe,
    pose_bounds,
    pose_vector,
    render_text,
    reset_state,
)
from briq.fuzzy.rulebase import RuleBase  # noqa: E402
from briq.geometry.arena import Arena  # noqa: E402
from briq.sim.episode import advance, robot_ids, sim_rng  # noqa: E402
from briq.sim.model import SimParams  # noqa: E402
from briq.sim.world import pose  # noqa: E402
from briq.tasks.ch4 import STATES, Percept  # noqa: E402
from briq.tasks.ch5 import Ch5Task  # noqa: E402
from briq.tasks.task import Task  # noqa: E402

Obs = npt.NDArray[np.float64] | np.int64


def settle_points(
    task: Task, percept: Percept, chosen: tuple[int, ...], rng: np.random.Generator
) -> tuple[int, ...]:
    """The points the robots take for the points they ``chosen``: the same when no two
    clash (nothing drawn), else settled in a random order (module docstring)."""
    others = [tuple(b for j, b in enumerate(chosen) if j != k) for k in range(len(chosen))]
    if all(a in task.allowed_actions(percept, o) for a, o in zip(chosen, others, strict=True)):
        return chosen
    out = list(chosen)
    taken: list[int] = []
    for k in random_order(len(chosen), rng):
        allowed = task.allowed_actions(percept, tuple(taken))
        if out[k] not in allowed:
            out[k] = allowed[int(rng.integers(len(allowed)))]
        taken.append(out[k])
    return tuple(out)


class BeetleParallelEnv(ParallelEnv):
    """Chapter 5's robots around one simulated insect (module docstring).

    Args:
        reward: ``"fuzzy"`` (Table 5.1, per robot) or ``"none"`` (0; Δd, Δe in infos).
        observation: ``"pose"``: per agent a ``Box`` of the insect's (x, y, heading),
            its own (x, y, heading), the other robot's (x, y, heading) and the
            sub-goal's (x, y), mm and radians in [−π, π]; ``"state"``: ``Discrete(64)``.
        arena, sim_params, rulebase, render_mode: as :class:`briq.envs.BeetleEnv`'s
            (defaults: ``arena_ch5``, :func:`briq.sim.ch5_sim_params`, ``reward_ch5``).
        n_robots: the team's size.
        task: a mode whose chapter's environment is a team's (``ch5``, ``ch5-noshare``:
            the same env, sharing being the learner's; or an installed chapter's).

    ``reset(seed=S)`` sets ``self.np_random`` to :func:`briq.sim.sim_rng` ``(S, 0)``, the
    simulator's stream of ``briq run --mode ch5 --seed S``; ``reset()`` goes on with
    the insect pool.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "name": "briq_beetle_parallel_v0",
        "render_modes": ["ansi"],
        "render_fps": 4,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        reward: str | None = None,
        observation: str | None = None,
        arena: Arena | str | None = None,
        sim_params: SimParams | None = None,
        rulebase: RuleBase | str | None = None,
        render_mode: str | None = None,
        n_robots: int = 2,
        task: str = "ch5",
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise EnvError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        given = {"reward": reward, "observation": observation, "arena": arena,
                 "sim_params": sim_params, "rulebase": rulebase}  # fmt: skip
        core = env_core(task, {k: v for k, v in given.items() if v is not None}, n_robots)
        setting = getattr(core, "setting", None)
        if not isinstance(setting, Setting) or not isinstance(setting.task, Ch5Task):
            raise EnvError(f"task {task!r} is no team's: the parallel env plays chapter 5's")
        self.setting: Setting = setting
        self.render_mode = render_mode
        self.possible_agents: list[str] = list(robot_ids(n_robots))
        self.agents: list[str] = []
        self.np_random: np.random.Generator = np.random.default_rng()  # reset(seed=S) resets it
        self._state: EnvState | None = None
        self._index = {a: k for k, a in enumerate(self.possible_agents)}
        low, high = pose_bounds(self.setting.arena, n_robots)
        self.observation_spaces: dict[str, spaces.Space[Any]] = {
            a: spaces.Discrete(STATES.n)
            if setting.observation == "state"
            else spaces.Box(low, high, dtype=np.float64)
            for a in self.possible_agents
        }
        self.action_spaces: dict[str, spaces.Space[Any]] = {
            a: spaces.Discrete(self.setting.n_actions) for a in self.possible_agents
        }

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The agent's observation space (the same object at every call)."""
        return self.observation_spaces[self.possible_agents[self._agent_index(agent)]]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """The agent's ``Discrete(24)`` (the same object at every call)."""
        return self.action_spaces[self.possible_agents[self._agent_index(agent)]]

    @property
    def task(self) -> Ch5Task:
        t = self.setting.task
        if not isinstance(t, Ch5Task):  # make_setting("ch5", ...) makes a Ch5Task
            raise EnvError(f"task must be a Ch5Task, got {type(t).__name__}")
        return t

    @property
    def env_state(self) -> EnvState | None:
        """The env's whole state (frozen): the pool, the episode under way, its end."""
        return self._state

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Obs], dict[str, dict[str, Any]]]:
        if seed is not None:
            self.np_random = sim_rng(seed, 0)
        self._state = reset_state(self._state, self.setting, self.np_random, seed is not None)
        self.agents = list(self.possible_agents)
        infos = {a: self._info(a, None) for a in self.agents}
        return {a: self._obs(a) for a in self.agents}, infos

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, Obs],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        state = self._state
        if state is None or state.run is None or state.observation is None or state.percept is None:
            raise EnvError("step() before reset(): call reset() first")
        if state.end is not None or not self.agents:
            raise EnvError(f"episode {state.run.episode} has ended ({state.end}): call reset()")
        missing = [a for a in self.agents if a not in actions]
        unknown = [a for a in actions if a not in self._index]
        if missing or unknown:
            raise EnvError(
                f"actions must hold one action per agent ({', '.join(self.agents)}): "
                f"missing {missing}, unknown {unknown}"
            )
        n = self.setting.n_actions
        chosen = tuple(check_action(actions[a], n, f"actions[{a!r}]") for a in self.agents)
        taken = settle_points(self.task, state.percept, chosen, self.np_random)
        insect = state.observation.insect
        targets = tuple(self.task.action_target((insect[0], insect[1]), a) for a in taken)
        s = self.setting
        sprays = (True,) * s.n_robots
        run = advance(state.run, targets, sprays, s.arena, s.params, self.np_random)
        new, rewards = observe(state, run, s)
        self._state = new
        obs, rew, term, trunc, infos = {}, {}, {}, {}, {}
        ended = new.end is not None
        truncated = ended and new.end is not None and new.end[1] in TRUNCATIONS
        for k, a in enumerate(self.agents):
            tau, dd, de = rewards[k]
            obs[a] = self._obs(a)
            rew[a] = 0.0 if s.reward == "none" else float(tau)
            term[a] = ended and not truncated
            trunc[a] = truncated
            infos[a] = self._info(a, (dd, de))
            infos[a]["action"] = taken[k]
            infos[a]["replaced"] = taken[k] != chosen[k]
            infos[a]["target"] = targets[k]
        if ended:
            self.agents = []
        return obs, rew, term, trunc, infos

    def render(self) -> str | None:
        if self.render_mode is None:
            return None
        if self._state is None:
            raise EnvError("render() before reset(): call reset() first")
        return render_text(self.setting, self._state)

    def close(self) -> None:
        pass

    def state(self) -> npt.NDArray[np.float64]:
        """The global state: the pose observation of the first robot (every pose and the
        sub-goal)."""
        st = self._state
        if st is None or st.run is None or st.percept is None:
            raise EnvError("state() before reset(): call reset() first")
        return pose_vector(pose(st.run.world), 0, st.percept.goal)

    # ------------------------------------------------------------------ helpers

    def _agent_index(self, agent: str) -> int:
        try:
            return self._index[agent]
        except KeyError:
            raise EnvError(
                f"agent must be one of {', '.join(self.possible_agents)}, got {agent!r}"
            ) from None

    def _obs(self, agent: str) -> Obs:
        return observation_of(self._state, self.setting, self._agent_index(agent))

    def _info(self, agent: str, changes: tuple[float, float] | None) -> dict[str, Any]:
        info = info_of(self._state, self.setting, changes)
        info["robot"] = self._agent_index(agent)
        info["field"] = self.task.field_of(info["area"])
        return info
