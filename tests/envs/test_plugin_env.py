"""A chapter defined outside briq (tests/plugins/toy_chapter, found through its entry
point) is a Gymnasium environment with no line of briq/ changed (#22): ``BeetleEnv``
asks the mode's chapter for its ``env_core``."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import briq.envs  # noqa: E402
from briq.envs import ENV_ID, BeetleEnv, EnvError  # noqa: E402


@pytest.fixture(autouse=True)
def toy(toy_plugin):
    """The toy chapter installed (tests/conftest.py)."""


def test_the_toy_is_made_by_gymnasium_and_passes_its_checker():
    env = gym.make(ENV_ID, task="toy", steps=3)
    assert (env.observation_space, env.action_space) == (gym.spaces.Discrete(2),) * 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


def test_an_episode_of_the_toy_is_its_chapters_task_and_world():
    env = BeetleEnv(task="toy", steps=5, render_mode="ansi")
    lamp, info = env.reset(seed=4)
    rewards, ends = [], []
    for press in range(5):
        button = press % 2
        new_lamp, reward, terminated, truncated, info = env.step(button)
        rewards.append(reward)
        ends.append((terminated, truncated))
        assert reward == float(button == lamp)  # the task's reward, on the lamp seen
        lamp = new_lamp
    assert ends == [(False, False)] * 4 + [(True, False)] and info["end"] == "presses"
    assert env.render() == f"lamp {'on' if lamp else 'off'}, 5 presses\n"
    with pytest.raises(EnvError, match="call reset"):
        env.step(0)
    _, info = env.reset()  # no seed: the world goes on, the next episode
    assert info["episode"] == 1


def test_a_tabular_learner_on_the_toy_env_learns_the_lamp():
    """Not a stub: Q-learning through Gymnasium's API alone finds the matching button."""
    env = BeetleEnv(task="toy", steps=4)
    rng = np.random.default_rng(0)
    q = np.zeros((2, 2))
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        a = int(rng.integers(2)) if rng.random() < 0.2 else int(np.argmax(q[obs]))
        nxt, r, term, trunc, _ = env.step(a)
        q[obs, a] += 0.5 * (r - q[obs, a])
        obs = nxt
        if term or trunc:
            obs, _ = env.reset()
    assert [int(np.argmax(q[s])) for s in (0, 1)] == [0, 1]


def test_the_toy_refuses_an_option_it_does_not_take_and_is_no_team():
    with pytest.raises(EnvError, match=r"task toy: one robot and the option steps only"):
        BeetleEnv(task="toy", reward="fuzzy")
    pytest.importorskip("pettingzoo")
    with pytest.raises(EnvError, match="task toy: one robot and the option steps only"):
        briq.envs.BeetleParallelEnv(task="toy")
