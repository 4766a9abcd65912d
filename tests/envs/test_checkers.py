"""The ecosystems' own checkers: Gymnasium's check_env, PettingZoo's parallel tests.

Every warning is an error here: ``check_env`` reports most of what it finds as
warnings, and the issue asks for "no warnings".
"""

from __future__ import annotations

import warnings

import pytest

gym = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

import briq.envs  # noqa: E402
from briq.envs import ENV_ID, BeetleEnv  # noqa: E402


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"observation": "state"},
        {"reward": "simple"},
        {"reward": "none", "render_mode": "ansi"},
        {"task": "ch5"},
        {"task": "ch5", "observation": "state"},
    ],
    ids=lambda k: ",".join(f"{a}={b}" for a, b in k.items()) or "defaults",
)
def test_check_env_passes_without_a_warning(kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(ENV_ID, **kwargs)
        check_env(env.unwrapped)  # through gym.make: it has a spec, its render modes are checked
        env.close()


def test_check_env_passes_on_a_bare_env_too():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # a bare env has no spec: check_env warns that it cannot test the render modes
        warnings.filterwarnings("ignore", message=".*not having a spec.*")
        check_env(BeetleEnv(observation="state"))


def test_gym_make_wraps_the_env_and_steps_through_the_wrappers():
    env = gym.make(ENV_ID)
    assert type(env.unwrapped) is BeetleEnv
    assert env.spec.id == "briq/Beetle-v0"
    assert env.spec.max_episode_steps is None  # the limit is simulated time, in the env
    obs, _ = env.reset(seed=0)
    assert obs in env.observation_space
    obs, r, _terminated, _truncated, info = env.step(0)
    assert obs in env.observation_space and isinstance(r, float)
    assert info["iterations"] == 1


def test_register_envs_again_is_a_no_op():
    spec = gym.spec(ENV_ID)
    briq.envs.register_envs()
    assert gym.spec(ENV_ID) is spec


@pytest.mark.parametrize("observation", ["pose", "state"])
def test_parallel_api_test(observation):
    from briq.envs import BeetleParallelEnv

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(BeetleParallelEnv(observation=observation), num_cycles=1000)


def test_parallel_seed_test():
    from briq.envs import BeetleParallelEnv

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_seed_test(lambda: BeetleParallelEnv(), num_cycles=500)
