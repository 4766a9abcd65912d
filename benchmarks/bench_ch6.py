"""Chapter 6: one hierarchical step incl. the inner search, and eq. 6.1-6.2 batched.

Run:  python benchmarks/bench_ch6.py

1. ``hier_step`` of :mod:`briq.agents.hierarchical`, one observation with the
   camera's reading and a rendered contour (the simulator's camera), replayed from
   a learner that has already taken 300 steps (so the tables are not all zero):
   median and 95th percentile per call, and the inner search's share.
   Target (issue #14): <= 2 ms, pure Python.
2. ``insect_position`` on 10**6 random readings in one call: points per second.
   Target (issue #14): >= 1 M points/s.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from briq.agents.hierarchical import HierConfig, hier_step, init_hier
from briq.geometry.camera import aim, insect_position
from briq.sim.camera import CameraParams, render_contour
from briq.sim.ch6 import load_track
from briq.tasks.ch6 import Ch6Observation, Sighting, goal_rates, inner_search, load_ch6_params


def observations(n: int, rng: np.random.Generator) -> list[Ch6Observation]:
    p = load_ch6_params()
    cam = CameraParams()
    out = []
    for k in range(n):
        robot = (980.0 + 60.0 * np.cos(k), 735.0 + 60.0 * np.sin(k), float(rng.uniform(0, 360)))
        insect = (robot[0] + float(rng.uniform(150, 300)), robot[1] + float(rng.uniform(-80, 80)))
        heading = float(rng.uniform(0, 360))
        az, el = aim(robot, insect, r1=p.r1_mm, l=p.l_mm, h1=p.h1_mm)
        out.append(
            Ch6Observation(
                float(k), robot, Sighting(az, el, render_contour((*insect, heading), rng, cam))
            )
        )
    return out


def bench_step(n: int = 2000) -> None:
    track = load_track("track_ch6")
    cfg = HierConfig(load_ch6_params(), track.points, track.closed)
    rng = np.random.default_rng(1)
    obs = observations(n + 300, rng)
    state = init_hier()
    for o in obs[:300]:
        state, _ = hier_step(cfg, state, o, rng)
    times = []
    for o in obs[300:]:
        t0 = time.perf_counter()
        state, _ = hier_step(cfg, state, o, rng)
        times.append(time.perf_counter() - t0)
    inner = []
    for _ in range(n):
        m = int(rng.integers(5))
        g = goal_rates(state.tries[m], state.successes[m])
        t0 = time.perf_counter()
        inner_search(state.q_action[m], g, int(rng.integers(21)), rng, cfg.params)
        inner.append(time.perf_counter() - t0)
    worst = []
    q_walk = state.q_action[0].copy()
    q_walk[:, 8] = -1.0  # "choose" never best: every walk takes all its sub-steps
    for _ in range(n):
        t0 = time.perf_counter()
        inner_search(q_walk, {}, int(rng.integers(21)), rng, cfg.params)
        worst.append(time.perf_counter() - t0)
    times.sort()
    print(
        f"hier_step (with contour):  median {1e3 * statistics.median(times):.3f} ms, "
        f"p95 {1e3 * times[int(0.95 * len(times))]:.3f} ms   (target <= 2 ms)"
    )
    print(
        f"  of which inner_search:   median {1e3 * statistics.median(inner):.3f} ms "
        f"({cfg.params.sub_steps} sub-steps at most)"
    )
    print(
        f"  inner_search, all {cfg.params.sub_steps} sub-steps: "
        f"median {1e3 * statistics.median(worst):.3f} ms"
    )


def bench_camera(n: int = 1_000_000, repeats: int = 5) -> None:
    p = load_ch6_params()
    rng = np.random.default_rng(2)
    xy = rng.uniform(0, 1960, (n, 2))
    h, az, el = rng.uniform(0, 360, n), rng.uniform(-120, 120, n), rng.uniform(5, 80, n)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        insect_position(xy, h, az, el, r1=p.r1_mm, l=p.l_mm, h1=p.h1_mm)
        best = min(best, time.perf_counter() - t0)
    print(
        f"insect_position batched:   {n / best / 1e6:.1f} M points/s (best of {repeats}, "
        f"{n} points)   (target >= 1 M points/s)"
    )


if __name__ == "__main__":
    bench_step()
    bench_camera()
