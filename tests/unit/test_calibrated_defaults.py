"""The calibrated point's held-in statistics inside the thesis' intervals (#24).

The shipped calibration's point estimate (``point`` of briq/data/calibration_posterior.json,
`briq calibrate report`'s point column: insect, robot and maze) is simulated as one
evaluation is (`briq.calibration.simulate`: the operator on open_ch3 under chapter 3's
protocol, both untrained chapter-4 learners on the point's maze), pooled over 20 seeds
(200 operator episodes, 160 untrained episodes per learner: at six seeds, 60 and 48,
the operator's success, near 0.945, had a standard error of 0.03 against a band whose
edge is 0.943),
and each held-in statistic must fall in a band made from the thesis' data alone,
computed by hand:

- Table 3.1, 8 of 10: Wilson 95 % [0.490, 0.943]; its laps span 128.27-251.53 s;
- episodes 1-8 of Tables 4.3-4.4, 3 of 16 successes: Wilson 95 % [0.066, 0.430];
- the failed episodes' quartiles, 22-43 (Exp. 1) and 21-44 (Exp. 2) iterations: the
  pooled median failure inside [21, 44]; 14 % within 15 iterations (0.12, 0.15): at
  most 0.30 (our band); none at the 25-minute limit: at most 0.05 (ours);
- 8.97 and 9.19 s per iteration: inside [7.8, 10.6] (about 15 %, ours);
- the one-puff sentences: a head-side puff followed with p >= 0.8, a rear one <= 0.3
  (our numbers, heldin.toml).

A band the point misses is a strict xfail that states the measured value: it fails the
day a calibration meets it, so that the docs change with it. The simulator's shipped
defaults (``SimParams()``, ``MazeGeometry()``, hence maze_ch4.toml) are this point rounded
to three significant digits: the last test checks it.
"""

from __future__ import annotations

import json
from importlib import resources

import pytest

from briq import calibration as cal

SEEDS = 20


POINT = json.loads(
    resources.files("briq.data").joinpath("calibration_posterior.json").read_text("utf-8")
)["point"]


@pytest.fixture(scope="module")
def stats() -> dict[str, float | None]:
    return cal.simulate(POINT, 2024, runs=SEEDS)


def _wilson(k: int, n: int) -> tuple[float, float]:
    z = 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * (p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5 / (1 + z * z / n)
    return centre - half, centre + half


def test_the_bands_by_hand():
    assert _wilson(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert _wilson(3, 16) == pytest.approx((0.0659, 0.4300), abs=1e-4)


def _within(stats, name, lo, hi):
    v = stats[name]
    assert v is not None and lo <= v <= hi, f"{name} = {v}, band [{lo}, {hi}]"


MISSED = "missed by the calibrated point (measured at this commit, 20 seeds): "


@pytest.mark.xfail(
    strict=True,
    reason=MISSED + "189 of 200 operator episodes succeed (0.945, band to 0.943: on its edge)",
)
def test_operator_success_inside_table_3_1s_interval(stats):
    _within(stats, "ch3.success_rate", *_wilson(8, 10))


def test_operator_median_lap_inside_table_3_1s_laps(stats):
    _within(stats, "ch3.lap_q50_s", 128.27, 251.53)


@pytest.mark.xfail(
    strict=True,
    reason=MISSED + "9 of 320 untrained episodes succeed (fuzzy 2 of 160, simple 7 of 160: "
    "0.028, band from 0.066)",
)
def test_untrained_success_inside_the_first_episodes_interval(stats):
    lo, hi = _wilson(3, 16)
    rate = (stats["ch4.first8_success_rate"] + stats["ch4-simple.first8_success_rate"]) / 2
    assert lo <= rate <= hi, f"pooled first-8 success {rate}, band [{lo:.3f}, {hi:.3f}]"


@pytest.mark.parametrize("mode", cal.MODES)
def test_failures_last_as_long_as_the_thesis(stats, mode):
    _within(stats, f"{mode}.failure_iterations_q50", 21, 44)
    _within(stats, f"{mode}.failure_share_short", 0.0, 0.30)


@pytest.mark.parametrize("mode", cal.MODES)
def test_no_failure_runs_to_the_time_limit(stats, mode):
    _within(stats, f"{mode}.failure_share_at_limit", 0.0, 0.05)


@pytest.mark.parametrize("mode", cal.MODES)
def test_seconds_per_iteration_as_the_thesis(stats, mode):
    _within(stats, f"{mode}.s_per_iteration", 7.8, 10.6)


def test_a_head_side_puff_is_followed_with_a_high_probability(stats):
    _within(stats, "probe.head_follow_p", 0.8, 1.0)


def test_a_rear_puff_is_followed_with_a_low_probability(stats):
    _within(stats, "probe.rear_follow_p", 0.0, 0.3)


def test_the_simulators_defaults_are_the_point():
    # #24: the shipped defaults are the posterior's point estimate, to three significant
    # digits (benchmarks/apply_calibration.py --maze writes them); the maze's are
    # tests/unit/test_maze_geometry.py's.
    from briq.sim.model import SimParams

    defaults = SimParams()
    for name, value in POINT.items():
        group, _, field = name.partition(".")
        if group == "maze":
            continue
        got = getattr(getattr(defaults, group), field)
        assert got == cal.shipped_value(value), (name, got, value)
    assert cal.ships(POINT)
    assert not cal.ships({**POINT, "insect.c_half": POINT["insect.c_half"] * 1.1})
