"""Where chapter 4's untrained episodes end, at the simulator's defaults (#24).

Run:  python benchmarks/untrained_ends.py [--seeds 12] [--set insect.follow_mean_s=15 ...]

The held-in statistic the calibrated point misses is the untrained success (episodes
1-8 of Tables 4.3-4.4: 3 of 16 in the thesis). This runs the README's main job the way a
user does, ``briq run --mode M --episodes 8 --seed S --log FILE`` for each learner and
seed (seeds 100, 101, ...), reads each episode's last observation from the log (the
insect where the episode ended) and counts:

- the episodes that got out of area 1 (Algorithm 1's area, as the controller saw it);
- each failure in a restricted cell by the wall whose band holds it: the platform's
  edge, the maze wall, or the block (the nearest of ``briq.geometry.maze.maze_walls``
  to the cell's centre, named by ``WALL_KINDS``);
- the failures at the time limit, and anything else ("other": a failure outside a
  restricted cell, or an episode the log has no observation of; 0 is expected);
- the failed episodes' median length in iterations (``briq.calibration.quantile``, as
  the held-in statistics take it; the thesis': 34 and 28 over all 32 episodes).

It says where an untrained learner's world is lethal; the calibration's parameters
(the band's width, the walls, the start) are what could move it. ``--set NAME=VALUE``
(repeatable; a simulator parameter as ``briq sweep --set`` names it, ``insect.*``,
``odor.*``, ``robot.*``) runs the same episodes in another world, through ``briq run
--sim-config``; the maze stays the shipped one.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path
from typing import Any

from briq import sweeps
from briq.calibration import FIRST, MODES, quantile
from briq.geometry.arena import Arena, load_arena, location_cell
from briq.geometry.maze import WALL_KINDS, MazeGeometry, cell_centre, maze_walls
from briq.geometry.segments import point_segment_distance
from briq.sim.model import SimParams, sim_params_to_dict


def by_wall(cell: tuple[int, int], g: MazeGeometry) -> str:
    """The name of the wall nearest the centre of ``cell`` (whose band holds it)."""
    cx, cy = cell_centre(cell)
    d = [point_segment_distance(cx, cy, w) for w in maze_walls(g)]
    return WALL_KINDS[d.index(min(d))]


def episode_ends(log: Path) -> list[tuple[dict, list[float] | None, int]]:
    """(the episode's record, the insect where it ended or None when the log holds no
    observation of it, the highest area the controller was in) for each episode of a
    ``briq run --log`` file."""
    last: dict[int, list[float]] = {}
    area: dict[int, int] = {}
    out = []
    for line in log.read_text(encoding="utf-8").splitlines():
        r = json.loads(line)
        if r["type"] == "step":
            e = r["episode"]
            last[e] = r["insect"]
            area[e] = max(area.get(e, 1), (r.get("reply") or {}).get("area", 1))
        elif r["type"] == "episode":
            out.append((r, last.get(r["episode"]), area.get(r["episode"], 1)))
    return out


def where_it_ended(episode: dict, insect: list[float] | None, arena: Arena) -> str:
    """The column an episode counts in: a success, the wall of a restricted end cell, a
    time-out, or "other"."""
    if episode["result"] == "success":
        return "successes"
    if episode["reason"] == "time-out":
        return "time-out"
    if episode["reason"] == "restricted" and insect is not None:
        cell = location_cell(float(insect[0]), float(insect[1]), arena)
        if cell in arena.restricted:
            return by_wall(cell, MazeGeometry())
    return "other"


def sim_config(settings: list[str]) -> dict[str, Any]:
    """``--set`` values (one value each, as ``briq sweep --set`` reads them:
    :func:`briq.sweeps.parse_axis`) as the ``--sim-config`` mapping of the world they
    make: the simulator's defaults with them, checked as a sweep's cell is
    (:func:`briq.sweeps.cell_params`); a malformed or unknown one is refused, naming it."""
    values = []
    try:
        for item in settings:
            axis = sweeps.parse_axis(item)
            if len(axis.values) != 1 or axis.side != "sim":
                raise sweeps.SweepError(
                    f"--set wants one value of a simulator parameter, got {item!r}"
                )
            values.append((axis.name, axis.values[0]))
        params = sweeps.cell_params(sweeps.Cell(0, tuple(values)), SimParams())
    except sweeps.SweepError as exc:
        raise SystemExit(f"untrained_ends: {exc}") from None
    return sim_params_to_dict(params) if values else {}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    args = ap.parse_args()
    overrides = sim_config(args.set)
    arena = load_arena("maze_ch4")
    world = "the simulator's defaults" + "".join(f", {x}" for x in args.set)
    print(f"untrained episodes 1-{FIRST}, {args.seeds} seeds per learner (100 on), at "
          f"{world} (maze_ch4): where they end")  # fmt: skip
    cols = ("successes", "left area 1", "edge", "maze wall", "block", "time-out", "other")
    print(
        f"{'mode':12}{'episodes':>9}" + "".join(f"{c:>13}" for c in cols) + f"{'failure q50':>13}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        extra = []
        if overrides:
            config = Path(tmp) / "sim.json"
            config.write_text(json.dumps(overrides), encoding="utf-8")
            extra = ["--sim-config", str(config)]
        for mode in MODES:
            n, count, failed = 0, Counter[str](), []
            for s in range(100, 100 + args.seeds):
                log = Path(tmp) / f"{mode}-{s}.jsonl"
                cmd = [sys.executable, "-m", "briq.cli", "run", "--mode", mode, "--episodes",
                       str(FIRST), "--seed", str(s), "--log", str(log), "--quiet", *extra]  # fmt: skip
                done = subprocess.run(cmd, stdout=subprocess.DEVNULL)
                if done.returncode:
                    raise SystemExit(done.returncode)  # briq run said why, on stderr
                for episode, insect, area in episode_ends(log):
                    n += 1
                    count["left area 1"] += area > 1
                    count[where_it_ended(episode, insect, arena)] += 1
                    if episode["result"] != "success":
                        failed.append(episode["iterations"])
            q50 = quantile(failed, 0.5)
            print(f"{mode:12}{n:>9}" + "".join(f"{count[c]:>13}" for c in cols)
                  + f"{'-' if q50 is None else f'{q50:g}':>13}")  # fmt: skip


if __name__ == "__main__":
    main()
