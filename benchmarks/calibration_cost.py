"""The cost of one evaluation of issue #24's calibration, and its statistics beside the thesis'.

Run:  python benchmarks/calibration_cost.py [--seed 0] [--runs 1]     (about 3 s per run)

One evaluation (``briq.calibration.simulate``) at the shipped defaults: chapter 3's
operator for 10 episodes on ``open_ch3``, both chapter-4 learners for 32 episodes on
``maze_ch4``, and the one-puff probe (2 x 200 trials). It prints the CPU time
(``time.process_time``) and wall time, and every held-in statistic beside the
thesis' (``briq/data/heldin.toml``) with its deviation in raw units (no scale: the
robust scales need prior predictive runs, docs/calibration.md). The cost varies
with the parameters (slower insects make longer episodes); this is the defaults' only.
"""

from __future__ import annotations

import argparse
import time

from briq import calibration


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", type=int, default=1)
    args = ap.parse_args()
    observed = calibration.observed_statistics(calibration.load_heldin())
    cpu, wall = time.process_time(), time.perf_counter()
    sim = calibration.simulate({}, args.seed, runs=args.runs)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    print(
        f"one evaluation, {args.runs} run(s), seed {args.seed}: {cpu:.2f} s CPU, {wall:.2f} s wall"
    )
    print(f"{'statistic':36}  {'briq':>10}  {'thesis':>16}")
    for name in calibration.STATISTICS:
        t = observed[name]
        v = sim[name]
        mine = "-" if v is None else f"{v:.3f}"
        bound = {"point": "", "at_least": ">= ", "at_most": "<= "}[t.kind]
        print(f"{name:36}  {mine:>10}  {bound + f'{t.value:.3f}':>16}")


if __name__ == "__main__":
    main()
