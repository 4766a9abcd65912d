"""Simulator speed: insect steps per second, closed-loop iterations per second, experiment wall time.

    python benchmarks/bench_sim.py            # the three rows (the experiment takes ~1 min)
    python benchmarks/bench_sim.py --quick    # steps and iterations only

Target (issue #5): >= 50 000 insect steps/s in one process.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np

import briq
from briq import sim


def steps_per_s(with_puff: bool, n: int = 200_000) -> float:
    p = sim.SimParams()
    arena = briq.load_arena("maze_ch4")
    walls = sim.interior_walls(arena)
    rng = np.random.default_rng(0)
    start = sim.Insect(1000.0, 600.0, 0.0, mode=sim.MODES.index("walk"))
    ins = start
    t0 = time.perf_counter()
    for k in range(n):
        if k % 200 == 0:
            ins = start
            puffs = (sim.Puff(1030.0, 600.0, ins.t, 1.0),) if with_puff else ()
        ins = sim.insect_step(ins, puffs, arena, p, rng, walls)
    return n / (time.perf_counter() - t0)


def loop_rates(episodes: int = 16) -> tuple[float, float]:
    """(iterations/s, insect steps/s) of `briq run`'s loop, learner and controller included."""
    config = briq.LearnerConfig()
    p = sim.SimParams()
    t0 = time.perf_counter()
    eps, _ = briq.learn_on_sim(
        "ch4", config, p, episodes, np.random.default_rng(1), sim.sim_rng(1, 0)
    )
    dt = time.perf_counter() - t0
    sim_s = sum(e.lap_s for e in eps)
    return sum(e.iterations for e in eps) / dt, sim_s / p.insect.dt_s / dt


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    rows = []
    quiet = steps_per_s(False)
    rows.append(("insect_step, no odor", f"{quiet:,.0f} steps/s", f"{quiet / 50_000:.2f}x target"))
    puffed = steps_per_s(True)
    rows.append(
        ("insect_step, one puff", f"{puffed:,.0f} steps/s", f"{puffed / 50_000:.2f}x target")
    )
    its, loop_steps = loop_rates()
    rows.append(
        ("briq run loop (16 episodes)", f"{its:,.0f} iterations/s", f"{loop_steps:,.0f} steps/s")
    )
    if not args.quick:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "briq.cli", "experiment", "ch4", "--seeds", "20"],
                       check=True, stdout=subprocess.DEVNULL)  # fmt: skip
        rows.append(
            (
                "briq experiment ch4 --seeds 20",
                f"{time.perf_counter() - t0:.1f} s wall",
                "2 workers",
            )
        )
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    for a, b, c in rows:
        print(f"{a:<{w0}}  {b:>{w1}}  {c}")


if __name__ == "__main__":
    main()
