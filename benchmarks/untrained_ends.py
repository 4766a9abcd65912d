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
  to the cell's centre);
- the failures at the time limit.

It says where an untrained learner's world is lethal; the calibration's parameters
(the band's width, the walls, the start) are what could move it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from collections import Counter
from pathlib import Path

from briq.geometry.maze import GRID, SIZE_MM, MazeGeometry, cell_centre, maze_walls
from briq.geometry.segments import point_segment_distance

MODES = ("ch4", "ch4-simple")
FIRST = 8
WALL_NAMES = ("edge",) * 4 + ("maze wall", "block", "block")  # maze_walls' order


def by_wall(cell: tuple[int, int], g: MazeGeometry) -> str:
    """The name of the wall nearest the centre of ``cell`` (whose band holds it)."""
    cx, cy = cell_centre(cell)
    d = [point_segment_distance(cx, cy, w) for w in maze_walls(g)]
    return WALL_NAMES[d.index(min(d))]


def episode_ends(log: Path) -> list[tuple[dict, list[float], int]]:
    """(the episode's record, the insect where it ended, the highest area the controller
    was in) for each episode of a ``briq run --log`` file."""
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
            out.append((r, last[r["episode"]], area[r["episode"]]))
    return out


def cell_of(x: float, y: float) -> tuple[int, int]:
    return int(x // (SIZE_MM[0] / GRID[0])), int(y // (SIZE_MM[1] / GRID[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=12)
    args = ap.parse_args()
    g = MazeGeometry()
    print(f"untrained episodes 1-{FIRST}, {args.seeds} seeds per learner (100 on), at the "
          "simulator's defaults (maze_ch4): where they end")  # fmt: skip
    cols = ("successes", "left area 1", "edge", "maze wall", "block", "time-out", "other")
    print(f"{'mode':12}{'episodes':>9}" + "".join(f"{c:>13}" for c in cols))
    with tempfile.TemporaryDirectory() as tmp:
        for mode in MODES:
            n, count = 0, Counter[str]()
            for s in range(100, 100 + args.seeds):
                log = Path(tmp) / f"{mode}-{s}.jsonl"
                cmd = ["briq", "run", "--mode", mode, "--episodes", str(FIRST), "--seed", str(s),
                       "--log", str(log), "--quiet"]  # fmt: skip
                subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
                for episode, insect, area in episode_ends(log):
                    n += 1
                    count["left area 1"] += area > 1
                    if episode["result"] == "success":
                        count["successes"] += 1
                    elif episode["reason"] == "restricted":
                        count[by_wall(cell_of(insect[0], insect[1]), g)] += 1
                    else:
                        count["time-out" if episode["reason"] == "time-out" else "other"] += 1
            print(f"{mode:12}{n:>9}" + "".join(f"{count[c]:>13}" for c in cols))


if __name__ == "__main__":
    main()
