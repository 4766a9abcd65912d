"""briq's chapter-4 learner, driven through the env, learns: a distribution over seeds.

The measure is an episode's return, the sum of the fuzzy rewards τ (Table 4.1) of
its actions: what Q-learning maximises (undiscounted here). Measured before this
test was written, over seeds 0-15 (60 episodes each, last 10 minus first 10):
the learner +5.0 on average, every seed above 0 (smallest +0.33; seeds 0-3: +5.3,
+4.8, +4.7, +2.0); a uniformly random agent on the same seeds +0.23 on average,
5 seeds of 16 below 0, largest +1.8. So four seeds, each above 0 and their median
above 2.5, tell a learner from a random agent; the seeds are fixed, the outcome
deterministic.
"""

from __future__ import annotations

import statistics

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from briq.agents.tabular import LearnerConfig, init_learner
from briq.envs import BeetleEnv, learner_episode

SEEDS = (0, 1, 2, 3)
EPISODES = 60


def returns(seed: int) -> list[float]:
    env, config = BeetleEnv(), LearnerConfig()
    learner, rng = init_learner(config), np.random.default_rng(seed)
    out = []
    for e in range(EPISODES):
        learner, d = learner_episode(env, config, learner, rng, seed=seed if e == 0 else None)
        out.append(d.env_return)
    assert learner.episode == EPISODES
    return out


def test_the_learner_through_the_env_gains_return_over_60_episodes():
    gains = []
    for seed in SEEDS:
        r = returns(seed)
        gains.append(statistics.fmean(r[-10:]) - statistics.fmean(r[:10]))
    assert all(g > 0 for g in gains), gains
    assert statistics.median(gains) > 2.5, gains
