"""The simulator's calibration targets (docs/simulator.md, issue #12), on fixed seeds.

Calibration aimed at these three targets only, each with a tolerance band loose
enough for the sample here and tight enough that a broken insect (never following,
following anything, failing on noise) misses it:

1. the scripted operator on open_ch3, chapter 3's protocol: about 80 % success
   (Table 3.1: 8 of 10), laps of minutes, and its failures on unreactive insect-days,
   not on noise in every puff;
2. an untrained chapter-4 learner on maze_ch4 survives about 40 iterations per
   episode (the thesis' first four episodes: 57, 18, 37, 31 and 109, 15, 77, 11);
3. about 9 s per iteration (Tables 4.3-4.4: 8.97 and 9.19 s).

Then, not tuned for: the learner on the simulator, whose second half of 32
episodes beats its first half.
"""

from __future__ import annotations

import numpy as np
import pytest

import briq
from briq import experiments, sim

P = sim.SimParams()
OPEN = briq.load_arena("open_ch3")


@pytest.fixture(scope="module")
def ch3():
    results = experiments.policy_experiment(
        ("operator", "random"), OPEN, experiments.ch3_params(P), seeds=6, episodes=10, seed=0
    )
    return {m: [e for r in results for e in r.by_mode[m]] for m in ("operator", "random")}


@pytest.fixture(scope="module")
def ch4():
    cfgs = {"ch4": briq.LearnerConfig(briq.Ch4Task())}
    return [r.by_mode["ch4"] for r in experiments.experiment(cfgs, P, seeds=8, episodes=32)]


def test_target_1_operator_succeeds_about_as_often_as_the_thesis_operator(ch3):
    k = sum(e.result == "success" for e in ch3["operator"])
    assert 36 <= k <= 57, k  # 60-95 % of 60


def test_target_1_operator_laps_are_minutes_like_table_3_1(ch3):
    laps = [e.lap_s for e in ch3["operator"] if e.result == "success"]
    assert 120.0 <= float(np.median(laps)) <= 300.0, np.median(laps)  # Table 3.1: 2:08-4:12


def test_target_1_operator_fails_only_on_unreactive_insect_days(ch3):
    fails = [e for e in ch3["operator"] if e.result != "success"]
    assert fails and all(e.reactivity < experiments.UNREACTIVE for e in fails)
    assert all(e.reason == "time-out" for e in fails)  # open_ch3 has no restricted cells


def test_random_policy_is_far_below_the_operator(ch3):
    op = sum(e.result == "success" for e in ch3["operator"])
    rnd = sum(e.result == "success" for e in ch3["random"])
    assert rnd <= op - 18, (op, rnd)  # 30 points of 60 episodes below


def test_target_2_an_untrained_learner_survives_about_40_iterations(ch4):
    first = [e.iterations for run in ch4 for e in run[:4]]
    assert 25.0 <= float(np.mean(first)) <= 60.0, np.mean(first)


def test_target_3_about_9_seconds_per_iteration(ch4):
    eps = [e for run in ch4 for e in run]
    per_it = sum(e.lap_s for e in eps) / sum(e.iterations for e in eps)
    assert 8.0 <= per_it <= 10.5, per_it


def test_the_maze_lets_the_operator_succeed_about_as_fast_as_the_thesis_fastest():
    # Not a calibration target but the maze reading's check (SPEC.md §3, Table 4.3: the
    # fastest success took 20 iterations): the operator's fastest successes.
    res = experiments.policy_experiment(
        ("operator",), briq.load_arena("maze_ch4"), P, seeds=4, episodes=12, seed=0
    )
    wins = sorted(e.iterations for r in res for e in r.by_mode["operator"] if e.result == "success")
    assert wins and 12 <= wins[0] <= 30, wins


def test_the_learner_second_half_beats_the_first_on_the_simulator(ch4):
    # Not a calibration target: measured after calibrating (seeds 0-7 of root 0):
    # 36.1 -> 51.3 iterations per episode, 0 -> 7 successes.
    hs = [experiments.halves(run) for run in ch4]
    assert np.mean([h.iterations[1] for h in hs]) > np.mean([h.iterations[0] for h in hs])
    assert sum(h.successes[1] for h in hs) >= sum(h.successes[0] for h in hs)
