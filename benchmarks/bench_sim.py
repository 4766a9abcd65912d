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

An insect step is one ``insect.dt_s`` (0.2 s) of simulated time. ``--profile`` runs
each workload of this checkout once under cProfile and prints the share of the own
time that each mechanism of docs/simulator.md takes (the insect model, the wall
tests, the robot's drive, the loop, the cells, the camera, the learner and protocol;
a builtin's time goes to its caller, and numpy's random draws, which cProfile does not
see, count in their caller's own time: the insect model's). For numpy 1.26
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
workload, size, mode = sys.argv[2], int(sys.argv[3]), sys.argv[4]
import numpy as np
import briq
from briq import codec, sim

h = hashlib.sha256()
spent = [0.0]  # CPU time in the digest, taken out of the workload's
def on_record(rec):
    t = time.process_time()
    h.update(codec.dumps(rec).encode())
    spent[0] += time.process_time() - t

def work():
    if workload in ("ch4", "ch5"):
        from briq.experiments import learn_on_sim, mode_sim_params
        try:  # since #22 the chapters configure their modes; a baseline may be older
            from briq.chapters import controller_params
            config = controller_params(workload).config
        except ImportError:
            from briq.protocol.controller import default_config
            config = default_config(workload)
        params = mode_sim_params(workload)
        eps, _ = learn_on_sim(workload, config, params, size, np.random.default_rng(1),
                              sim.sim_rng(1, 0), on_record=on_record)
        return sum(e.iterations for e in eps), sum(e.lap_s for e in eps), params.insect.dt_s
    # ch6: one digest line per action (its path, motion, cell, state, goal) and per episode
    # (actions, lap), read the same way from either tree: through the one loop since #22,
    # through sim.ch6.run_ch6's records before.
    def digest(line):
        t = time.process_time()
        h.update(codec.dumps(line).encode())
        spent[0] += time.process_time() - t
    try:
        from briq.chapters import controller_params
        from briq.experiments_ch6 import act_paths, run_ch6  # act_paths: the loop's, #22
    except ImportError:
        from briq.agents.hierarchical import HierAgent, HierConfig, init_hier
        from briq.sim.ch6 import Ch6SimParams, load_track, run_ch6
        from briq.tasks.ch6 import load_ch6_params
        track = load_track("track_ch6")
        params = load_ch6_params()
        cfg = HierConfig(params, track.points, track.closed)
        sp = Ch6SimParams()
        def on_iteration(r, state):
            digest([[list(q) for q in r.path], r.motion, r.cell, r.state, list(r.goal)])
        run = run_ch6(HierAgent(cfg, np.random.default_rng(1)), init_hier(), params, track,
                      sp, size, np.random.default_rng(2), on_iteration=on_iteration)
        for e in run.episodes:
            digest([e.iterations, e.lap_s])
        return len(run.iterations), sum(e.lap_s for e in run.episodes), sp.sim.insect.dt_s
    cp = controller_params("ch6")
    stage = cp.chapter.stage(cp.config, None)
    acts, prev = [], [None]  # the actions step whose path the next record carries
    def on_ch6_record(rec):
        if prev[0] is not None and "path" in rec:
            a = prev[0]["reply"]["actions"][0]
            digest([rec["path"], a["motion"], a["cell"], a["behavior_state"],
                    [a["goal"]["x"], a["goal"]["y"]]])
            acts.append(1)
        is_act = rec["type"] == "step" and rec["reply"].get("type") == "actions"
        prev[0] = rec if is_act else None
    run = run_ch6(cp.config, stage, size, np.random.default_rng(1), np.random.default_rng(2),
                  on_record=on_ch6_record)
    for e in run.episodes:
        digest([e.iterations, e.lap_s])
    return len(acts), sum(e.lap_s for e in run.episodes), stage.params.insect.dt_s

# Where a profile puts each function's own time: the mechanisms of docs/simulator.md.
GROUPS = (
    ("insect model", ("insect_step", "concentrations", "concentration", "antennae",
                      "response_hazard", "_clear_of_robots", "_along")),
    ("robot's drive", ("robot_toward", "reachable_target", "robot_retreat", "spray_point",
                       "_may_move", "_circling", "robot_bounds", "contact_mm")),
    ("loop", ("run_actions", "run_action", "turn_in_place", "run_act", "run_search", "advance",
              "_centres", "run_episode", "run_ch6", "act", "observe", "begin")),
    ("cells", ("cell_stop", "location_cell", "in_goal", "is_restricted")),
)
def group(filename, name):
    if filename.endswith("segments.py"):
        return "walls"
    if "/briq/sim/" in filename or filename.endswith("arena.py"):
        for g, names in GROUPS:
            if name in names:
                return g
    if "/briq/sim/camera.py" in filename or "/briq/geometry/camera.py" in filename or "contour.py" in filename:
        return "camera"
    for room in ("agents", "protocol", "tasks", "fuzzy", "rl"):
        if f"/briq/{room}/" in filename:
            return "learner and protocol"
    return "other"

if mode == "profile":
    import cProfile, pstats
    prof = cProfile.Profile()
    prof.enable()
    work()
    prof.disable()
    own = {}
    for (filename, _, name), (_, _, tt, _, callers) in pstats.Stats(prof).stats.items():
        g = group(filename, name)
        if filename == "~":  # a builtin (math, min, max): its callers' time
            for (cfile, _, cname), (_, _, ctt, _) in callers.items():
                own[group(cfile, cname)] = own.get(group(cfile, cname), 0.0) + ctt
        else:
            own[g] = own.get(g, 0.0) + tt
    print(json.dumps({"profile": own, "numpy": np.__version__}))
else:
    t0 = time.process_time()
    iterations, sim_s, dt = work()
    cpu = time.process_time() - t0
    print(json.dumps({"cpu_s": cpu - spent[0], "iterations": iterations, "steps": round(sim_s / dt),
                      "digest": h.hexdigest(), "numpy": np.__version__}))
"""


def measure(
    python: str, src: Path, workload: str, size: int, mode: str = "time"
) -> dict[str, object]:
    """One child process: the workload on the briq of ``src`` (timed, or profiled)."""
    out = subprocess.run(
        [python, "-c", CHILD, str(src), workload, str(size), mode],
        check=True,
        capture_output=True,
        text=True,
        cwd="/",
    )
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def print_profile(python: str, workloads: list[str], sizes: dict[str, int]) -> None:
    """Each workload of this checkout under cProfile: the share of the own time per mechanism."""
    print("cProfile, own time by mechanism (cProfile weighs small calls more than a sampler)")
    shares = {w: measure(python, HERE, w, sizes[w], "profile")["profile"] for w in workloads}
    names = sorted(
        {g for s in shares.values() for g in s}, key=lambda g: -shares[workloads[0]].get(g, 0.0)
    )
    print("  ".join(["mechanism".ljust(22), *(w.rjust(6) for w in workloads)]))
    for g in names:
        cells = []
        for w in workloads:
            total = sum(shares[w].values())
            cells.append(f"{100 * shares[w].get(g, 0.0) / total:5.1f}%")
        print("  ".join([g.ljust(22), *cells]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", type=Path, help="source tree of the commit to compare with")
    ap.add_argument("--python", default=sys.executable, help="interpreter of the children")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--episodes", type=int, default=8, help="ch4 and ch5 episodes")
    ap.add_argument("--iterations", type=int, default=120, help="ch6 actions")
    ap.add_argument("--workloads", default="ch4,ch5,ch6")
    ap.add_argument("--profile", action="store_true", help="where this checkout's time goes")
    args = ap.parse_args()
    trees = {"this": HERE} if args.baseline is None else {"baseline": args.baseline, "this": HERE}
    sizes = {"ch4": args.episodes, "ch5": args.episodes, "ch6": args.iterations}
    workloads = args.workloads.split(",")
    if args.profile:
        print_profile(args.python, workloads, sizes)
        return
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
