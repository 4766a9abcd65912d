"""The calibration of docs/simulator.md, on a small fixed set of seeds.

On the chapter-3 open platform the scripted operator should succeed about as
often as the thesis' human operator (8 of 10, Table 3.1) and the random policy
rarely. The bounds are loose enough for 40 episodes and tight enough that a
broken insect (never following, or following anything) fails them.
"""

from __future__ import annotations

import pytest

import briq
from briq import sim
from tests.worlds import policy_run

P = sim.SimParams()


def _run(policy, arena_name: str, seeds, episodes: int):
    arena = briq.load_arena(arena_name)
    return [r for seed in seeds for r in policy_run(policy, arena, P, seed, episodes)[0]]


@pytest.fixture(scope="module")
def operator_open():
    return _run(sim.operator_action, "open_ch3", (0, 1), 20)


def test_operator_reaches_about_the_thesis_80_percent_on_open_ch3(operator_open):
    k = sum(r.result == "success" for r in operator_open)
    assert 26 <= k <= 38, k  # 65-95 % of 40


def test_operator_laps_are_minutes_like_table_3_1(operator_open):
    laps = sorted(r.lap_s for r in operator_open if r.result == "success")
    median = laps[len(laps) // 2]
    assert 100.0 <= median <= 300.0, median  # Table 3.1: 2:08-4:12, median 3:06


def test_random_policy_rarely_succeeds_on_open_ch3():
    res = _run(sim.random_action, "open_ch3", (0, 1), 20)
    assert sum(r.result == "success" for r in res) <= 4
    assert all(r.reason in ("goal", "restricted", "collision", "time-out") for r in res)
