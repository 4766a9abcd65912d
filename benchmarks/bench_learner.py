"""One `step` of the chapter-4 learner (reward + update + selection): median latency.

Run:  python benchmarks/bench_learner.py

Observations are recorded first from the tiny follow-the-puff world of the tests
(the insect steps 30 mm toward each action point), then replayed through `step`
and timed call by call; the fuzzy-reward mode (Exp. 1) and the simple mode (Exp. 2)
are reported separately, with the fuzzy reward's own share for reference. Each mode
runs through ``briq.step`` (the C kernel when it was built) and through
``briq.learner.step_reference`` (the Python code), with their ratio.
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


def record(mode: str, episodes: int, seed: int) -> list[list[briq.Observation]]:
    """Observation sequences of a learner's first episodes (one list per episode)."""
    out = []
    learner = briq.init_learner(briq.LearnerConfig(reward_mode=mode, max_iterations=300))
    rng = np.random.default_rng(seed)
    for _ in range(episodes):
        learner, _, _, decisions = follow_world_episode(learner, rng, record=True)
        out.append(decisions)
    return out


def time_steps(
    mode: str, episodes: list[list[briq.Observation]], seed: int, step=briq.step
) -> list[int]:
    learner = briq.init_learner(briq.LearnerConfig(reward_mode=mode, max_iterations=300))
    rng = np.random.default_rng(seed)
    times = []
    for obs_list in episodes:
        for obs in obs_list:
            t0 = time.perf_counter_ns()
            learner, d = step(learner, obs, rng)
            times.append(time.perf_counter_ns() - t0)
            if d.outcome is not None:
                break
        learner = briq.end_episode(learner, "aborted" if d.outcome is None else d.outcome)
    return times


def main() -> None:
    rb = briq.compile_rulebase(briq.load_rulebase("reward_ch4"))
    fz = []
    for dd, de in np.random.default_rng(0).uniform(-100, 100, (5000, 2)).tolist():
        t0 = time.perf_counter_ns()
        briq.fuzzy_reward(dd, de, rb)
        fz.append(time.perf_counter_ns() - t0)
    kernel = "C kernel" if briq.learner.HAS_KERNEL else "no C kernel"
    print(f"{'what':<34} {'calls':>7} {'median':>10} {'p90':>10} {'x step':>8}")
    for mode in ("fuzzy", "simple"):
        eps = record(mode, 20, seed=1)
        base = None
        for label, fn in (
            (f"step, {mode} reward ({kernel})", briq.step),
            (f"step_reference, {mode} reward", briq.learner.step_reference),
        ):
            ts = time_steps(mode, eps, seed=1, step=fn)
            q = statistics.quantiles(ts, n=10)
            med = statistics.median(ts)
            base = med if base is None else base
            print(
                f"{label:<34} {len(ts):>7} {med / 1e3:>8.1f}us {q[-1] / 1e3:>8.1f}us"
                f" {med / base:>7.1f}x"
            )
    q = statistics.quantiles(fz, n=10)
    print(
        f"{'fuzzy_reward alone (ch4)':<34} {len(fz):>7} {statistics.median(fz) / 1e3:>8.1f}us {q[-1] / 1e3:>8.1f}us"
    )


if __name__ == "__main__":
    main()
