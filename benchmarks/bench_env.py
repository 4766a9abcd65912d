"""Env steps per second: ``gym.make("briq/Beetle-v0")`` beside a trivial Box env.

Run:  python benchmarks/bench_env.py [--steps N] [--repeat R] [--profile]

Both envs are made by ``gymnasium.make`` in the same run, so both go through the
same wrappers (the passive env checker, the order enforcer); the trivial env
(``briq-bench/Trivial-v0``: a 8-number Box observation, ``Discrete(8)``, no work)
measures what those wrappers cost per step, the anchor of the comparison. Also the
bare :class:`briq.envs.BeetleEnv` (no wrappers), and with ``--profile`` where the
time of a BeetleEnv step goes (cProfile, by cumulative time, the simulator's
functions and the env's shell).

Each rate is the best of ``--repeat`` runs (the machine may be shared). Actions
are drawn from a seeded generator (the same ones in every run); an episode's end is followed by a
``reset()`` (counted in the time, not as a step).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import briq.envs  # noqa: F401  (registers briq/Beetle-v0)
from briq.envs import ENV_ID, BeetleEnv

TRIVIAL_ID = "briq-bench/Trivial-v0"


class TrivialEnv(gym.Env[np.ndarray, int]):
    """A Box observation, Discrete actions, a fixed episode length: nothing to compute."""

    metadata = {"render_modes": []}  # noqa: RUF012

    def __init__(self, length: int = 40) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, shape=(8,), dtype=np.float64)
        self.action_space = spaces.Discrete(8)
        self.length, self.t = length, 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(8), {}

    def step(self, action: int):
        self.t += 1
        return np.full(8, 0.5), 0.0, self.t >= self.length, False, {}


def steps_per_second(env: Any, steps: int, seed: int = 0) -> tuple[float, int]:
    """(steps/s, episodes) over ``steps`` steps of random actions, resets included."""
    rng = np.random.default_rng(seed)
    n = env.action_space.n
    env.reset(seed=seed)
    episodes = 1
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(int(rng.integers(n)))
        if terminated or truncated:
            env.reset()
            episodes += 1
    return steps / (time.perf_counter() - t0), episodes


def profile(steps: int) -> str:
    env = BeetleEnv()
    pr = cProfile.Profile()
    pr.enable()
    steps_per_second(env, steps)
    pr.disable()
    out = io.StringIO()
    stats = pstats.Stats(pr, stream=out)
    cum = {}
    for (file, _, func), (_, _, _, ct, _) in stats.stats.items():  # type: ignore[attr-defined]
        if (file.endswith("envs/beetle.py") and func in ("step", "reset")) or func in (
            "advance", "observe", "begin_episode", "start",
        ):  # fmt: skip
            cum[func] = cum.get(func, 0.0) + ct
    total = cum["step"] + cum["reset"]
    sim_s = cum["advance"] + cum["begin_episode"]
    task_s = cum["observe"] + cum["start"] - cum["begin_episode"]
    print(
        f"where a step's time goes ({steps} steps and their resets, {total:.2f} s under cProfile):"
    )
    shell_s = total - sim_s - task_s
    print(f"  simulator (sim.episode.advance: drive, spray, wait)  {100 * sim_s / total:5.1f} %")
    print(f"  task (perceive; reward: Δd, Δe, fuzzy centroid)      {100 * task_s / total:5.1f} %")
    print(f"  env shell (checks, obs vector, info, pool)           {100 * shell_s / total:5.1f} %")
    print()
    stats.sort_stats("cumulative").print_stats(22)
    return out.getvalue()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    if TRIVIAL_ID not in gym.registry:
        gym.register(TRIVIAL_ID, entry_point=TrivialEnv)
    rows = []

    def best(make: Any, steps: int) -> tuple[float, int]:  # best of --repeat, interleaved
        return max(steps_per_second(make(), steps) for _ in range(args.repeat))

    trivial, _ = best(lambda: gym.make(TRIVIAL_ID), 50 * args.steps)
    bare_trivial, _ = best(TrivialEnv, 50 * args.steps)
    made, ep_made = best(lambda: gym.make(ENV_ID), args.steps)
    bare, ep_bare = best(BeetleEnv, args.steps)
    rows.append(("TrivialEnv, bare", bare_trivial, 50 * args.steps, "-"))
    rows.append((f"gym.make({TRIVIAL_ID!r})", trivial, 50 * args.steps, "-"))
    rows.append(("BeetleEnv, bare", bare, args.steps, ep_bare))
    rows.append((f"gym.make({ENV_ID!r})", made, args.steps, ep_made))
    print(f"{'env':<36} {'steps/s':>12} {'steps':>8} {'episodes':>9}")
    for name, rate, n, eps in rows:
        print(f"{name:<36} {rate:>12,.0f} {n:>8} {eps!s:>9}")
    wrappers_us = 1e6 / trivial - 1e6 / bare_trivial
    print()
    print(f"ratio trivial / Beetle (both through gym.make): {trivial / made:,.0f}")
    print(f"wrappers' cost per step (trivial made - bare): {wrappers_us:.1f} us")
    print(f"BeetleEnv step: {1e3 / made:.2f} ms through gym.make, {1e3 / bare:.2f} ms bare; "
          f"the wrappers are {100 * wrappers_us / (1e6 / made):.2f} % of it")  # fmt: skip
    if args.profile:
        print()
        print(profile(args.steps))


if __name__ == "__main__":
    main()
