"""Chapter 6 on the simulator: what the simulated insect lets a learner learn (docs/simulator.md).

Run:  python benchmarks/ch6_diagnostics.py [--seeds 4]

1. Which of the five motions a puff from each of the 21 cells produces: the agent
   with learning off (random motions, random walks over the cells) for 4000
   iterations, its tries and successes per motion and cell.
2. The mean distance to the trajectory of a scripted reference that always sprays
   from the nearest-range cell in the goal's direction, against the learner and
   against no learning, per seed over 747 iterations.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import numpy as np

from briq.agents.hierarchical import HierAgent, HierConfig, HierState, init_hier
from briq.experiments_ch6 import BaselineAgent, baseline_config, block_distances
from briq.sim.ch6 import Ch6SimParams, load_track, run_ch6
from briq.tasks.ch6 import (
    MOTIONS,
    N_RANGES,
    N_SECTIONS,
    Act,
    Ch6Observation,
    Search,
    action_position,
    load_ch6_params,
)


class TowardGoal:
    """The learner's perception and goal, but the cell is the one in the goal's direction, nearest range."""

    def __init__(self, cfg: HierConfig, rng: np.random.Generator) -> None:
        self.inner = HierAgent(cfg, rng)
        self.params = cfg.params

    def decide(self, state: HierState, obs: Ch6Observation) -> tuple[HierState, Act | Search]:
        state, d = self.inner.decide(state, obs)
        if isinstance(d, Search):
            return state, d
        x, y, h = d.insect
        rel = (math.degrees(math.atan2(d.goal[1] - y, d.goal[0] - x)) - h) % 360.0
        width = 360.0 / N_SECTIONS
        cell = N_RANGES * (int(((rel + width / 2.0) % 360.0) // width) % N_SECTIONS)
        if state.pending is not None:  # the learner just acted: it learns from this cell
            state = replace(state, pending=state.pending._replace(cell=cell))
        return state, d._replace(target=action_position(d.insect, cell, self.params), cell=cell)

    def new_episode(self, state: HierState) -> HierState:
        return self.inner.new_episode(state)


def motions_table(cfg: HierConfig) -> None:
    track = load_track("track_ch6")
    agent = HierAgent(baseline_config(cfg), np.random.default_rng(1))
    run = run_ch6(
        agent, init_hier(), cfg.params, track, Ch6SimParams(), 4000, np.random.default_rng(2)
    )
    tries, succ = np.array(run.state.tries), np.array(run.state.successes)
    print("1. success rate per motion and cell, learning off, 4000 iterations")
    print("   (rows: distance range near -> far; columns: section 0 ahead, 1-3 left, 4-6 right)")
    for m, name in enumerate(MOTIONS):
        rate = succ[m] / np.maximum(tries[m], 1)
        print(f"   {name}: {succ[m].sum()}/{tries[m].sum()} = {succ[m].sum() / tries[m].sum():.1%}")
        for j in range(N_RANGES):
            print("     " + " ".join(f"{rate[N_RANGES * k + j]:5.2f}" for k in range(N_SECTIONS)))


def reference(cfg: HierConfig, seeds: int) -> None:
    track = load_track("track_ch6")
    print(f"2. mean distance to the trajectory over 747 iterations (mm), {seeds} seeds")
    rows = {"learner": [], "no learning": [], "toward the goal": []}
    for seed in range(seeds):
        for name, make in (
            ("learner", HierAgent),
            ("no learning", BaselineAgent),
            ("toward the goal", TowardGoal),
        ):
            run = run_ch6(make(cfg, np.random.default_rng(100 + seed)), init_hier(), cfg.params, track,
                          Ch6SimParams(), 747, np.random.default_rng(seed))  # fmt: skip
            rows[name].append(float(np.mean(block_distances(run, track, 747))))
    for name, v in rows.items():
        print(f"   {name:<16} {np.mean(v):6.0f}   per seed: {' '.join(f'{x:.0f}' for x in v)}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=4)
    args = ap.parse_args()
    track = load_track("track_ch6")
    cfg = HierConfig(load_ch6_params(), track.points, track.closed)
    motions_table(cfg)
    reference(cfg, args.seeds)
