"""Chapter 6 on the simulator: the camera's view, the track file, the run's bookkeeping."""

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from briq.agents.hierarchical import HierConfig
from briq.chapters.ch6 import Ch6Config
from briq.experiments_ch6 import act_paths, block_distances, experiment_ch6, run_ch6, summary_ch6
from briq.geometry.camera import insect_position
from briq.sim.camera import CameraParams, look
from briq.sim.ch6 import CameraStage, Ch6SimParams, TrackError, load_track, track_from_dict
from briq.tasks.ch6 import load_ch6_params

P = load_ch6_params()
DIMS = {"r1": P.r1_mm, "l": P.l_mm, "h1": P.h1_mm}
CAM = CameraParams()
TRACK = load_track("track_ch6")
CFG = HierConfig(P, TRACK.points, TRACK.closed)
CH6CFG = Ch6Config(CFG, TRACK)
STAGE = CameraStage(TRACK, P, Ch6SimParams())


def test_look_sees_in_view_and_reads_back_to_the_insect():
    rng = np.random.default_rng(0)
    robot = (500.0, 500.0, 0.0)
    insect = (650.0, 520.0)
    r = look(
        robot,
        (0.0, 40.0),
        False,
        insect,
        rng,
        replace(CAM, azimuth_sd_deg=0.0, elevation_sd_deg=0.0),
        **DIMS,
    )
    assert r is not None
    b = insect_position([robot[0], robot[1]], robot[2], r.azimuth_deg, r.elevation_deg, **DIMS)
    assert b == pytest.approx(insect, abs=1e-9)
    # the noise is on the reading, the servos hold the true aim
    r2 = look(robot, (0.0, 40.0), False, insect, np.random.default_rng(0), CAM, **DIMS)
    assert r2.aim == r.aim and (r2.azimuth_deg, r2.elevation_deg) != (
        r.azimuth_deg,
        r.elevation_deg,
    )


@pytest.mark.parametrize(
    ("robot", "pointing", "tracking", "insect"),
    [
        ((500.0, 500.0, 0.0), (0.0, 40.0), False, (350.0, 500.0)),  # behind: outside the pan limit
        ((500.0, 500.0, 0.0), (0.0, 40.0), True, (2000.0, 500.0)),  # beyond range_mm
        (
            (500.0, 500.0, 0.0),
            (0.0, 40.0),
            True,
            (530.0, 500.0),
        ),  # under the pivot: eq. 6.1's domain
        (
            (500.0, 500.0, 0.0),
            (90.0, 40.0),
            False,
            (650.0, 520.0),
        ),  # not where it points, not tracked
    ],
)
def test_look_does_not_see(robot, pointing, tracking, insect):
    assert look(robot, pointing, tracking, insect, np.random.default_rng(0), CAM, **DIMS) is None


def test_look_tracks_outside_the_view():
    # not in the field of view, but tracked: the servos followed it
    r = look(
        (500.0, 500.0, 0.0),
        (90.0, 40.0),
        True,
        (650.0, 520.0),
        np.random.default_rng(0),
        CAM,
        **DIMS,
    )
    assert r is not None


def test_track_ch6_is_the_thesis_platform_with_a_closed_loop():
    assert TRACK.size_mm == (1960.0, 1470.0) and TRACK.closed
    assert TRACK.insect_start[:2] == (980.0, 735.0)  # the centre
    a = TRACK.arena()
    assert a.size_mm == TRACK.size_mm and not a.goal and not a.restricted


def test_track_errors_are_all_reported():
    d = {
        "name": "t",
        "size_mm": [100, 100],
        "points": [[0, 0], [0, 0]],
        "insect_start": [200, 0, 0],
        "robot_start": [0, 0],
        "closed": "yes",
        "extra": 1,
    }
    with pytest.raises(TrackError, match=re.escape("t: unknown field 'extra'")):
        track_from_dict(d, "t")
    del d["extra"]
    msg = "t: closed: expected true or false, got 'yes'; robot_start: expected 3 finite numbers, got [0, 0]"
    with pytest.raises(TrackError, match=re.escape(msg)):
        track_from_dict(d, "t")
    d.update(closed=False, robot_start=[0, 0, 0])
    with pytest.raises(TrackError, match=re.escape("points: trajectory points 0 and 1 coincide")):
        track_from_dict(d, "t")
    d["points"] = [[0, 0], [10, 0]]
    with pytest.raises(
        TrackError, match=re.escape("insect_start: (200.0, 0.0) is outside the platform")
    ):
        track_from_dict(d, "t")
    with pytest.raises(
        TrackError,
        match=re.escape("nope.txt: not a shipped track (track_ch6) and not a .toml file"),
    ):
        load_track("nope.txt")


def test_run_ch6_takes_the_iterations_it_is_asked_and_is_reproducible():
    def go():
        return run_ch6(CH6CFG, STAGE, 40, np.random.default_rng(4), np.random.default_rng(3))

    a, b = go(), go()
    acts = [r for r in a.records if r["type"] == "step" and r["reply"]["type"] == "actions"]
    assert [r["reply"]["iteration"] for r in acts] == list(range(1, 41))
    assert sum(e.iterations for e in a.episodes) == 40 and a.episodes[-1].reason == "budget"
    assert a.records == b.records and np.array_equal(
        a.brain.hier.q_behavior, b.brain.hier.q_behavior
    )
    # each action's path stays on the platform; every action was tried and counted
    assert len(a.paths) == 40
    assert all(0 <= x <= 1960 and 0 <= y <= 1470 for path in a.paths for x, y in path)
    h = a.brain.hier
    assert np.sum(h.tries) <= 40 and np.sum(h.successes) <= np.sum(h.tries)
    d = block_distances(a.paths, TRACK, 25)
    assert len(d) == 2 and all(math.isfinite(v) and v >= 0 for v in d)


def test_an_actions_path_is_the_one_the_record_after_it_carries():
    recs = [
        {"type": "step", "reply": {"type": "search"}, "path": [[0, 0]]},
        {"type": "step", "reply": {"type": "actions"}, "path": [[1, 1]]},
        {"type": "step", "reply": {"type": "actions"}, "path": [[2, 2], [3, 3]]},
        {"type": "sim_end", "reply": {"type": "episode_end"}, "path": [[4, 4]]},
        {"type": "episode"},
    ]
    assert act_paths(recs) == [[[2, 2], [3, 3]], [[4, 4]]]


def test_run_ch6_refuses_a_bad_budget():
    with pytest.raises(ValueError, match=re.escape("iterations must be a positive integer, got 0")):
        run_ch6(CH6CFG, STAGE, 0, np.random.default_rng(0), np.random.default_rng(0))


def test_experiment_ch6_is_paired_and_summarised():
    res = experiment_ch6(CH6CFG, Ch6SimParams(), seeds=2, iterations=30, block=10, seed=7)
    assert [r["seed_index"] for r in res] == [0, 1]
    assert all(len(r[m]["block_mm"]) == 3 for r in res for m in ("learner", "baseline"))
    # learning off: the baseline's behaviour table stays zero
    assert all(v == 0.0 for r in res for v in r["baseline"]["value_sums"])
    s = summary_ch6(res, 30, 10, 7)
    assert [(b["first"], b["last"]) for b in s["blocks"]] == [(1, 10), (11, 20), (21, 30)]
    for b in s["blocks"]:
        lo, hi = b["learner"]["ci95_mm"]
        assert lo <= b["learner"]["mean_mm"] <= hi
    # the last blocks leave the first out; the difference is the seeds' mean of paired differences
    assert s["last_blocks"] == 2
    want = np.mean(
        [
            np.mean(r["learner"]["block_mm"][1:]) - np.mean(r["baseline"]["block_mm"][1:])
            for r in res
        ]
    )
    assert s["learner_minus_baseline_mm"] == pytest.approx(want)
    assert s["blocks"][0]["learner"]["mean_mm"] == pytest.approx(
        np.mean([r["learner"]["block_mm"][0] for r in res])
    )
    assert experiment_ch6(CH6CFG, Ch6SimParams(), seeds=2, iterations=30, block=10, seed=7) == res
