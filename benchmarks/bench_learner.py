"""One `step` of the chapter-4 learner (reward + update + selection): median latency.

Run:  python benchmarks/bench_learner.py

Observations are recorded first from the tiny follow-the-puff world of the tests
(the insect steps 30 mm toward each action point), then replayed through `step`
and timed call by call; the fuzzy-reward mode (Exp. 1) and the simple mode (Exp. 2)
are reported separately, with the fuzzy reward's own share for reference.
Target (issue #10): one step <= 60 us, pure Python.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import briq
from tests.worlds import follow_world_episode


def config(mode: str) -> briq.LearnerConfig:
    return briq.LearnerConfig(briq.Ch4Task(reward_mode=mode, max_iterations=300))


def record(mode: str, episodes: int, seed: int) -> list[list[briq.Observation]]:
    """Observation sequences of a learner's first episodes (one list per episode)."""
    out = []
    cfg = config(mode)
    learner = briq.init_learner(cfg)
    rng = np.random.default_rng(seed)
    for _ in range(episodes):
        learner, _, _, decisions = follow_world_episode(cfg, learner, rng, record=True)
        out.append(decisions)
    return out


def time_steps(mode: str, episodes: list[list[briq.Observation]], seed: int) -> list[int]:
    cfg = config(mode)
    learner = briq.init_learner(cfg)
    rng = np.random.default_rng(seed)
    times = []
    for obs_list in episodes:
        for obs in obs_list:
            t0 = time.perf_counter_ns()
            learner, d = briq.step(cfg, learner, obs, rng)
            times.append(time.perf_counter_ns() - t0)
            if d.outcome is not None:
                break
        learner = briq.end_episode(cfg, learner, "aborted" if d.outcome is None else d.outcome)
    return times


def main() -> None:
    rb = briq.compile_rulebase(briq.load_rulebase("reward_ch4"))
    fz = []
    for dd, de in np.random.default_rng(0).uniform(-100, 100, (5000, 2)).tolist():
        t0 = time.perf_counter_ns()
        briq.fuzzy_reward(dd, de, rb)
        fz.append(time.perf_counter_ns() - t0)
    print(f"{'what':<34} {'calls':>7} {'median':>10} {'p90':>10} {'x target':>9}")
    for mode in ("fuzzy", "simple"):
        ts = time_steps(mode, record(mode, 20, seed=1), seed=1)
        q = statistics.quantiles(ts, n=10)
        med = statistics.median(ts)
        print(
            f"{'step, ' + mode + ' reward':<34} {len(ts):>7} {med / 1e3:>8.1f}us"
            f" {q[-1] / 1e3:>8.1f}us {med / 60e3:>8.2f}x"
        )
    q = statistics.quantiles(fz, n=10)
    print(
        f"{'fuzzy_reward alone (ch4)':<34} {len(fz):>7} {statistics.median(fz) / 1e3:>8.1f}us {q[-1] / 1e3:>8.1f}us"
    )


if __name__ == "__main__":
    main()
