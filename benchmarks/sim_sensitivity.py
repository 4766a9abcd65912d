"""The simulator's sensitivity table (docs/simulator.md): each assumed parameter at half and double.

Run:  python benchmarks/sim_sensitivity.py [--seeds 6] [--jobs 2]     (a few minutes)

For the shipped defaults and for each assumed parameter set to half and to double
its default, three measures, all on fixed seeds (root seed 0):

- operator: the scripted chapter-3 operator's success on open_ch3 under chapter 3's
  protocol (briq.experiments.ch3_params), SEEDS x 10 episodes;
- untrained: the mean iterations of a fresh chapter-4 learner's first 4 episodes on
  maze_ch4 (the thesis' first four averaged 44), SEEDS x 4 episodes;
- learner: the chapter-4 fuzzy learner's success over SEEDS x 32 episodes on maze_ch4.

The first two are calibration targets; the third was never tuned on. The table
shows which assumptions the results depend on.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

import briq
from briq import experiments, sim

ASSUMED = (
    "insect.walk_speed_mm_s",
    "insect.rest_to_walk_per_s",
    "insect.follow_speed_mm_s",
    "insect.follow_mean_s",
    "insect.response_rate_per_s",
    "insect.c_half",
    "insect.p_ignore",
    "insect.sudden_turn_per_s",
    "insect.reactivity_sd_day",
    "insect.p_unreactive_day",
    "insect.body_radius_mm",
    "odor.diffusion_mm2_s",
    "odor.decay_per_s",
    "robot.speed_mm_s",
    "robot.react_s",
    "robot.jet_reach_mm",
    "task.standoff_mm",
)


def _with(name: str, factor: float) -> tuple[sim.SimParams, briq.LearnerConfig]:
    params, task = sim.SimParams(), briq.Ch4Task()
    if name:
        group, key = name.split(".")
        if group == "task":
            task = replace(task, **{key: getattr(task, key) * factor})
        else:
            g = getattr(params, group)
            params = replace(params, **{group: replace(g, **{key: getattr(g, key) * factor})})
    return params, briq.LearnerConfig(task)


def measure(cell: tuple[str, float, int]) -> tuple[str, float, float, float, float]:
    name, factor, seeds = cell
    params, config = _with(name, factor)
    ops = experiments.policy_experiment(
        ("operator",), briq.load_arena("open_ch3"), experiments.ch3_params(params),
        seeds=seeds, episodes=10,
    )  # fmt: skip
    op = [e.result == "success" for r in ops for e in r.by_mode["operator"]]
    runs = experiments.experiment({"ch4": config}, params, seeds=seeds, episodes=32)
    eps = [r.by_mode["ch4"] for r in runs]
    untrained = float(np.mean([e.iterations for run in eps for e in run[:4]]))
    learner = float(np.mean([e.result == "success" for run in eps for e in run]))
    return name, factor, float(np.mean(op)), untrained, learner


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    cells = [("", 1.0, args.seeds)] + [(n, f, args.seeds) for n in ASSUMED for f in (0.5, 2.0)]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = {(n, f): (o, u, lr) for n, f, o, u, lr in pool.map(measure, cells)}
    o, u, lr = rows[("", 1.0)]
    print(f"Seeds: {args.seeds} (root 0). Defaults: operator {100 * o:.0f} %, "
          f"untrained {u:.1f} it., learner {100 * lr:.1f} %.")  # fmt: skip
    print()
    print("| parameter | default | operator success (½ / 2×) | untrained it. (½ / 2×) "
          "| learner success (½ / 2×) |")  # fmt: skip
    print("|---|---|---|---|---|")
    for n in ASSUMED:
        group, key = n.split(".")
        default = getattr(
            briq.Ch4Task() if group == "task" else getattr(sim.SimParams(), group), key
        )
        (o1, u1, l1), (o2, u2, l2) = rows[(n, 0.5)], rows[(n, 2.0)]
        print(f"| {n} | {default:g} | {100 * o1:.0f} % / {100 * o2:.0f} % | {u1:.1f} / {u2:.1f} "
              f"| {100 * l1:.1f} % / {100 * l2:.1f} % |")  # fmt: skip


if __name__ == "__main__":
    main()
