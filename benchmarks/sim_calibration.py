"""The simulator's calibration targets (docs/simulator.md, issue #12), measured.

Run:  python benchmarks/sim_calibration.py [--seeds 20]      (about a minute)

Calibration aimed at these three targets only:

1. the scripted operator on open_ch3 under chapter 3's protocol: about 80 %
   success with laps of 2-4 minutes (Table 3.1), failing on unreactive insect-days;
2. an untrained chapter-4 learner on maze_ch4: about 40 iterations per episode
   (the thesis' first four episodes: 57, 18, 37, 31 and 109, 15, 77, 11);
3. about 9 s per iteration (Tables 4.3-4.4: 8.97 and 9.19 s).

The operator's numbers are also what `briq experiment ch3` prints (with the random
policy beside it); the learner's first episodes come from the chapter-4 learner
in `briq.experiment`, as `briq experiment ch4` runs it.
"""

from __future__ import annotations

import argparse

import numpy as np

import briq
from briq import experiments, sim


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    params = sim.SimParams()
    ops = experiments.policy_experiment(
        ("operator",), briq.load_arena("open_ch3"), experiments.ch3_params(params),
        seeds=args.seeds, episodes=10,
    )  # fmt: skip
    op = [e for r in ops for e in r.by_mode["operator"]]
    k = sum(e.result == "success" for e in op)
    laps = [e.lap_s for e in op if e.result == "success"]
    fails = [e for e in op if e.result != "success"]
    unre = sum(e.reactivity < experiments.UNREACTIVE for e in fails)
    q = " / ".join(f"{v:.0f}" for v in np.percentile(laps, [10, 50, 90]))
    lo_s, hi_s = experiments.LAP_WINDOW_S
    within = np.mean([lo_s <= v <= hi_s for v in laps])
    runs = experiments.experiment(
        {"ch4": briq.LearnerConfig(briq.Ch4Task())}, params, seeds=args.seeds, episodes=4
    )
    first = [e for r in runs for e in r.by_mode["ch4"]]
    its = [e.iterations for e in first]
    per_it = sum(e.lap_s for e in first) / sum(its)
    print("| target | thesis | briq |")
    print("|---|---|---|")
    print(
        f"| 1. operator success, open_ch3 | 8/10 = 80 % | {k}/{len(op)} = {100 * k / len(op):.1f} % |"
    )
    print(
        f"| 1. laps of successes, 10/50/90 % | 146 / 187 / 226 s | {q} s ({100 * within:.0f} % within 2:00-4:12) |"
    )
    print(f"| 1. failures on unreactive insect-days | 2 of 2 | {unre} of {len(fails)} |")
    spread = f"{np.mean(its):.1f} ({min(its)}-{max(its)})"
    print(f"| 2. untrained learner, iterations per episode (first 4) | 44.4 (11-109) | {spread} |")
    print(f"| 3. seconds per iteration (those episodes) | 8.97, 9.19 | {per_it:.2f} |")


if __name__ == "__main__":
    main()
