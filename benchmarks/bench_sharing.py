"""One round of chapter 5's knowledge sharing (Algorithm 5): measures + scores + merge.

Run:  python benchmarks/bench_sharing.py            (full: about a minute)
      python benchmarks/bench_sharing.py --quick    (fewer repeats, no 1000-robot rows)

A round is `briq.sharing_round(q, rewards_lists)`: the measures of eq. 5.10-5.14 from
ragged per-(robot, field) reward lists (Python lists of 35-45 floats in [-1, 1]), the
expertise scores of eq. 5.19-5.21 (Table 5.2's exact centroid) and the shared tables of
eq. 5.22-5.23, on 64-state x 24-action Q-tables (chapter 5's 24 action points). Each
timing is `timeit` with repeats: min (the machine's best) and median (its usual) per
round. Prints the issue's targets beside the measurements, the three stages' shares
for them, and how a round grows with robots and fields.

Targets (issue #13): 2 robots x 3 fields <= 200 us; 100 robots x 10 fields <= 5 ms.
"""

from __future__ import annotations

import argparse
import statistics
import time
import timeit

import numpy as np

import briq

STATES, ACTIONS = 64, 24
TARGETS = {(2, 3): 200e-6, (100, 10): 5e-3}


def problem(robots: int, fields: int, seed: int = 5):
    rng = np.random.default_rng(seed + 1000 * robots + fields)
    lists = [
        [rng.uniform(-1, 1, int(rng.integers(35, 46))).tolist() for _ in range(fields)]
        for _ in range(robots)
    ]
    q = rng.normal(size=(robots, fields, STATES, ACTIONS))
    q.setflags(write=False)
    return q, lists


def timed(fn, repeats: int, budget_s: float = 0.2) -> tuple[float, float]:
    """(min, median) seconds per call over ``repeats`` runs of a loop lasting ~budget_s."""
    fn()  # warm-up: compile caches, first allocations
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    number = max(1, int(budget_s / one))
    runs = [t / number for t in timeit.repeat(fn, number=number, repeat=repeats)]
    return min(runs), statistics.median(runs)


def calibration() -> float:
    """Seconds for sum(range(10**6)): how fast this machine runs Python right now."""
    t0 = time.perf_counter()
    sum(range(10**6))
    return time.perf_counter() - t0


def fmt(seconds: float) -> str:
    if seconds < 1e-3:
        return f"{seconds * 1e6:8.1f} us"
    return f"{seconds * 1e3:8.2f} ms"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 repeats, no 1000-robot rows")
    args = ap.parse_args()
    repeats = 3 if args.quick else 7

    calib = min(calibration() for _ in range(3))
    print(
        f"# numpy {np.__version__}; this machine runs sum(range(10**6)) in {calib * 1e3:.1f} ms "
        "(a recent desktop: ~10 ms); shared machines change speed by 2x from one second "
        "to the next, so each target is measured in 3 passes apart and the best pass kept"
    )

    print("\nTargets (issue #13): one sharing round, 64 x 24 tables, ~40 rewards per list")
    print(
        f"{'robots x fields':<16} {'min':>11} {'median':>11} {'target':>11}  {'':<7}"
        f"{'measures':>11} {'scores':>11} {'merge':>11}"
    )
    problems = {rf: problem(*rf) for rf in TARGETS}
    best_pass: dict[tuple[int, int], tuple[float, float, list[float]]] = {}
    for _ in range(1 if args.quick else 3):
        for rf, (q, lists) in problems.items():
            best, med = timed(lambda q=q, lists=lists: briq.sharing_round(q, lists), repeats)
            avg, cnt, pst = briq.measures_of(lists)
            scores = briq.expertise_score(avg, cnt, pst)
            parts = [
                timed(lambda lists=lists: briq.measures_of(lists), repeats)[0],
                timed(lambda a=avg, c=cnt, p=pst: briq.expertise_score(a, c, p), repeats)[0],
                timed(lambda q=q, s=scores: briq.share_knowledge(q, s), repeats)[0],
            ]
            if rf not in best_pass or best < best_pass[rf][0]:
                best_pass[rf] = (best, med, parts)
    for (r, f), target in TARGETS.items():
        best, med, parts = best_pass[(r, f)]
        verdict = "met" if best <= target else "MISSED"
        print(
            f"{f'{r} x {f}':<16} {fmt(best)} {fmt(med)} {fmt(target)}  {verdict:<7}"
            + "".join(f"{fmt(p)}" for p in parts)
        )
    print(
        "(met/missed on the min; measures/scores/merge: min of each stage alone, same pass; "
        f"sum(range(10**6)) now {calibration() * 1e3:.1f} ms)"
    )

    robots = (2, 10, 100) if args.quick else (2, 10, 100, 1000)
    fields = (1, 3, 10)
    print("\nGrowth: min (median) per round")
    print(
        f"{'robots':>7} " + " ".join(f"{f'{f} field' + ('s' if f > 1 else ''):>22}" for f in fields)
    )
    for r in robots:
        cells = []
        for f in fields:
            q, lists = problem(r, f)
            best, med = timed(
                lambda q=q, lists=lists: briq.sharing_round(q, lists),
                repeats,
                budget_s=0.2 if r < 1000 else 0.05,
            )
            cells.append(f"{fmt(best).strip()} ({fmt(med).strip()})")
        print(f"{r:>7} " + " ".join(f"{c:>22}" for c in cells))


if __name__ == "__main__":
    main()
