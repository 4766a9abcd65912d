"""How a sweep scales: serial, a process pool and a Dask LocalCluster, 1 to N workers.

Run:  python benchmarks/bench_sweep.py [--cells 4] [--seeds 4] [--episodes 8] [--workers 2]

One chapter-4 sweep (``--cells`` values of ``standoff_mm`` x ``--seeds`` seeds, each task
a seed's ``--episodes`` episodes) is run serially in this process, then on a process
pool and on a Dask ``LocalCluster`` of 1 … ``--workers`` workers (the ``dask`` extra).
Every run's records are checked equal to the serial run's. It prints the wall time,
the speed-up over the serial run, the cost per task, and what travels: the pickled
task a worker receives, the pickled result it sends back and the task's JSON records.
"""

from __future__ import annotations

import argparse
import os
import pickle
import sys
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

from briq import codec, sweeps


def _timed(plan: sweeps.SweepPlan, executor: Executor | None) -> tuple[float, list[Any]]:
    t = time.perf_counter()
    result = sweeps.run_sweep(plan, executor=executor)
    return time.perf_counter() - t, result.records


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    values = [200 + 10 * i for i in range(args.cells)]
    plan = sweeps.plan_sweep("ch4", {"standoff_mm": values}, seeds=args.seeds,
                             episodes=args.episodes)  # fmt: skip
    tasks = sweeps.sweep_tasks(plan)
    done = sweeps.run_task(tasks[0])
    sizes = (len(pickle.dumps(tasks[0])), len(pickle.dumps(done)),
             sum(len(codec.dumps(r)) + 1 for r in done.records))  # fmt: skip
    print(f"sweep: {len(plan.cells)} cells x {plan.seeds} seeds = {plan.n_tasks} tasks of "
          f"{plan.episodes} episodes; {os.cpu_count()} CPUs")  # fmt: skip
    print(f"per task: sent {sizes[0]} B (pickled task), returned {sizes[1]} B (pickled "
          f"records), written {sizes[2]} B of JSON lines")  # fmt: skip
    serial, reference = _timed(plan, None)
    rows = [("serial (this process)", 1, serial)]
    for n in range(1, args.workers + 1):
        with ProcessPoolExecutor(max_workers=n) as pool:
            wall, recs = _timed(plan, pool)
        if recs != reference:
            raise SystemExit("process pool: records differ from the serial run")
        rows.append(("process pool", n, wall))
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        print("(dask.distributed is not installed: pip install 'briq[dask]' for its rows)")
    else:
        for n in range(1, args.workers + 1):
            t = time.perf_counter()
            with (
                LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                             dashboard_address=None) as cluster,
                Client(cluster) as client,
            ):  # fmt: skip
                start = time.perf_counter() - t
                wall, recs = _timed(plan, client.get_executor(pure=False))
            if recs != reference:
                raise SystemExit("dask: records differ from the serial run")
            rows.append((f"dask LocalCluster (+{start:.1f} s to start)", n, wall))
    print()
    print(f"{'executor':<36}{'workers':>8}{'wall s':>9}{'speed-up':>10}{'s/task':>8}")
    for name, n, wall in rows:
        print(f"{name:<36}{n:>8}{wall:>9.2f}{serial / wall:>9.2f}x{wall / plan.n_tasks:>8.3f}")
    print("\nall runs gave the serial run's records")
    return 0


if __name__ == "__main__":
    sys.exit(main())
