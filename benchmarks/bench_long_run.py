"""A long chapter-5 run with ``measures_over = "run"``: cost per line and state size by block.

Run:  python benchmarks/bench_long_run.py                 (30 000 lines, about a minute)
      python benchmarks/bench_long_run.py --lines 100000

Observations are recorded from the simulator's closed loop with a chapter-5 team
(two robots on arena_ch5, seed 1, 20 episodes), then replayed over and over through
``team_step`` (a line) and ``end_team_episode`` (at each episode's end, as the
controller does) with ``measures_over = "run"``, so that the measures cover every
reward since the team was created. Each row is one block of lines: the mean CPU
time per line over the block (``time.process_time_ns``, the episode ends included),
and the team's saved state at the block's end: its bytes as ``briq step`` writes
them (``codec.dumps``), and the bytes without the Q-tables (which fill as the robots
learn, whatever the measures cost). Issue #25 item 6: both should stay flat.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
from bench_team import Recorder  # the same recording as the team-step benchmark

import briq
from briq import codec, sim
from briq.chapters import controller_params
from briq.protocol import Controller, ControllerState

REPORT_AT = (1_000, 2_000, 5_000, 10_000, 20_000, 30_000, 50_000, 100_000)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=30_000)
    ap.add_argument("--block", type=int, default=1_000, help="lines per block (default 1000)")
    args = ap.parse_args()

    params = controller_params("ch5", seed=1)
    arena = params.config.task.arena
    rec = Recorder(Controller(params, np.random.default_rng(1)))
    sim.run_episodes(rec, ControllerState(briq.init_team(params.config)),
                     sim.ArenaStage(arena, sim.ch5_sim_params()), 20,
                     np.random.default_rng(2))  # fmt: skip
    obs = rec.seen
    cfg = replace(params.config, measures_over="run")
    team, rng = briq.init_team(cfg), np.random.default_rng(3)
    print(f"{len(obs)} observations from a ch5 run (20 episodes, seed 1), replayed in a loop;")
    print(f"measures_over = 'run', {args.lines} lines in blocks of {args.block}")
    print(f"{'lines':>8} {'us/line (block)':>16} {'state bytes':>12} {'without q':>10}")
    done, cpu, block_start = 0, 0, 0
    while done < args.lines:
        o = obs[done % len(obs)]
        t0 = time.process_time_ns()
        if o.spray_start is None and team.episode_start_t is not None:
            team = briq.end_team_episode(cfg, team, "aborted")  # a new episode began
        team, d = briq.team_step(cfg, team, o, rng)
        if d.outcome is not None:
            team = briq.end_team_episode(cfg, team, d.outcome)
        cpu += time.process_time_ns() - t0
        done += 1
        if done % args.block == 0:
            state = briq.team_to_dict(team, cfg)
            size = len(codec.dumps(state))
            del state["q"]
            rest = len(codec.dumps(state))
            per = cpu / (done - block_start) / 1e3
            if done in REPORT_AT or done == args.lines or done // args.block % 10 == 0:
                print(f"{done:>8} {per:>16.1f} {size:>12} {rest:>10}")
            cpu, block_start = 0, done


if __name__ == "__main__":
    main()
