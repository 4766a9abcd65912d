"""Where chapter 4's untrained episodes end, at the simulator's defaults (#24).

Run:  python benchmarks/untrained_ends.py [--seeds 12]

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
  restricted cell, or an episode the log has no observation of; 0 is expected).

It says where an untrained learner's world is lethal; the calibration's parameters
(the band's width, the walls, the start) are what could move it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

from briq.calibration import FIRST, MODES
from briq.geometry.arena import Arena, load_arena, location_cell
from briq.geometry.maze import WALL_KINDS, MazeGeometry, cell_centre, maze_walls
from briq.geometry.segments import point_segment_distance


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=12)
    args = ap.parse_args()
    arena = load_arena("maze_ch4")
    print(f"untrained episodes 1-{FIRST}, {args.seeds} seeds per learner (100 on), at the "
          "simulator's defaults (maze_ch4): where they end")  # fmt: skip
    cols = ("successes", "left area 1", "edge", "maze wall", "block", "time-out", "other")
    print(f"{'mode':12}{'episodes':>9}" + "".join(f"{c:>13}" for c in cols))
    with tempfile.TemporaryDirectory() as tmp:
        for mode in MODES:
            n, count = 0, Counter[str]()
            for s in range(100, 100 + args.seeds):
                log = Path(tmp) / f"{mode}-{s}.jsonl"
                cmd = [sys.executable, "-m", "briq.cli", "run", "--mode", mode, "--episodes",
                       str(FIRST), "--seed", str(s), "--log", str(log), "--quiet"]  # fmt: skip
                subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
                for episode, insect, area in episode_ends(log):
                    n += 1
                    count["left area 1"] += area > 1
                    count[where_it_ended(episode, insect, arena)] += 1
            print(f"{mode:12}{n:>9}" + "".join(f"{count[c]:>13}" for c in cols))


if __name__ == "__main__":
    main()
