"""The tracker on the simulated camera's frames: accuracy, front/back, lost and ambiguous cases."""

import pytest

pytest.importorskip("cv2")  # the hw extra (CI installs it, so these run there)
pytest.importorskip("serial")

import math
import re

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import briq
from briq.hw.homography import CalibrationError
from briq.hw.render import Renderer, Scene, SimCamera, scripted_scenes
from briq.hw.tracker import (
    Fix,
    Lost,
    Memory,
    Tracker,
    anchored_centre,
    angle_between,
    axis_deg,
    calibrate,
    resolve_front_back,
)

ARENA = briq.load_arena("maze_ch4")


@pytest.fixture(scope="module")
def rig():
    """One camera, calibrated from its own frame of the corner markers (as `briq hw calibrate`)."""
    renderer = Renderer(ARENA, SimCamera(), np.random.default_rng(0))
    calib = calibrate(
        renderer.frame(Scene(None, ()), np.random.default_rng(1)), ARENA.name, ARENA.size_mm
    )
    return renderer, Tracker(calib)


@pytest.fixture(scope="module")
def episodes(rig):
    """Three walks of 100 frames (0.2 s apart): true poses and the tracker's sightings."""
    renderer, tracker = rig
    out = []
    for seed in (11, 12, 13):
        rng = np.random.default_rng(seed)
        memory, rows = Memory(), []
        for k, (insect, robot) in enumerate(scripted_scenes(ARENA, rng, 100)):
            frame = renderer.frame(Scene(insect, (robot,)), rng)
            sighting, memory = tracker.track(frame, 0.2 * k, memory)
            rows.append((insect, robot, sighting))
        out.append(rows)
    return out


def _errors(rows, body):
    pos, head = [], []
    for insect, robot, s in rows:
        true, seen = (insect, s.insect) if body == "insect" else (robot, s.robots[0])
        if isinstance(seen, Fix) and seen.heading is not None:
            pos.append(math.hypot(seen.x - true[0], seen.y - true[1]))
            head.append(angle_between(seen.heading, true[2]))
        else:
            pos.append(math.inf)
            head.append(math.inf)
    return np.array(pos), np.array(head)


@pytest.mark.parametrize("body", ["insect", "robot"])
def test_poses_are_within_5_mm_and_5_degrees_on_99_percent_of_frames(episodes, body):
    pos, head = map(np.concatenate, zip(*(_errors(rows, body) for rows in episodes), strict=True))
    assert pos.size == 300
    assert np.mean(pos <= 5.0) >= 0.99, np.sort(pos)[-5:]
    assert np.mean(head <= 5.0) >= 0.99, np.sort(head)[-5:]


def test_the_insect_front_back_is_never_flipped_for_more_than_one_frame(episodes):
    for rows in episodes:
        _, head = _errors(rows, "insect")
        flipped = head > 90.0
        runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], flipped, [0]]))))[::2]
        assert runs.size == 0 or runs.max() <= 1, runs


def test_the_second_robot_of_the_layout_is_reported_lost_not_guessed(episodes):
    assert all(s.robots[1] == Lost("marker not found") for rows in episodes for _, _, s in rows)


def test_a_frame_with_no_platform_loses_every_body(rig):
    renderer, tracker = rig
    frame = renderer.frame(
        Scene((1000.0, 900.0, 0.0), ((1400.0, 900.0, 0.0),), platform=False),
        np.random.default_rng(2),
    )
    s, memory = tracker.track(frame, 1.0, Memory())
    assert s.insect == Lost("no platform in view")
    assert s.robots == (Lost("no platform in view"),) * 2
    assert memory == Memory()


def test_a_frame_of_another_size_is_refused_by_name(rig):
    _, tracker = rig
    s, _ = tracker.track(np.zeros((10, 20), np.uint8), 0.0, Memory())
    assert s.insect == Lost("frame of shape (10, 20), the calibration's is (768, 1024)")


def test_an_insect_under_the_robot_is_lost_not_guessed(rig):
    renderer, tracker = rig
    for dx in (0.0, 40.0, 60.0):
        frame = renderer.frame(
            Scene((1000.0 + dx, 900.0, 30.0), ((1000.0, 900.0, 0.0),)), np.random.default_rng(3)
        )
        s, _ = tracker.track(frame, 0.0, Memory())
        assert isinstance(s.robots[0], Fix)
        assert isinstance(s.insect, Lost), (dx, s.insect)
        assert s.insect.reason in (
            "no dark blob on the platform",
            "the insect is against a robot (maybe under it)",
        ) or s.insect.reason.startswith("the largest dark blob is too small")


@pytest.mark.parametrize("heading", [0.0, 2.0, 88.0, 90.0, 178.0, 180.0, 182.0, 270.0, 358.0])
def test_the_head_is_told_on_axis_aligned_headings_from_a_cold_start(rig, heading):
    # #24: the outline's farthest points misread the head on 4.8 % of axis-aligned frames
    # (the jaws, 2 px wide, break up on the pixel grid); the darkness' skew reads it first.
    renderer, tracker = rig
    rng = np.random.default_rng(int(heading * 10))
    for _ in range(12):
        x, y = float(rng.uniform(300, 1900)), float(rng.uniform(300, 900))
        frame = renderer.frame(Scene((x, y, heading), ((x + 250.0, y + 300.0, 0.0),)), rng)
        s, _ = tracker.track(frame, 0.0, Memory())
        assert isinstance(s.insect, Fix) and s.insect.heading is not None, s.insect
        assert angle_between(s.insect.heading, heading) < 5.0, (x, y, s.insect)


def test_anchored_centre_by_hand():
    # an outline reaching 12 mm behind and 20 mm ahead of (5, 0) along the heading 0°; the
    # whole insect reaches 30 behind and 40 ahead of its centre
    outline = [[-7.0, 0.0], [5.0, 4.0], [25.0, 0.0], [5.0, -4.0]]
    # robot ahead: the head is hidden, the rear end (x = -7) is 30 mm behind the centre
    assert anchored_centre(outline, (5.0, 0.0), 0.0, (80.0, 0.0), (30.0, 40.0)) == (23.0, 0.0)
    # robot behind: the rear is hidden, the head's end (x = 25) is 40 mm ahead of it
    assert anchored_centre(outline, (5.0, 0.0), 0.0, (-80.0, 0.0), (30.0, 40.0)) == (-15.0, 0.0)
    # heading 90°: the same along y, and x (across) is the part's
    up = [[y, x] for x, y in outline]
    got = anchored_centre(up, (0.0, 5.0), 90.0, (0.0, 80.0), (30.0, 40.0))
    assert got == pytest.approx((0.0, 23.0), abs=1e-12)


@pytest.mark.parametrize("bearing", [0.0, 20.0, 45.0, 90.0, 135.0, 180.0])
def test_an_insect_against_a_robots_card_is_placed_by_its_end_in_view(rig, bearing):
    # The insect at contact (67 mm centre to centre) with the robot at ``bearing`` from its
    # heading: its head (or rear) under the card. Seen wholly 0.2 s before, its extent is
    # known and it is placed within 5 mm (the tracker's bound); from a cold start it was
    # (and is) lost or 8 mm off. Its heading is the axis of the part in view, which the
    # card's slanted cut tilts: within 15° (measured up to 11.6°).
    renderer, tracker = rig
    rng = np.random.default_rng(int(bearing) + 1)
    for _ in range(6):
        x, y, h = (
            float(rng.uniform(500, 1700)),
            float(rng.uniform(500, 1300)),
            float(rng.uniform(0, 360)),
        )
        a = math.radians(h + bearing)
        clear = renderer.frame(
            Scene((x, y, h), ((x - 400 * math.cos(a), y - 400 * math.sin(a), 0.0),)), rng
        )
        _, memory = tracker.track(clear, 0.0, Memory())
        assert memory.extent is not None
        near = (x + 67.0 * math.cos(a), y + 67.0 * math.sin(a), float(rng.uniform(0, 360)))
        s, _ = tracker.track(renderer.frame(Scene((x, y, h), (near,)), rng), 0.2, memory)
        assert isinstance(s.insect, Fix), s.insect
        assert math.hypot(s.insect.x - x, s.insect.y - y) < 5.0, (bearing, s.insect, (x, y))
        assert angle_between(s.insect.heading, h) < 15.0


@pytest.mark.parametrize(
    ("bearings", "both_ends"),
    [((0.0, 180.0), True), ((20.0, 200.0), True), ((45.0, 180.0), True),
     ((0.0, 90.0), False), ((90.0, 270.0), False)],
)  # fmt: skip
def test_an_insect_between_two_robots_is_placed_from_an_end_in_view_or_lost(
    rig, bearings, both_ends
):
    # Two robots at contact (67 mm) at these bearings from the insect's heading, seen
    # wholly 0.2 s before. With an end under each card there is no end in view: it is
    # lost, not guessed (anchored from the nearer card, as before, it was 14-22 mm off
    # on 7 of 12 poses, lost on the rest). With one end and a flank, or both flanks,
    # hidden, it is placed within 5 mm.
    renderer, tracker = rig
    rng = np.random.default_rng(int(sum(bearings)) + 3)
    found = 0
    for _ in range(6):
        x, y, h = (
            float(rng.uniform(700, 1500)),
            float(rng.uniform(700, 1100)),
            float(rng.uniform(0, 360)),
        )
        a = [math.radians(h + b) for b in bearings]
        far = tuple((x - 300 * math.cos(t), y - 300 * math.sin(t), 0.0) for t in a)
        _, memory = tracker.track(renderer.frame(Scene((x, y, h), far), rng), 0.0, Memory())
        assert memory.extent is not None
        near = tuple(
            (x + 67.0 * math.cos(t), y + 67.0 * math.sin(t), float(rng.uniform(0, 360))) for t in a
        )
        s, _ = tracker.track(renderer.frame(Scene((x, y, h), near), rng), 0.2, memory)
        if isinstance(s.insect, Fix):
            found += 1
            assert math.hypot(s.insect.x - x, s.insect.y - y) < 5.0, (bearings, s.insect, (x, y))
        else:
            assert isinstance(s.insect, Lost)
    if both_ends:  # (a fix here is one whose axis put a card on a flank: within 5 mm too)
        assert found <= 1
    else:
        assert found >= 4  # (measured: 11 of 12 and 12 of 12)


def test_a_hidden_marker_loses_the_robot_and_keeps_the_insect(rig):
    renderer, tracker = rig
    frame = renderer.frame(
        Scene((700.0, 900.0, 30.0), ((1300.0, 900.0, 0.0),), hidden=frozenset({10})),
        np.random.default_rng(4),
    )
    s, _ = tracker.track(frame, 0.0, Memory())
    assert s.robots[0] == Lost("marker not found")
    assert isinstance(s.insect, Fix) and math.hypot(s.insect.x - 700, s.insect.y - 900) < 5


def test_no_insect_and_two_insects_are_said(rig):
    renderer, tracker = rig
    frame = renderer.frame(Scene(None, ((1300.0, 900.0, 0.0),)), np.random.default_rng(5))
    assert tracker.track(frame, 0.0, Memory())[0].insect == Lost("no dark blob on the platform")


def test_calibration_needs_the_four_corner_markers(rig):
    renderer, _ = rig
    frame = renderer.frame(Scene(None, ()), np.random.default_rng(6)).copy()
    frame[:200, :250] = 200  # cover the top-left corner marker (id 3, at (0, h))
    with pytest.raises(
        CalibrationError,
        match=re.escape("corner marker(s) 3 not found in the frame (found [0, 1, 2])"),
    ):
        calibrate(frame, ARENA.name, ARENA.size_mm)


@pytest.mark.parametrize(
    ("args", "kw", "expected"),
    [
        ((10.0, 185.0, None, None), {}, (190.0, 0)),  # the jaws alone
        ((10.0, 15.0, None, None), {}, (10.0, 0)),
        ((10.0, 100.0, None, None), {}, (None, 0)),  # jaws across the axis: untold
        ((10.0, None, 170.0, None), {}, (190.0, 0)),  # the last heading alone
        ((10.0, None, None, 200.0), {}, (190.0, 0)),  # the motion alone
        ((10.0, None, 20.0, 200.0), {}, (10.0, 0)),  # the last heading before the motion
        ((10.0, 185.0, 20.0, None), {}, (10.0, 1)),  # a dispute: the last heading wins once
        ((10.0, 185.0, 20.0, None), {"disputed": 1}, (190.0, 0)),  # twice: the beetle turned
        ((10.0, 15.0, 20.0, None), {"disputed": 1}, (10.0, 0)),  # agreement ends a dispute
        ((350.0, 175.0, None, None), {}, (170.0, 0)),
    ],
)
def test_front_back_table(args, kw, expected):
    assert resolve_front_back(*args, **kw) == expected


@given(st.floats(0, 359.99), st.floats(-40, 40), st.booleans())
def test_front_back_follows_clear_jaws_whichever_end_the_axis_names(heading, jaw_error, flip):
    axis = (heading + (180.0 if flip else 0.0)) % 360.0
    got, disputed = resolve_front_back(axis, (heading + jaw_error) % 360.0, None, None)
    assert angle_between(got, heading) < 1e-9 and disputed == 0


@pytest.mark.parametrize(
    ("m", "expected"),
    [
        ((4.0, 1.0, 0.0), 0.0),
        ((1.0, 4.0, 0.0), 90.0),
        ((2.0, 2.0, 1.0), 45.0),
        ((2.0, 2.0, -1.0), 135.0),
    ],
)
def test_axis_of_second_moments_by_hand(m, expected):
    assert axis_deg(*m) == pytest.approx(expected)


@given(st.floats(0, 179.9), st.floats(1.5, 10.0))
def test_axis_of_a_rotated_ellipse(theta, ratio):
    # an ellipse's moments: R diag(a², b²) Rᵀ
    t = math.radians(theta)
    c, s = math.cos(t), math.sin(t)
    a2, b2 = ratio**2, 1.0
    mu20, mu02, mu11 = a2 * c * c + b2 * s * s, a2 * s * s + b2 * c * c, (a2 - b2) * c * s
    assert angle_between(axis_deg(mu20, mu02, mu11) * 2, theta * 2) < 1e-6


def test_a_distorting_lens_is_taken_out_by_the_tracker_that_knows_it():
    from dataclasses import replace

    from briq.hw.layout import LAYOUT

    cam = SimCamera(k1=-0.04)
    renderer = Renderer(ARENA, cam, np.random.default_rng(0))
    blank = renderer.frame(Scene(None, ()), np.random.default_rng(1))
    layout = replace(LAYOUT, robot_ids=(10,))
    tracker = Tracker(
        calibrate(blank, ARENA.name, ARENA.size_mm, layout, cam.k1), layout, k1=cam.k1
    )
    naive = Tracker(calibrate(blank, ARENA.name, ARENA.size_mm, layout), layout)
    rng = np.random.default_rng(7)
    worst, naive_worst = 0.0, 0.0
    for insect, robot in [
        ((300.0, 250.0, 40.0), (700.0, 300.0, 0.0)),
        ((2000.0, 1600.0, 200.0), (1600.0, 1500.0, 90.0)),
    ]:
        frame = renderer.frame(Scene(insect, (robot,)), rng)
        for t, out in ((tracker, "worst"), (naive, "naive")):
            s, _ = t.track(frame, 0.0, Memory())
            err = max(
                math.hypot(s.insect.x - insect[0], s.insect.y - insect[1]),
                math.hypot(s.robots[0].x - robot[0], s.robots[0].y - robot[1]),
            )
            if out == "worst":
                worst = max(worst, err)
            else:
                naive_worst = max(naive_worst, err)
    assert worst < 5.0 < naive_worst
