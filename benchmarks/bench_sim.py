"""Simulator cost: CPU per simulated iteration and per insect step, against an earlier commit.

    python benchmarks/bench_sim.py                              # this checkout only
    git worktree add /tmp/briq-before 7d38153                   # the commit before #23
    python benchmarks/bench_sim.py --baseline /tmp/briq-before  # interleaved, as ratios
    python benchmarks/bench_sim.py --baseline /tmp/briq-before --python /tmp/np126/bin/python

Each measurement runs in a child process of ``--python`` (default: this one) that
imports briq from one source tree (this checkout's, or ``--baseline``'s: the folder
that holds ``briq/``), runs one workload and reports its CPU time
(``time.process_time``, so a busy machine adds less noise than to wall time), the
iterations and insect steps it simulated, and a SHA-256 digest of every record the
loop produced (each observation, reply and path point, ``codec.dumps``-ed; its own
CPU time is taken out of the workload's). The
rounds interleave the two trees (ABBA order), and the table gives the medians, the
ratio ``baseline / this`` and whether the digests agree: a pure optimisation must
print ``same`` in every row.

Workloads (each on a fixed seed):

- ``ch4``: chapter 4's learner (fuzzy reward) on ``maze_ch4``, ``--episodes`` episodes;
- ``ch5``: chapter 5's two-robot team (sharing) on ``arena_ch5``, ``--episodes`` episodes;
- ``ch6``: chapter 6's hierarchical learner on ``track_ch6``, ``--iterations`` actions.

An insect step is one ``insect.dt_s`` (0.2 s) of simulated time. For numpy 1.26
beside 2.x, make a second interpreter (``python -m venv /tmp/np126 &&
/tmp/np126/bin/pip install numpy==1.26.4``): briq's core needs numpy alone.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

CHILD = r"""
import hashlib, json, sys, time
sys.path.insert(0, sys.argv[1])
workload, size = sys.argv[2], int(sys.argv[3])
import numpy as np
import briq
from briq import codec, sim

h = hashlib.sha256()
spent = [0.0]  # CPU time in the digest, taken out of the workload's
def on_record(rec):
    t = time.process_time()
    h.update(codec.dumps(rec).encode())
    spent[0] += time.process_time() - t

if workload in ("ch4", "ch5"):
    from briq.experiments import learn_on_sim, mode_sim_params
    from briq.protocol.controller import default_config
    config = default_config(workload)
    params = mode_sim_params(workload)
    t0 = time.process_time()
    eps, _ = learn_on_sim(workload, config, params, size, np.random.default_rng(1),
                          sim.sim_rng(1, 0), on_record=on_record)
    cpu = time.process_time() - t0
    iterations = sum(e.iterations for e in eps)
    sim_s = sum(e.lap_s for e in eps)
    dt = params.insect.dt_s
else:
    from briq.agents.hierarchical import HierAgent, HierConfig, init_hier
    from briq.sim.ch6 import Ch6SimParams, load_track, run_ch6
    from briq.tasks.ch6 import load_ch6_params
    track = load_track("track_ch6")
    params = load_ch6_params()
    cfg = HierConfig(params, track.points, track.closed)
    sp = Ch6SimParams()
    def on_iteration(rec, state):
        t = time.process_time()
        h.update(repr(rec).encode())
        spent[0] += time.process_time() - t
    t0 = time.process_time()
    run = run_ch6(HierAgent(cfg, np.random.default_rng(1)), init_hier(), params, track,
                  sp, size, np.random.default_rng(2), on_iteration=on_iteration)
    cpu = time.process_time() - t0
    h.update(repr(run.episodes).encode())
    iterations = len(run.iterations)
    sim_s = sum(e.lap_s for e in run.episodes)
    dt = sp.sim.insect.dt_s
print(json.dumps({"cpu_s": cpu - spent[0], "iterations": iterations, "steps": round(sim_s / dt),
                  "digest": h.hexdigest(), "numpy": np.__version__}))
"""


def measure(python: str, src: Path, workload: str, size: int) -> dict[str, object]:
    """One child process: the workload on the briq of ``src``."""
    out = subprocess.run(
        [python, "-c", CHILD, str(src), workload, str(size)],
        check=True,
        capture_output=True,
        text=True,
        cwd="/",
    )
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", type=Path, help="source tree of the commit to compare with")
    ap.add_argument("--python", default=sys.executable, help="interpreter of the children")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--episodes", type=int, default=8, help="ch4 and ch5 episodes")
    ap.add_argument("--iterations", type=int, default=120, help="ch6 actions")
    ap.add_argument("--workloads", default="ch4,ch5,ch6")
    args = ap.parse_args()
    trees = {"this": HERE} if args.baseline is None else {"baseline": args.baseline, "this": HERE}
    sizes = {"ch4": args.episodes, "ch5": args.episodes, "ch6": args.iterations}
    workloads = args.workloads.split(",")
    runs: dict[tuple[str, str], list[dict[str, object]]] = {}
    for r in range(args.rounds):
        order = list(trees) if r % 2 == 0 else list(reversed(trees))
        for w in workloads:
            for name in order:
                runs.setdefault((w, name), []).append(
                    measure(args.python, trees[name], w, sizes[w])
                )
    numpy = next(iter(runs.values()))[0]["numpy"]
    print(f"numpy {numpy}, {args.rounds} rounds, CPU time (medians)")
    head = [
        "workload",
        "tree",
        "iterations",
        "steps",
        "ms/iteration",
        "µs/step",
        "ratio",
        "records",
    ]
    rows = [head]
    for w in workloads:
        base = runs.get((w, "baseline"))
        for name in trees:
            got = runs[(w, name)]
            cpu = statistics.median(float(g["cpu_s"]) for g in got)
            its, steps = int(got[0]["iterations"]), int(got[0]["steps"])  # type: ignore[call-overload]
            ratio = same = "-"
            if base is not None and name == "this":
                bcpu = statistics.median(float(g["cpu_s"]) for g in base)
                ratio = f"{bcpu / cpu:.2f}x"
                digests = {str(g["digest"]) for g in got + base}
                same = "same" if len(digests) == 1 else "DIFFERENT"
            rows.append([w, name, str(its), str(steps), f"{1e3 * cpu / its:.3f}",
                         f"{1e6 * cpu / steps:.1f}", ratio, same])  # fmt: skip
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    for r in rows:
        print(
            "  ".join(
                c.ljust(wd) if i < 2 else c.rjust(wd)
                for i, (c, wd) in enumerate(zip(r, widths, strict=True))
            )
        )


if __name__ == "__main__":
    main()
