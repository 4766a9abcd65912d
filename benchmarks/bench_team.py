"""A two-robot team step (chapter 5) against the one-robot step (chapter 4): median latency.

Run:  python benchmarks/bench_team.py

Observations are recorded from the simulator's closed loop with a chapter-5 team
(two robots on arena_ch5, seed 1, 10 episodes), then replayed call by call through
``team_step`` and, with robot 2 dropped, through the chapter-4 learner's ``step`` on
the same arena. Both choose, reward and update; the team does it twice (its own
reward and Q-update per robot, the masked choice in turn). Target (issue #13): a
two-robot team step <= 2 x the one-robot step. Sharing, which happens once per
episode, is benchmarks/bench_sharing.py's.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace
from typing import Any

import numpy as np

import briq
from briq import sim
from briq.chapters import controller_params
from briq.protocol import Controller, ControllerState, ObservationMsg


class Recorder:
    """The team's controller, keeping every observation it answers."""

    def __init__(self, inner: Controller) -> None:
        self.inner, self.seen = inner, []

    def respond(self, state: ControllerState, message: Any) -> tuple[ControllerState, Any]:
        if isinstance(message, ObservationMsg):
            self.seen.append(message.observation)
        return self.inner.respond(state, message)


def record(episodes: int, seed: int) -> list[briq.Observation]:
    params = controller_params("ch5", seed=seed)
    cfg, arena = params.config, params.config.task.arena
    rec = Recorder(Controller(params, np.random.default_rng(seed)))
    sim.run_episodes(rec, ControllerState(briq.init_team(cfg)), sim.ArenaStage(arena, sim.ch5_sim_params()),
                     episodes, np.random.default_rng(seed + 1))  # fmt: skip
    return rec.seen


def time_calls(fn: Any, init: Any, end: Any, observations: list[briq.Observation]) -> list[int]:
    state, rng, times = init, np.random.default_rng(3), []
    for obs in observations:
        if obs.spray_start is None and state.episode_start_t is not None:
            state = end(state)  # a new episode began
        t0 = time.perf_counter_ns()
        state, d = fn(state, obs, rng)
        times.append(time.perf_counter_ns() - t0)
        if d.outcome is not None:
            state = end(state)
    return times


def main() -> None:
    obs = record(10, seed=1)
    team_cfg = briq.TeamConfig()
    one_cfg = briq.LearnerConfig(briq.Ch4Task(arena=team_cfg.task.arena))
    solo = [replace(o, others=(), other_headings=(),
                    spray_start=None if o.spray_start is None else replace(o.spray_start, others=()))
            for o in obs]  # fmt: skip
    solo_cfg = briq.TeamConfig(n_robots=1)
    results: dict[str, float] = {}
    for _ in range(3):  # passes apart: a shared machine changes speed from second to second
        t_team = time_calls(
            lambda s, o, r: briq.team_step(team_cfg, s, o, r), briq.init_team(team_cfg),
            lambda s: briq.end_team_episode(team_cfg, s, "aborted"), obs,
        )  # fmt: skip
        t_solo = time_calls(
            lambda s, o, r: briq.team_step(solo_cfg, s, o, r), briq.init_team(solo_cfg),
            lambda s: briq.end_team_episode(solo_cfg, s, "aborted"), solo,
        )  # fmt: skip
        t_one = time_calls(
            lambda s, o, r: briq.step(one_cfg, s, o, r), briq.init_learner(one_cfg),
            lambda s: briq.end_episode(one_cfg, s, "aborted"), solo,
        )  # fmt: skip
        for name, ts in (("team", t_team), ("solo", t_solo), ("one", t_one)):
            results[name] = min(results.get(name, 1e18), statistics.median(ts))
    print(f"{len(obs)} observations from a ch5 run (10 episodes, seed 1); best median of 3 passes")
    print(f"{'what':<44} {'median':>10}")
    print(f"{'team_step, 2 robots (ch5)':<44} {results['team'] / 1e3:>8.1f}us")
    print(f"{'team_step, 1 robot (the same task and code)':<44} {results['solo'] / 1e3:>8.1f}us")
    print(f"{'step, 1 robot (ch4 learner, same arena)':<44} {results['one'] / 1e3:>8.1f}us")
    for name, label in (("solo", "a one-robot team"), ("one", "the ch4 learner")):
        ratio = results["team"] / results[name]
        verdict = "met" if ratio <= 2.0 else "MISSED"
        print(f"ratio two robots / {label}: {ratio:.2f}  (target <= 2.00: {verdict})")


if __name__ == "__main__":
    main()
