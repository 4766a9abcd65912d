"""briq's own learners driven through the environments: a robot's, or chapter 5's team.

The learner takes the protocol observation the env puts in ``info["observation"]``
and computes its reward itself (:func:`briq.agents.tabular.step` or
:func:`briq.agents.team.team_step`: the task functions the env calls too), exactly
as behind ``briq run``: each observation gets one step; an episode the learner ends
itself (goal, restricted cell, budget) is closed with its ``end_episode``; one the
simulator ends inside an iteration (a collision, the time-out) is closed as a
failure without a last observation, as :func:`briq.sim.run_episode` sends an
``episode_end`` then. So the same seeds give ``briq run``'s trajectory.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, TypeVar

import numpy as np

from briq.agents.tabular import Learner, LearnerConfig, end_episode, step
from briq.agents.team import Team, TeamConfig, end_team_episode, team_step
from briq.codec import show
from briq.envs._core import EnvError
from briq.sim.episode import ENDS_AT_ONCE, robot_ids
from briq.tasks.observation import Observation

B = TypeVar("B")


@dataclass(frozen=True, slots=True)
class DrivenEpisode:
    """How one driven episode went.

    ``env_return`` sums the env's rewards (every robot's, for a team);
    ``learner_rewards`` are the rewards the learner gave itself, one per rewarded
    action (a team's: each robot's, summed), none for the action a collision or
    time-out cut off.
    """

    result: str
    reason: str
    iterations: int
    env_return: float
    learner_rewards: tuple[float, ...]


# (brain, observation) -> (brain, reward or None, (outcome, reason) or None, action(s))
Decide = Callable[[B, Observation], tuple[B, float | None, tuple[str, str] | None, Any]]
# action(s) -> (reward, ended, info of the first robot)
Act = Callable[[Any], tuple[float, bool, dict[str, Any]]]


def _play(
    brain: B, info: dict[str, Any], decide: Decide[B], act: Act
) -> tuple[B, DrivenEpisode, str]:
    env_return = 0.0
    rewards: list[float] = []
    iterations = 0
    ended = False
    while True:
        if ended and info["end"] in ENDS_AT_ONCE:
            result, reason = str(info["result"]), str(info["end"])
            break
        brain, reward, end, action = decide(brain, info["observation"])
        if reward is not None:
            rewards.append(reward)
        if end is not None:
            result, reason = end
            break
        if ended:  # the simulator saw an end the learner did not: it ends the episode
            result, reason = str(info["result"]), str(info["end"])
            break
        r, ended, info = act(action)
        env_return += r
        iterations += 1
    return brain, DrivenEpisode(result, reason, iterations, env_return, tuple(rewards)), result


def check_same_task(env: Any, task: Any) -> None:
    """Refuse a learner whose task is not the env's: the env would drive the robot to its
    own action points while the learner plans for others (another stand-off, arena or
    reward), and the trajectory would silently not be ``briq run``'s."""
    mine = getattr(getattr(env, "unwrapped", env), "task", None)
    if mine is None or mine == task:
        return
    if type(mine) is not type(task):
        raise EnvError(
            f"the env's task is a {type(mine).__name__}, the learner's a {type(task).__name__}"
        )
    differ = [f.name for f in fields(task) if getattr(mine, f.name) != getattr(task, f.name)]
    raise EnvError(
        "the env's task is not the learner's config.task: they differ in "
        + ", ".join(
            f"{n} ({show(getattr(mine, n), 30)} in the env, {show(getattr(task, n), 30)} in the config)"
            for n in differ
        )
    )


def learner_episode(
    env: Any,
    config: LearnerConfig,
    learner: Learner,
    rng: np.random.Generator,
    *,
    seed: int | None = None,
) -> tuple[Learner, DrivenEpisode]:
    """Reset ``env`` (with ``seed``) and play one episode with briq's chapter-4 learner.

    ``env`` is a :class:`~briq.envs.BeetleEnv` or one made by ``gymnasium.make``;
    ``rng`` is the learner's generator (``briq run --seed S`` uses
    ``numpy.random.default_rng(S)``). Returns the learner after :func:`end_episode`.
    """
    check_same_task(env, config.task)
    _, info = env.reset(seed=seed)

    def decide(lr: Learner, obs: Observation) -> tuple[Learner, float | None, Any, Any]:
        lr, d = step(config, lr, obs, rng)
        end = None if d.outcome is None else (d.outcome, str(d.reason))
        return lr, d.reward, end, d.action

    def act(action: Any) -> tuple[float, bool, dict[str, Any]]:
        _, r, terminated, truncated, info = env.step(action)
        return float(r), bool(terminated or truncated), info

    learner, episode, result = _play(learner, info, decide, act)
    return end_episode(config, learner, result), episode


def team_episode(
    env: Any,
    config: TeamConfig,
    team: Team,
    rng: np.random.Generator,
    *,
    seed: int | None = None,
) -> tuple[Team, DrivenEpisode]:
    """Reset a :class:`~briq.envs.BeetleParallelEnv` (with ``seed``) and play one episode
    with briq's chapter-5 team (:func:`briq.agents.team.team_step`; its masked choice
    never clashes, so the env draws nothing to settle points). Returns the team after
    :func:`~briq.agents.team.end_team_episode` (scores, sharing)."""
    check_same_task(env, config.task)
    _, infos = env.reset(seed=seed)
    ids = robot_ids(config.n_robots)

    def decide(tm: Team, obs: Observation) -> tuple[Team, float | None, Any, Any]:
        tm, d = team_step(config, tm, obs, rng)
        end = None if d.outcome is None else (d.outcome, str(d.reason))
        reward = None if d.rewards is None else float(sum(d.rewards))
        return tm, reward, end, d.actions

    def act(actions: Any) -> tuple[float, bool, dict[str, Any]]:
        _, rew, term, trunc, infos = env.step(dict(zip(ids, actions, strict=True)))
        ended = any(term.values()) or any(trunc.values())
        return float(sum(rew.values())), ended, infos[ids[0]]

    team, episode, result = _play(team, infos[ids[0]], decide, act)
    return end_team_episode(config, team, result), episode
