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

from briq.chapters import controller_params
from briq.chapters.ch6 import learning_off
from briq.experiments_ch6 import act_paths, block_distances
from briq.protocol import Controller, ControllerParams, ControllerState
from briq.sim import run_episodes
from briq.tasks.ch6 import MOTIONS, N_RANGES, N_SECTIONS, action_position


class TowardGoal:
    """The learner's perception and goal, but the cell is the one in the goal's direction,
    nearest range: the ch6 controller's reply rewritten (and what it learns from)."""

    def __init__(self, params: ControllerParams, rng: np.random.Generator) -> None:
        self.inner = Controller(params, rng)
        self.task = params.config.hier.params

    def respond(self, state: ControllerState, message: object) -> tuple[ControllerState, dict]:
        state, reply = self.inner.respond(state, message)
        if reply.get("type") != "actions":
            return state, reply
        a = reply["actions"][0]
        x, y, h = a["insect"]["x"], a["insect"]["y"], a["insect"]["heading"]
        rel = (math.degrees(math.atan2(a["goal"]["y"] - y, a["goal"]["x"] - x)) - h) % 360.0
        width = 360.0 / N_SECTIONS
        cell = N_RANGES * (int(((rel + width / 2.0) % 360.0) // width) % N_SECTIONS)
        hier = state.learner.hier
        if hier.pending is not None:  # the learner just acted: it learns from this cell
            hier = replace(hier, pending=hier.pending._replace(cell=cell))
        state = replace(state, learner=replace(state.learner, hier=hier))
        tx, ty = action_position((x, y, h), cell, self.task)
        return state, {**reply, "actions": [{**a, "target": {"x": tx, "y": ty}, "cell": cell}]}


def run(agent, params: ControllerParams, iterations: int, sim_rng: np.random.Generator):
    """``iterations`` actions of ``agent`` on chapter 6's stage: (records, final state)."""
    records: list[dict] = []
    stage = params.chapter.stage(params.config, None)
    start = ControllerState(params.chapter.init(params.config))
    _, state = run_episodes(agent, start, stage, None, sim_rng, on_record=records.append,
                            iterations=iterations)  # fmt: skip
    return records, state


def motions_table(params: ControllerParams) -> None:
    cfg = params.config
    off = replace(params, config=replace(cfg, hier=learning_off(cfg.hier)))  # counts kept
    _, state = run(Controller(off, np.random.default_rng(1)), off, 4000, np.random.default_rng(2))
    tries, succ = np.array(state.learner.hier.tries), np.array(state.learner.hier.successes)
    print("1. success rate per motion and cell, learning off, 4000 iterations")
    print("   (rows: distance range near -> far; columns: section 0 ahead, 1-3 left, 4-6 right)")
    for m, name in enumerate(MOTIONS):
        rate = succ[m] / np.maximum(tries[m], 1)
        print(f"   {name}: {succ[m].sum()}/{tries[m].sum()} = {succ[m].sum() / tries[m].sum():.1%}")
        for j in range(N_RANGES):
            print("     " + " ".join(f"{rate[N_RANGES * k + j]:5.2f}" for k in range(N_SECTIONS)))


def reference(params: ControllerParams, seeds: int) -> None:
    track = params.config.track
    print(f"2. mean distance to the trajectory over 747 iterations (mm), {seeds} seeds")
    rows: dict[str, list[float]] = {"learner": [], "no learning": [], "toward the goal": []}
    off = replace(params, config=replace(params.config, learn=False))
    for seed in range(seeds):
        for name, p, make in (
            ("learner", params, Controller),
            ("no learning", off, Controller),
            ("toward the goal", params, TowardGoal),
        ):
            records, _ = run(make(p, np.random.default_rng(100 + seed)), p, 747,
                             np.random.default_rng(seed))  # fmt: skip
            rows[name].append(float(np.mean(block_distances(act_paths(records), track, 747))))
    for name, v in rows.items():
        print(f"   {name:<16} {np.mean(v):6.0f}   per seed: {' '.join(f'{x:.0f}' for x in v)}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=4)
    args = ap.parse_args()
    params = controller_params("ch6")
    motions_table(params)
    reference(params, args.seeds)
