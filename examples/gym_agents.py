"""briq's learner and a random agent trained through the Gymnasium env, side by side.

    pip install -e ".[gym]"
    python examples/gym_agents.py                  # 40 episodes each, seed 0 (~15 s)
    python examples/gym_agents.py --episodes 60 --seed 3

Both agents meet the same insects: one seed through
``env.reset(seed=...)`` gives both the same simulator stream (the one ``briq run
--seed`` gives the simulator). briq's chapter-4 learner is driven with
:func:`briq.envs.learner_episode`, which hands it the protocol observation in
``info["observation"]`` (it computes its own fuzzy reward from it, as behind
``briq run``); the random agent samples ``env.action_space`` with
``info["action_mask"]``. Any other agent plugs in as the random one does: it sees
``obs`` (a Box of poses and the sub-goal, or the state index with
``observation="state"``) and the reward, and returns an action.
"""

from __future__ import annotations

import argparse
import statistics
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import briq.envs  # registers briq/Beetle-v0
from briq.agents.tabular import LearnerConfig, init_learner


def random_agent(env: gym.Env[Any, Any], episodes: int, seed: int) -> list[tuple[str, int, float]]:
    """(result, iterations, return) per episode of uniformly random allowed actions."""
    env.action_space.seed(seed)
    out = []
    for e in range(episodes):
        _, info = env.reset(seed=seed if e == 0 else None)
        ret, done = 0.0, False
        while not done:
            action = env.action_space.sample(mask=info["action_mask"])
            _, reward, terminated, truncated, info = env.step(action)
            ret += float(reward)
            done = terminated or truncated
        out.append((info["result"], info["iterations"], ret))
    return out


def briq_learner(env: gym.Env[Any, Any], episodes: int, seed: int) -> list[tuple[str, int, float]]:
    """(result, iterations, return) per episode of briq's chapter-4 Q-learner (Exp. 1)."""
    config = LearnerConfig()
    learner, rng = init_learner(config), np.random.default_rng(seed)
    out = []
    for e in range(episodes):
        learner, d = briq.envs.learner_episode(
            env, config, learner, rng, seed=seed if e == 0 else None
        )
        out.append((d.result, d.iterations, d.env_return))
    return out


def row(name: str, runs: list[tuple[str, int, float]]) -> list[str]:
    k = min(10, len(runs))
    first = statistics.fmean(r[2] for r in runs[:k])
    last = statistics.fmean(r[2] for r in runs[-k:])
    return [
        name,
        str(len(runs)),
        str(sum(r[0] == "success" for r in runs)),
        f"{statistics.fmean(r[1] for r in runs):.1f}",
        f"{first:+.2f}",
        f"{last:+.2f}",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    agents: dict[str, Callable[[gym.Env[Any, Any], int, int], list[tuple[str, int, float]]]] = {
        "briq learner": briq_learner,
        "random": random_agent,
    }
    rows = [["agent", "episodes", "successes", "iterations/ep", "return first 10", "last 10"]]
    for name, agent in agents.items():
        env = gym.make("briq/Beetle-v0")  # reward="fuzzy": Table 4.1's τ per action
        rows.append(row(name, agent(env, args.episodes, args.seed)))
        env.close()
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    print(f"briq/Beetle-v0, seed {args.seed}: the fuzzy reward's return per episode")
    for r in rows:
        print(
            "  ".join(
                c.ljust(w) if i == 0 else c.rjust(w)
                for i, (c, w) in enumerate(zip(r, widths, strict=True))
            )
        )


if __name__ == "__main__":
    main()
