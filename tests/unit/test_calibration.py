"""briq.calibration's pure core (#24's groundwork): the priors and their refusals, the
held-in statistics by hand-computed examples, the thesis' held-in data, the distance."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

import briq
from briq import calibration as cal
from briq import experiments
from briq.calibration import CalibrationError, Episode, Prior, Priors, Target
from briq.geometry.maze import maze_ch4
from briq.sim.episode import EpisodeRecord
from briq.sim.model import SimParams

HELDIN = cal.load_heldin()
PRIORS = cal.load_priors()


# ----------------------------------------------------------------------------- priors


def test_shipped_priors_are_valid_and_cover_the_issue():
    assert cal.validate(PRIORS) == []
    names = set(PRIORS.names())
    for key in (
        "insect.response_rate_per_s", "insect.c_half", "insect.p_ignore",
        "insect.follow_mean_s", "insect.follow_speed_mm_s", "insect.walk_speed_mm_s",
        "insect.steer_gain_deg_s", "insect.reactivity_sd_insect", "insect.reactivity_sd_day",
        "robot.speed_mm_s", "robot.react_s", "maze.wall_left_mm", "maze.wall_y_mm",
        "maze.block_right_mm", "maze.block_bottom_mm", "maze.band_mm", "maze.start_x_mm",
        "maze.start_y_mm",
    ):  # fmt: skip
        assert key in names, key
    assert set(PRIORS.statistics) == set(cal.STATISTICS)


def test_shipped_defaults_are_the_simulators_and_the_mazes():
    params, geometry = cal.split_values({p.name: p.default for p in PRIORS.params})
    assert params == SimParams()
    assert maze_ch4(geometry) == briq.load_arena("maze_ch4")


def test_every_prior_has_a_source():
    for p in PRIORS.params:
        assert p.source.strip(), p.name
        assert ("line" in p.source) or ("assumption" in p.source) or ("physics" in p.source)


def _priors(*params: Prior, statistics: tuple[str, ...] = ()) -> Priors:
    return Priors(params, statistics)


@pytest.mark.parametrize(
    ("prior", "message"),
    [
        (Prior("insect.c_half", 0.3, 1.0, 0.1, "uniform", "x"),
         "insect.c_half: bounds out of order, low 1.0 is not below high 0.1"),
        (Prior("insect.c_half", 3.0, 0.1, 1.0, "uniform", "x"),
         "insect.c_half: default 3.0 outside its bounds [0.1, 1.0]"),
        (Prior("insect.no_such", 1.0, 0.0, 2.0, "uniform", "x"),
         "insect.no_such: unknown parameter (not a field of SimParams"),
        (Prior("maze.door_mm", 1.0, 0.0, 2.0, "uniform", "x"),
         "maze.door_mm: unknown maze parameter (known: wall_left_mm"),
        (Prior("n_insects", 3.0, 1.0, 5.0, "uniform", "x"),
         "n_insects: a count or switch of the protocol, not a continuous parameter"),
        (Prior("insect.p_ignore", 0.05, 0.0, 0.3, "normal", "x"),
         "insect.p_ignore: prior must be one of uniform, log-uniform, got 'normal'"),
        (Prior("insect.p_ignore", 0.05, 0.0, 0.3, "log-uniform", "x"),
         "insect.p_ignore: a log-uniform prior needs positive bounds, got low 0.0"),
        (Prior("insect.p_ignore", 0.05, 0.0, 1.5, "uniform", "x"),
         "insect.p_ignore: its high bound 1.5 is refused by the simulator: "
         "insect.p_ignore must be in [0, 1], got 1.5"),
        (Prior("maze.band_mm", 60.0, 50.0, 140.0, "uniform", "x"),
         "the maze's bounds contradict one another (at maze.band_mm = 140): "
         "maze.band_mm = 140 restricts goal cells"),
    ],
)  # fmt: skip
def test_validate_names_the_problem(prior, message):
    problems = cal.validate(_priors(prior))
    assert any(p.startswith(message) for p in problems), problems


def test_validate_reports_every_problem_at_once_and_unknown_statistics():
    problems = cal.validate(
        _priors(
            Prior("insect.c_half", 0.3, 1.0, 0.1, "uniform", "x"),
            Prior("insect.nope", 1.0, 0.0, 2.0, "uniform", "x"),
            Prior("insect.nope", 1.0, 0.0, 2.0, "uniform", "x"),
            statistics=("ch4.success_rate",),
        )
    )
    assert len(problems) == 4
    assert "insect.nope: given twice" in problems
    assert problems[-1].startswith(
        "statistic 'ch4.success_rate': the simulator cannot produce it (known: ch3.success_rate"
    )


def test_bounds_that_contradict_one_another_only_together():
    # Each bound alone is fine; a wide block with a start near it puts the start in the band.
    problems = cal.validate(
        _priors(
            Prior("maze.block_right_mm", 733.3333333333334, 733.3333333333334, 1000.0, "uniform", "x"),
            Prior("maze.start_x_mm", 1145.8333333333333, 1054.1666666666667, 1200.0, "uniform", "x"),
        )
    )  # fmt: skip
    assert problems and all(p.startswith("the maze's bounds contradict") for p in problems)
    assert any("maze.block_right_mm = 1000, maze.start_x_mm = 1054.17" in p for p in problems)


def test_the_simulators_bounds_contradicting_at_a_corner():
    # retreat_mm must stay at least radius + body radius: fine alone, not with both high.
    problems = cal.validate(
        _priors(
            Prior("insect.body_radius_mm", 30.0, 20.0, 70.0, "uniform", "x"),
            Prior("robot.radius_mm", 37.0, 30.0, 60.0, "uniform", "x"),
        )
    )
    assert any(p.startswith("the simulator's bounds contradict one another, all at their high")
               for p in problems), problems  # fmt: skip


def test_priors_from_dict_refuses_ill_typed_entries():
    with pytest.raises(
        CalibrationError, match=re.escape('insect.c_half.low: expected a finite number, got "a"')
    ):
        cal.priors_from_dict({"insect.c_half": {"default": 0.3, "low": "a", "high": 1.0,
                                                "prior": "uniform", "source": "x"}})  # fmt: skip
    with pytest.raises(CalibrationError, match=re.escape("every bound needs its source")):
        cal.priors_from_dict({"insect.c_half": {"default": 0.3, "low": 0.1, "high": 1.0,
                                                "prior": "uniform", "source": " "}})  # fmt: skip


def test_split_values():
    params, geometry = cal.split_values(
        {"insect.c_half": 0.2, "robot.react_s": 5, "max_episode_s": 900, "maze.band_mm": 70}
    )
    assert params.insect.c_half == 0.2 and params.robot.react_s == 5.0
    assert params.max_episode_s == 900.0 and geometry.band_mm == 70.0
    with pytest.raises(CalibrationError, match=re.escape("odor.smell: unknown parameter")):
        cal.split_values({"odor.smell": 1.0})


# ----------------------------------------------------------------------------- statistics


def test_quantile_is_an_observed_value():
    assert cal.quantile([57, 18, 37, 31, 31, 20, 13, 11], 0.25) == 13.0
    assert cal.quantile([1.0, 2.0, 3.0, 4.0], 0.5) == 2.0  # not the interpolated 2.5
    assert cal.quantile([], 0.5) is None


def test_operator_statistics_by_hand():
    eps = [Episode("success", 10, 100.0), Episode("success", 12, 300.0),
           Episode("failure", 167, 1500.0), Episode("success", 11, 200.0)]  # fmt: skip
    got = cal.operator_statistics(eps)
    assert got == {"ch3.success_rate": 0.75, "ch3.lap_q10_s": 100.0, "ch3.lap_q50_s": 200.0,
                   "ch3.lap_q90_s": 300.0}  # fmt: skip
    assert cal.operator_statistics([Episode("failure", 5, 50.0)])["ch3.lap_q50_s"] is None


def test_failure_and_pace_statistics_by_hand():
    run = [Episode("failure", 10, 90.0), Episode("success", 20, 180.0),
           Episode("failure", 30, 1500.0), Episode("failure", 16, 100.0)]  # fmt: skip
    got = cal.failure_statistics(
        "ch4", [run, [Episode("failure", 15, 130.0)]], max_episode_s=1500.0
    )
    # failures' iterations: 10, 15, 16, 30
    assert got["ch4.failure_iterations_q10"] == 10.0
    assert got["ch4.failure_iterations_q50"] == 15.0
    assert got["ch4.failure_iterations_q90"] == 30.0
    assert got["ch4.failure_share_short"] == 0.5  # 10 and 15
    assert got["ch4.failure_share_at_limit"] == 0.25
    assert cal.pace_statistic("ch4", [run])["ch4.s_per_iteration"] == pytest.approx(1870.0 / 76)
    assert (
        cal.failure_statistics("ch4", [[Episode("success", 5, 50.0)]], max_episode_s=1500.0)[
            "ch4.failure_iterations_q50"
        ]
        is None
    )


def test_first_statistics_use_episodes_1_to_8_only():
    run = [Episode("success", 40, 1.0)] * 3 + [Episode("failure", 10, 1.0)] * 5
    run += [Episode("success", 999, 1.0)] * 24
    got = cal.first_statistics("ch4-simple", [run])
    assert got == {"ch4-simple.first8_success_rate": 0.375, "ch4-simple.first8_iterations_q25": 10.0,
                   "ch4-simple.first8_iterations_q50": 10.0, "ch4-simple.first8_iterations_q75": 40.0}  # fmt: skip


def _record(result, iterations, lap):
    return EpisodeRecord(0, result, "goal", iterations, lap, 0, lap, 1.0)


def test_heldin_statistics_gives_every_name_from_episode_records():
    run = cal.episodes_of(
        [_record("failure", 12, 110.0)] * 16 + [_record("success", 30, 270.0)] * 16
    )
    probe = {"probe.head_follow_p": 0.9, "probe.rear_follow_p": 0.1}
    got = cal.heldin_statistics(run[:10], {"ch4": [run], "ch4-simple": [run]}, probe)
    assert tuple(got) == cal.STATISTICS
    assert got["ch4.s_per_iteration"] == pytest.approx((16 * 110 + 16 * 270) / (16 * 42))
    assert got["probe.head_follow_p"] == 0.9
    with pytest.raises(CalibrationError, match=re.escape("learners: no runs of mode ch4-simple")):
        cal.heldin_statistics(run, {"ch4": [run]}, probe)


def test_episodes_of_reads_json_records_too():
    assert cal.episodes_of([{"outcome": "success", "iterations": 3, "lap_s": 9.5}]) == (
        Episode("success", 3, 9.5),
    )


# ----------------------------------------------------------------------------- the thesis'


def test_observed_statistics_by_hand():
    obs = cal.observed_statistics(HELDIN)
    assert tuple(obs) == cal.STATISTICS
    # Table 3.1's laps, sorted: 128.27 153.22 155.80 175.72 197.46 205.00 214.70 251.53
    assert obs["ch3.success_rate"] == Target(0.8)
    assert obs["ch3.lap_q10_s"] == Target(128.27)
    assert obs["ch3.lap_q50_s"] == Target(175.72)
    assert obs["ch3.lap_q90_s"] == Target(251.53)
    # Table 4.3, episodes 1-8, sorted: 11 13 18 20 31 31 37 57; Table 4.4: 11 15 31 33 57 77 109 129
    assert [obs[f"ch4.first8_iterations_{q}"].value for q in ("q25", "q50", "q75")] == [13, 20, 31]
    assert [obs[f"ch4-simple.first8_iterations_{q}"].value for q in ("q25", "q50", "q75")] == [
        15,
        33,
        77,
    ]
    assert obs["ch4.first8_success_rate"] == Target(0.25)
    assert obs["ch4-simple.first8_success_rate"] == Target(0.125)
    assert obs["probe.head_follow_p"] == Target(0.8, "at_least")
    assert obs["probe.rear_follow_p"] == Target(0.3, "at_most")


def test_heldin_agrees_with_the_thesis_figures_briq_already_ships():
    laps = [e["lap_s"] for e in HELDIN["table_3_1"]["episodes"] if e["outcome"] == "success"]
    assert laps == experiments.THESIS["ch3"]["laps_s"]
    for m in cal.MODES:
        s = HELDIN["seconds_per_iteration"][m]
        assert s["s_per_iteration"] == round(s["time_s"] / s["iterations"], 3)
        assert s["iterations"] == experiments.THESIS[m]["iterations"]


def test_heldin_keeps_no_failure_count_and_no_held_out_rate():
    text = repr(HELDIN)
    for word in ("successes", "per_insect", "n_failures", "count"):
        assert word not in text
    for m in cal.MODES:
        assert set(HELDIN["failures"][m]) == {
            "table", "lines", "iterations_quantiles", "share_within_short", "share_at_limit"
        }  # fmt: skip
        assert len(HELDIN["table_4_3" if m == "ch4" else "table_4_4"]["episodes"]) == 8


def test_every_heldin_value_names_its_seed_lines():
    for key in ("table_3_1", "table_4_3", "table_4_4", "reliability"):
        assert HELDIN[key]["lines"]
    for table in ("table_3_1", "table_4_3", "table_4_4"):
        assert all(e["lines"] for e in HELDIN[table]["episodes"])
    assert HELDIN["reliability"]["ours"] is True


# ----------------------------------------------------------------------------- distance


def test_robust_scales_by_hand():
    got = cal.robust_scales([{"a": 1.0, "b": 5.0}, {"a": 2.0, "b": 5.0}, {"a": 3.0, "b": None},
                             {"a": 10.0, "b": 5.0}])  # fmt: skip
    # a: median 2.5, |dev| 1.5 0.5 0.5 7.5 -> MAD 1.0
    assert got["a"] == pytest.approx(1.4826)
    assert got["b"] == math.inf  # constant: it tells no parameters apart


def test_scale_floors_are_one_thesis_episodes_worth_by_hand():
    # Table 3.1: 10 trials; Tables 4.3-4.4: episodes 1-8; the failure shares (their n is
    # the held-out number of failures) and everything else get none
    assert cal.SCALE_FLOORS == {
        "ch3.success_rate": 0.1,
        "ch4.first8_success_rate": 0.125,
        "ch4-simple.first8_success_rate": 0.125,
    }
    heldin = cal.load_heldin()
    assert cal.SCALE_FLOORS["ch3.success_rate"] == 1.0 / len(heldin["table_3_1"]["episodes"])
    for table in ("table_4_3", "table_4_4"):  # the untrained phase: the first FIRST episodes
        assert len(heldin[table]["episodes"]) == cal.FIRST
    rare = [{"r": 0.0}] * 94 + [{"r": 0.125}] * 6  # the simple learner's pilot (263128b's run)
    assert cal.robust_scales(rare)["r"] == pytest.approx(0.02968, abs=1e-5)  # the std
    assert cal.robust_scales(rare, {"r": 0.125})["r"] == 0.125
    never = [{"r": 0.0}] * 100  # the fuzzy learner's: weight 0 without a floor
    assert cal.robust_scales(never)["r"] == math.inf
    assert cal.robust_scales(never, {"r": 0.125})["r"] == 0.125
    wide = [{"r": 0.1 * i} for i in range(11)]  # MAD 0.3 x 1.4826: above the floor, kept
    assert cal.robust_scales(wide, {"r": 0.125})["r"] == pytest.approx(0.44478)
    assert cal.robust_scales([], {"r": 0.125}) == {"r": 0.125}  # no sample: the floor
    for bad in (0.0, -0.1, math.nan, math.inf, True, "0.1"):
        with pytest.raises(CalibrationError, match=r"the scale floor of r must be a positive"):
            cal.robust_scales(never, {"r": bad})
    with pytest.raises(TypeError):  # the shipped floors are read-only
        cal.SCALE_FLOORS["ch3.success_rate"] = 1.0  # type: ignore[index]


def test_distance_by_hand():
    obs = {"x": Target(10.0), "p": Target(0.8, "at_least"), "r": Target(0.3, "at_most")}
    scales = {"x": 2.0, "p": 0.1, "r": 0.1}
    assert cal.distance({"x": 10.0, "p": 0.9, "r": 0.2}, obs, scales) == 0.0
    # deviations 1, 1, 2 -> sqrt((1 + 1 + 4) / 3)
    got = cal.distance({"x": 12.0, "p": 0.7, "r": 0.5}, obs, scales)
    assert got == pytest.approx(math.sqrt(2.0))
    # a missing statistic counts MISSING_TERM; a capped one too
    assert cal.distance({"x": None}, obs, scales, ["x"]) == cal.MISSING_TERM
    assert cal.distance({"x": 1e9}, obs, scales, ["x"]) == cal.MISSING_TERM
    assert cal.distance({"x": 1e9}, obs, {"x": math.inf}, ["x"]) == 0.0


def test_distance_refuses_what_it_cannot_weigh():
    with pytest.raises(CalibrationError, match=re.escape("no observed value or scale for y")):
        cal.distance({"y": 1.0}, {"x": Target(1.0)}, {"x": 1.0}, ["y"])
    with pytest.raises(CalibrationError, match=re.escape("a scale must be positive, got 0.0")):
        cal.deviation(1.0, Target(1.0), 0.0)
    with pytest.raises(CalibrationError, match=re.escape("target kind must be one of point")):
        cal.deviation(1.0, Target(1.0, "near"), 1.0)


# ----------------------------------------------------------------------------- the probe


def test_puff_probe_head_beats_rear_and_silence_gives_nothing():
    arena = briq.load_arena("open_ch3")
    p = SimParams()
    got = cal.puff_probe(p, arena, np.random.default_rng(0), trials=60)
    assert set(got) == {"probe.head_follow_p", "probe.rear_follow_p"}
    assert got["probe.head_follow_p"] > got["probe.rear_follow_p"]
    deaf = replace(p, insect=replace(p.insect, response_rate_per_s=0.0))
    assert cal.puff_probe(deaf, arena, np.random.default_rng(0), trials=20) == {
        "probe.head_follow_p": 0.0, "probe.rear_follow_p": 0.0
    }  # fmt: skip
    again = cal.puff_probe(p, arena, np.random.default_rng(0), trials=60)
    assert again == got
    with pytest.raises(
        CalibrationError, match=re.escape("trials must be a positive integer, got 0")
    ):
        cal.puff_probe(p, arena, np.random.default_rng(0), trials=0)


# ----------------------------------------------------------------------------- one evaluation


def test_particle_seed_is_a_function_of_the_point_and_the_root():
    a = cal.particle_seed({"insect.c_half": 0.3, "maze.band_mm": 60.0}, 7)
    assert a == cal.particle_seed({"maze.band_mm": 60.0, "insect.c_half": 0.3}, 7)  # key order
    assert a != cal.particle_seed({"insect.c_half": 0.3, "maze.band_mm": 60.0}, 8)
    assert a != cal.particle_seed({"insect.c_half": 0.3, "maze.band_mm": 60.000000001}, 7)
    assert 0 <= a < 2**128
    with pytest.raises(CalibrationError, match=re.escape("root must be a non-negative integer")):
        cal.particle_seed({}, -1)


def test_simulate_gives_every_statistic_and_repeats_itself():
    point = {"maze.band_mm": 70.0, "robot.react_s": 5.0}
    kw = {"episodes": 2, "operator_episodes": 2, "probe_trials": 4}
    got = cal.simulate(point, 3, **kw)
    assert tuple(got) == cal.STATISTICS
    assert cal.simulate(point, 3, **kw) == got
    with pytest.raises(CalibrationError, match=re.escape("insect.wings: unknown parameter")):
        cal.simulate({"insect.wings": 2.0}, 3, **kw)


def test_nothing_held_out_is_read_by_the_calibration():
    """The held-out tables live in briq/data/thesis.toml (briq.experiments.THESIS) and
    measured.toml (briq.experiments.measured); neither the calibration's core nor its
    run reads them: only `briq calibrate predict` (cli/calibrate.py) hands THESIS to
    thesis_heldout, to print it beside the predictions."""
    import ast
    from pathlib import Path

    for module in ("calibration.py", "abcsmc.py"):
        tree = ast.parse((Path(cal.__file__).parent / module).read_text())
        reads = []
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr in ("THESIS", "measured"):
                reads.append(ast.unparse(node))
            if isinstance(node, ast.ImportFrom) and node.module == "briq.experiments":
                reads += [a.name for a in node.names]
            if isinstance(node, ast.Constant) and node.value in ("thesis.toml", "measured.toml"):
                reads.append(repr(node.value))
        assert reads == [], (module, reads)
