"""briq.abcsmc (#24): the calibration run is a function of its seed, on any executor and
across an interruption; the folder refuses another run; the first tolerance is the
pilot's median distance, computed here by hand from the pilot's journal."""

from __future__ import annotations

import json
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from briq import abcsmc
from briq import calibration as cal

# The smallest run that takes every step: a pilot, two generations, resampled weights.
TINY = abcsmc.Plan(pilot=3, population=2, generations=2, max_simulations=100, episodes=8,
                   operator_episodes=1, probe_trials=4)  # fmt: skip


@pytest.fixture(scope="module")
def straight(tmp_path_factory: pytest.TempPathFactory) -> abcsmc.Result:
    """TINY run uninterrupted, here, one evaluation at a time."""
    return abcsmc.calibrate(tmp_path_factory.mktemp("straight"), TINY)


def _doc(folder: Path) -> dict:
    return json.loads((folder / "posterior.json").read_text(encoding="utf-8"))


def test_a_run_writes_its_folder_and_two_generations(straight):
    assert [g.t for g in straight.generations] == [0, 1]
    assert straight.stopped == "2 generations (plan.generations)"
    assert straight.simulations == TINY.pilot + sum(g.evaluations for g in straight.generations)
    doc = _doc(straight.folder)
    assert doc["format"] == abcsmc.FORMAT and doc["generation"] == 1
    assert len(doc["points"]) == TINY.population == len(doc["statistics"])
    assert math.isclose(sum(doc["weights"]), 1.0)
    priors = cal.load_priors()
    for p in doc["points"]:  # every particle inside the prior's box, in values, not logs
        for q in priors.params:
            assert q.low <= p[q.name] <= q.high, q.name
    lines = (straight.folder / "pilot.jsonl").read_text().splitlines()
    assert len(lines) == TINY.pilot


def test_the_first_tolerance_is_the_pilots_median_distance_by_hand(straight):
    observed = cal.observed_statistics(cal.load_heldin())
    names = cal.load_priors().statistics
    pilot = [
        json.loads(x)["statistics"]
        for x in (straight.folder / "pilot.jsonl").read_text().splitlines()
    ]
    scales = cal.robust_scales(pilot, cal.SCALE_FLOORS)
    scales = {n: scales.get(n, math.inf) for n in names}
    # the scales the run weighed its distances with, floors and all, are on file
    recorded = _doc(straight.folder)["scales"]
    assert {n: recorded.get(n) for n in names} == {
        n: (None if math.isinf(v) else v) for n, v in scales.items()
    }
    d = sorted(cal.distance(s, observed, scales, names) for s in pilot)
    assert straight.generations[0].epsilon == pytest.approx(d[1])  # the median of three
    # and each accepted particle of generation 1 lies within generation 1's tolerance
    doc = _doc(straight.folder)
    eps1 = straight.generations[1].epsilon
    for s in doc["statistics"]:
        assert cal.distance(s, observed, scales, names) <= eps1 + 1e-12


def test_the_run_does_not_depend_on_the_executor(straight, tmp_path):
    with ProcessPoolExecutor(2) as pool:
        pooled = abcsmc.calibrate(tmp_path, TINY, executor=pool, width=3)
    assert pooled.posterior == straight.posterior
    assert pooled.generations == straight.generations


class _Cut(Exception):
    pass


def _cut_at(stage: str, evaluated: int):
    def tick(p: abcsmc.Progress) -> None:
        if p.stage == stage and p.evaluated == evaluated:
            raise _Cut

    return tick


def test_a_run_interrupted_in_a_generation_goes_on_to_the_same_posterior(straight, tmp_path):
    with pytest.raises(_Cut):
        abcsmc.calibrate(tmp_path, TINY, tick=_cut_at("generation 1", 1))
    assert _doc(tmp_path)["generation"] == 0  # generation 0 was kept, 1 was cut off
    again = abcsmc.calibrate(tmp_path, TINY)
    assert again.posterior == straight.posterior
    assert again.generations == straight.generations
    # a finished run called again runs nothing more and says the same
    assert (
        abcsmc.calibrate(tmp_path, TINY, tick=_cut_at("pilot", 1)).posterior == straight.posterior
    )


def test_a_run_interrupted_in_the_pilot_keeps_its_lines_and_drops_a_cut_off_one(straight, tmp_path):
    with pytest.raises(_Cut):
        abcsmc.calibrate(tmp_path, TINY, tick=_cut_at("pilot", 2))
    path = tmp_path / "pilot.jsonl"
    lines = path.read_text().splitlines()
    assert len(lines) == 2  # written, then ticked
    path.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # a write cut off
    seen = []
    again = abcsmc.calibrate(tmp_path, TINY, tick=lambda p: seen.append(p))
    assert [p.done for p in seen if p.stage == "pilot"] == [2, 3]  # lines 2 and 3 ran again
    assert again.posterior == straight.posterior
    assert path.read_text() == (straight.folder / "pilot.jsonl").read_text()


def test_the_seed_draws_the_pilot_and_seeds_every_simulation():
    priors = cal.load_priors()
    assert abcsmc._pilot_points(priors, TINY) == abcsmc._pilot_points(priors, TINY)
    assert abcsmc._pilot_points(priors, TINY) != abcsmc._pilot_points(priors, replace(TINY, seed=1))
    assert (abcsmc._seed_words(0, 1, 2) != abcsmc._seed_words(1, 1, 2)).any()
    assert (abcsmc._seed_words(0, 1, 2) != abcsmc._seed_words(0, 2, 2)).any()


def test_a_folder_of_another_run_is_refused_naming_the_field(straight):
    with pytest.raises(
        abcsmc.CalibrationRunError, match=r"plan\.population: the folder's run has 2, this call 3"
    ):
        abcsmc.calibrate(straight.folder, replace(TINY, population=3))


def test_a_folder_of_a_run_with_other_scale_floors_is_refused(straight, tmp_path):
    # a run of before the floors (its manifest has none) measured distances another way:
    # going on with it would mix two distances in one posterior
    have = json.loads((straight.folder / "manifest.json").read_text(encoding="utf-8"))
    assert have["scale_floors"] == cal.SCALE_FLOORS
    del have["scale_floors"]
    (tmp_path / "manifest.json").write_text(json.dumps(have), encoding="utf-8")
    with pytest.raises(
        abcsmc.CalibrationRunError, match=r"scale_floors: the folder's run has None, this call \{"
    ):
        abcsmc.calibrate(tmp_path, TINY)


def test_a_foreign_folder_without_a_manifest_is_refused(tmp_path):
    (tmp_path / "abc.db").write_bytes(b"")
    with pytest.raises(abcsmc.CalibrationRunError, match=r"no manifest\.json"):
        abcsmc.calibrate(tmp_path, TINY)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"population": 0}, "plan.population: expected a positive integer, got 0"),
        ({"seed": -1}, "plan.seed: expected a non-negative integer, got -1"),
        ({"min_acceptance": 1.0}, r"plan.min_acceptance: expected a share in \[0, 1\), got 1.0"),
        ({"pilot": 1}, "plan.pilot: at least 2"),
        ({"episodes": 7}, "plan.episodes: at least 8"),
    ],
)
def test_a_bad_plan_is_refused_before_anything_runs(tmp_path, change, message):
    with pytest.raises(cal.CalibrationError, match=message):
        abcsmc.calibrate(tmp_path / "run", replace(TINY, **change))
    assert not (tmp_path / "run").exists()


def test_bad_priors_are_refused_up_front_naming_each_problem(tmp_path):
    text = Path(cal.__file__).with_name("data").joinpath("calibration_priors.toml").read_text()
    text = text.replace('["insect.c_half"]', '["insect.c_halve"]')
    text = text.replace('"ch3.success_rate",', '"ch3.success_rate", "ch3.lap_mean_s",', 1)
    bad = tmp_path / "priors.toml"
    bad.write_text(text)
    with pytest.raises(cal.CalibrationError) as err:
        abcsmc.calibrate(tmp_path / "run", TINY, priors=str(bad))
    assert "insect.c_halve: unknown parameter" in str(err.value)
    assert "statistic 'ch3.lap_mean_s': the simulator cannot produce it" in str(err.value)
    assert not (tmp_path / "run").exists()


def test_the_sampler_restores_the_global_generators():
    np.random.seed(7)
    want = np.random.random()
    np.random.seed(7)
    with abcsmc._global_rngs(abcsmc._seed_words(0, 0, 0)):
        np.random.random()
    assert np.random.random() == want
