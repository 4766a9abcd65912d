"""The simulator's calibration table (docs/simulator.md): scripted policies, 10 seeds x 20 episodes.

Run:  python benchmarks/sim_calibration.py        (about a minute)

Each row plays one scripted policy (briq.sim.PolicyAgent, drawing from the
simulator's generator) through the one episode loop, seeds 0-9, 20 episodes each,
and prints the success count, the 10/50/90 % laps of the successes and the seconds
per iteration.
"""

from __future__ import annotations

import numpy as np

import briq
from briq import sim

ROWS = (
    ("open_ch3", "operator"),
    ("open_ch3", "random"),
    ("maze_ch4", "operator"),
    ("maze_ch4", "random"),
)


def row(arena_name: str, policy: str, seeds: range, episodes: int) -> str:
    arena, params = briq.load_arena(arena_name), sim.SimParams()
    recs = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        agent = sim.PolicyAgent(sim.POLICIES[policy], arena, rng)
        recs += sim.run_episodes(agent, agent.start(), arena, params, episodes, rng)[0]
    k = sum(r.result == "success" for r in recs)
    laps = [r.lap_s for r in recs if r.result == "success"]
    q = " / ".join(f"{v:.0f}" for v in np.percentile(laps, [10, 50, 90])) + " s" if laps else "–"
    per_it = sum(r.lap_s for r in recs) / sum(r.iterations for r in recs)
    return f"| {arena_name} | {policy} | {k}/{len(recs)} = {100 * k / len(recs):.1f} % | {q} | {per_it:.1f} |"


def main() -> None:
    print("| arena | policy | success | laps of successes (10 / 50 / 90 %) | s/it. |")
    print("|---|---|---|---|---|")
    for arena_name, policy in ROWS:
        print(row(arena_name, policy, range(10), 20), flush=True)


if __name__ == "__main__":
    main()
