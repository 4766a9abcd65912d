"""briq's own chapter-4 learner driven through a :class:`~briq.envs.BeetleEnv`.

The learner takes the protocol observation the env puts in ``info["observation"]``
and computes its reward itself (:func:`briq.agents.tabular.step`, the same task
functions the env calls), exactly as it does behind ``briq run``: each observation
gets one ``step``; an episode the learner ends itself (goal, restricted cell,
budget) is closed with :func:`~briq.agents.tabular.end_episode`; one the simulator
ends inside an iteration (a collision, the 25-minute time-out) is closed as a
failure without a last observation, as :func:`briq.sim.run_episode` sends the
learner an ``episode_end`` then. So the same seeds give ``briq run``'s trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from briq.agents.tabular import Learner, LearnerConfig, end_episode, step
from briq.sim.episode import ENDS_AT_ONCE


@dataclass(frozen=True, slots=True)
class DrivenEpisode:
    """How one episode driven by :func:`learner_episode` went.

    ``env_return`` sums the env's rewards; ``learner_rewards`` are the rewards the
    learner gave itself (one per action it was rewarded for: none for the action a
    collision or time-out cut off).
    """

    result: str
    reason: str
    iterations: int
    env_return: float
    learner_rewards: tuple[float, ...]


def learner_episode(
    env: Any,
    config: LearnerConfig,
    learner: Learner,
    rng: np.random.Generator,
    *,
    seed: int | None = None,
) -> tuple[Learner, DrivenEpisode]:
    """Reset ``env`` (with ``seed``) and play one episode with briq's learner.

    ``env`` is a :class:`~briq.envs.BeetleEnv` or one made by ``gymnasium.make``;
    ``rng`` is the learner's generator (``briq run --seed S`` uses
    ``numpy.random.default_rng(S)``). Returns the learner after :func:`end_episode`.
    """
    _, info = env.reset(seed=seed)
    env_return = 0.0
    rewards: list[float] = []
    iterations = 0
    ended = False
    while True:
        if ended and info["end"] in ENDS_AT_ONCE:
            result, reason = str(info["result"]), str(info["end"])
            break
        learner, decision = step(config, learner, info["observation"], rng)
        if decision.reward is not None:
            rewards.append(decision.reward)
        if decision.outcome is not None:
            result, reason = decision.outcome, str(decision.reason)
            break
        if ended:  # the simulator saw an end the learner did not: it ends the episode
            result, reason = str(info["result"]), str(info["end"])
            break
        _, r, terminated, truncated, info = env.step(decision.action)
        env_return += float(r)
        iterations += 1
        ended = bool(terminated or truncated)
    learner = end_episode(config, learner, result)
    return learner, DrivenEpisode(result, reason, iterations, env_return, tuple(rewards))
