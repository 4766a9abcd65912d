"""Chapter 6 in briq.hw: the on-board camera's pinhole and tracking law, the servos over a real
pseudo-terminal, the readings of emulated frames against the simulator's truth, one episode over
real pipes read by briq plot, and the hostile cases (a silent servo port, an insect never seen)."""

import pytest

pytest.importorskip("cv2")  # the hw extra (CI installs it, so these run there)
pytest.importorskip("serial")

import json
import math
import os
import re
import subprocess
import sys

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from briq.geometry.camera import aim, insect_xy
from briq.geometry.track import load_track
from briq.hw.emulator import Rig, SerialEmulator, servo_handler
from briq.hw.onboard import (
    Blob,
    Onboard,
    OnboardParams,
    find_insect,
    floor_centroid,
    random_view,
    render_onboard,
)
from briq.hw.pinhole import (
    ServoLimits,
    camera_axes,
    centre_px,
    floor_reading,
    focal_px,
    optics_for,
    pixel_floor,
    pixel_reading,
    project,
    robot_frame,
    track_step,
)
from briq.hw.servo import SerialServos, ServoError, encode_point
from briq.hw.shim import InProcessController, ShimParams, run
from briq.hw.simrig import open_sim
from briq.sim.camera import CameraParams
from briq.sim.ch6 import Ch6SimParams
from briq.tasks.ch6 import Ch6Params

OPTICS = optics_for(Ch6Params(), CameraParams())  # 320 × 240, 60° × 40°, r1 20, l 30, h1 60 mm
TRACK = load_track("track_ch6")
ARENA = TRACK.arena()
CH6 = Ch6SimParams().sim
BOUND_DEG = 1.0  # the simulator's own camera noise, CameraParams.azimuth_sd_deg (1 σ)


# ----------------------------------------------------------------------- the pinhole, by hand


def test_the_camera_sits_on_eq_6_1s_arm_and_looks_at_its_floor_point():
    # pointing (0°, 45°): the centre at l cos 45° = 21.2132 ahead of the pivot (r1 = 20) and
    # h1 + l sin 45° = 81.2132 up; the axis 45° from the vertical meets the floor 81.2132 on:
    # x = 20 + 21.2132 + 81.2132 = 122.4264, eq. 6.1-6.2's point
    c, r, d, f = camera_axes((0.0, 45.0), OPTICS)
    assert c.tolist() == pytest.approx([41.2132, 0.0, 81.2132], abs=1e-4)
    assert np.cross(r, d).tolist() == pytest.approx(f.tolist())  # right × down = forward
    b = insect_xy((0.0, 0.0), 0.0, 0.0, 45.0, r1=20.0, l=30.0, h1=60.0)
    assert b == pytest.approx((122.4264, 0.0), abs=1e-4)
    px, front = project([b], (0.0, 45.0), OPTICS)
    assert front.all() and px[0].tolist() == pytest.approx([159.5, 119.5])


def test_a_pixel_at_the_bottom_edge_by_hand():
    # the bottom edge is fov_v / 2 = 20° below the axis: a ray 25° from the vertical from the
    # centre (41.2132, 81.2132) meets the floor at 41.2132 + 81.2132 tan 25° = 79.0835; that
    # point is D = 59.0835 from the pivot, so θ3 = acos(30 / √(D² + 60²)) − atan2(60, D) = 23.688°
    cx, cy = centre_px(OPTICS)
    fy = focal_px(OPTICS)[1]
    assert fy * math.tan(math.radians(20.0)) == pytest.approx(120.0)
    assert pixel_floor((cx, cy + 120.0), (0.0, 45.0), OPTICS) == pytest.approx(
        (79.0835, 0.0), abs=1e-4
    )
    assert pixel_reading((cx, cy + 120.0), (0.0, 45.0), OPTICS) == pytest.approx(
        (0.0, 23.688), abs=1e-3
    )


def test_a_pixel_above_the_horizon_sees_no_floor():
    assert pixel_floor((159.5, -2000.0), (0.0, 80.0), OPTICS) is None
    assert floor_reading((25.0, 0.0), OPTICS) is None  # within l of the pivot: no elevation sees it


@given(
    st.floats(-120.0, 120.0), st.floats(5.0, 80.0),  # the servos
    st.floats(-40.0, 40.0), st.floats(-25.0, 25.0),  # the reading, off the servos' pointing
)  # fmt: skip
def test_round_trip_angle_pixel_angle(pan, tilt, d_az, d_el):
    reading = (pan + d_az, min(max(tilt + d_el, 1.0), 85.0))
    b = insect_xy((0.0, 0.0), 0.0, *reading, r1=20.0, l=30.0, h1=60.0)
    px, front = project([b], (pan, tilt), OPTICS)
    if not front[0]:
        return  # behind the camera: no pixel to go back from
    back = pixel_reading(tuple(px[0]), (pan, tilt), OPTICS)
    assert back is not None
    assert (back[0] - reading[0] + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-6)
    assert back[1] == pytest.approx(reading[1], abs=1e-6)
    # and the pixel's floor point is the reading's (the second invariant)
    assert pixel_floor(tuple(px[0]), (pan, tilt), OPTICS) == pytest.approx(b, abs=1e-6)


def test_robot_frame_by_hand():
    assert robot_frame((100.0, 50.0, 180.0), [[90.0, 50.0], [100.0, 60.0]]).round(9).tolist() == [
        [10.0, 0.0],
        [0.0, -10.0],
    ]


@pytest.mark.parametrize(
    ("pointing", "reading", "dt", "expected"),
    [
        ((0.0, 40.0), (30.0, 35.0), 0.1, (12.0, 35.0)),  # pan bounded by 120°/s · 0.1 s
        ((0.0, 40.0), (-5.0, 70.0), 0.1, (-5.0, 52.0)),
        ((100.0, 40.0), (-170.0, 40.0), 1.0, (-20.0, 40.0)),  # never across the back: the long way
        ((110.0, 40.0), (150.0, 40.0), 1.0, (120.0, 40.0)),  # the pan limit
        ((0.0, 10.0), (0.0, 1.0), 1.0, (0.0, 5.0)),  # the tilt's lower limit
        ((3.0, 40.0), (9.0, 40.0), 0.0, (3.0, 40.0)),
    ],
)
def test_track_step_by_hand(pointing, reading, dt, expected):
    assert track_step(pointing, reading, dt, ServoLimits()) == pytest.approx(expected)


@given(st.floats(-120.0, 120.0), st.floats(5.0, 80.0), st.floats(-180.0, 180.0), st.floats(1.0, 89.0),
       st.floats(0.0, 1.0))  # fmt: skip
def test_track_step_is_bounded_and_within_range_and_gets_nearer(pan, tilt, az, el, dt):
    lim = ServoLimits()
    p = track_step((pan, tilt), (az, el), dt, lim)
    assert -120.0 <= p[0] <= 120.0 and 5.0 <= p[1] <= 80.0
    assert (
        abs(p[0] - pan) <= lim.rate_deg_s * dt + 1e-9
        and abs(p[1] - tilt) <= lim.rate_deg_s * dt + 1e-9
    )
    target = lim.clamp((az, el))
    assert abs(p[1] - target[1]) <= abs(tilt - target[1]) + 1e-9


def test_track_step_refuses_a_bad_dt():
    with pytest.raises(ValueError, match=re.escape("dt_s must be a finite number >= 0, got nan")):
        track_step((0.0, 40.0), (0.0, 40.0), math.nan, ServoLimits())


# ----------------------------------------------------------------------- the servos


@pytest.mark.parametrize(
    ("pan", "tilt", "wire"),
    [
        (0.0, 40.0, b"A,0,4000\r"),
        (-120.0, 5.0, b"A,-12000,500\r"),
        (12.345, 79.999, b"A,1234,8000\r"),
    ],
)
def test_servo_commands_by_hand(pan, tilt, wire):
    assert encode_point(pan, tilt, ServoLimits()) == wire


@pytest.mark.parametrize(
    ("pan", "tilt", "message"),
    [
        (121.0, 40.0, "pan must be a finite angle in [-120, 120] degrees, got 121.0"),
        (0.0, 4.0, "tilt must be a finite angle in [5, 80] degrees, got 4.0"),
        (math.nan, 40.0, "pan must be a finite angle in [-120, 120] degrees, got nan"),
        (True, 40.0, "pan must be a finite angle in [-120, 120] degrees, got True"),
    ],
)
def test_a_bad_angle_is_named_and_never_sent(pan, tilt, message):
    with pytest.raises(ServoError, match=re.escape(message)):
        encode_point(pan, tilt, ServoLimits())


@pytest.fixture
def rig():
    return Rig.start(ARENA, CH6, np.random.default_rng(0))


def test_the_servos_point_the_emulated_camera_over_real_serial_bytes(rig):
    em = SerialEmulator(servo_handler(rig, ServoLimits()))
    try:
        servos = SerialServos(em.path, timeout_s=0.2)
        servos.point(-30.5, 62.25)
        assert rig.pointing == (-30.5, 62.25) and em.log == [b"A,-3050,6225"]
        em.garbage = True  # bytes that are no answer first: read past
        servos.point(10.0, 20.0)
        assert rig.pointing == (10.0, 20.0) and servos.events[0]["event"] == "skipped"
        servos.close()
    finally:
        em.close()


def test_silent_servos_are_retried_reconnected_then_an_error(rig):
    em = SerialEmulator(servo_handler(rig, ServoLimits()))
    try:
        servos = SerialServos(em.path, timeout_s=0.05, tries=2)
        em.silent = True
        with pytest.raises(
            ServoError,
            match=re.escape(
                f"the servos at '{em.path}' did not answer 'A,0,4000' (2 tries, 1 reconnect(s)): no answer within 0.05 s"
            ),
        ):
            servos.point(0.0, 40.0)
        assert [e["event"] for e in servos.events] == ["retry", "reconnect", "retry"]
        em.silent = False  # it answers again: the driver goes on on the reopened port
        servos.point(5.0, 40.0)
        assert rig.pointing == (5.0, 40.0)
        servos.close()
    finally:
        em.close()


def test_no_servo_port_is_an_error_naming_it():
    with pytest.raises(
        ServoError, match=re.escape("cannot open the servos' port '/nonexistent/tty'")
    ):
        SerialServos("/nonexistent/tty")


# ----------------------------------------------------------------------- readings of emulated frames


def test_readings_of_emulated_frames_agree_with_the_simulators_truth():
    """Over 400 frames with the insect wholly in view (any pointing of the servos, 80-900 mm
    away, any heading; noise σ 3 grey levels, blur σ 0.8 px), the reading is within
    BOUND_DEG of the true aim (eq. 6.1-6.2 inverted at the insect's centre) in azimuth and
    elevation on at least 99 % of them. BOUND_DEG is the simulator's own camera noise (σ 1°
    in azimuth): the hardware's reading of its frames adds less than the simulated
    camera's noise, so the learner sees no worse a camera than it was simulated with."""
    rng = np.random.default_rng(6)
    params = OnboardParams()
    good = 0
    n = 400
    for _ in range(n):
        pointing, insect = random_view(rng, OPTICS)
        frame = render_onboard(insect, (0.0, 0.0, 0.0), pointing, OPTICS, params, rng)
        blob = find_insect(frame, params)
        if not isinstance(blob, Blob) or blob.clipped:
            continue
        got = floor_reading(floor_centroid(blob.outline, pointing, OPTICS), OPTICS)
        truth = aim((0.0, 0.0, 0.0), insect[:2], r1=20.0, l=30.0, h1=60.0)
        d_az = abs((got[0] - truth[0] + 180.0) % 360.0 - 180.0)
        good += d_az <= BOUND_DEG and abs(got[1] - truth[1]) <= BOUND_DEG
    assert good >= 0.99 * n, good


def test_no_insect_in_view_is_no_reading_never_a_guess():
    rng = np.random.default_rng(1)
    params = OnboardParams()
    empty = render_onboard(None, (0.0, 0.0, 0.0), (0.0, 40.0), OPTICS, params, rng)
    assert find_insect(empty, params).reason == "no dark blob in the on-board frame"
    behind = render_onboard((-300.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 40.0), OPTICS, params, rng)
    assert find_insect(behind, params).reason == "no dark blob in the on-board frame"
    # half out of the frame's left edge: seen, but no reading (its centroid is not the insect's)
    b = pixel_floor((0.0, 119.5), (0.0, 40.0), OPTICS)
    half = render_onboard((*b, 90.0), (0.0, 0.0, 0.0), (0.0, 40.0), OPTICS, params, rng)
    blob = find_insect(half, params)
    assert isinstance(blob, Blob) and blob.clipped


class Still:
    """A camera showing one frame; servos that record where they were told to point."""

    def __init__(self, frame):
        self.frame, self.limits, self.points = frame, ServoLimits(), []

    def read(self):
        return self.frame

    def point(self, pan, tilt):
        self.points.append((pan, tilt))

    def close(self):
        return None


def test_the_servos_follow_the_insect_and_take_the_robots_turn_off_the_pan():
    rng = np.random.default_rng(3)
    b = insect_xy((0.0, 0.0), 0.0, 10.0, 50.0, r1=20.0, l=30.0, h1=60.0)  # the insect at (10°, 50°)
    frame = render_onboard((*b, 0.0), (0.0, 0.0, 0.0), (0.0, 50.0), OPTICS, OnboardParams(), rng)
    dev = Still(frame)
    onboard = Onboard(dev, dev, OPTICS, start=(0.0, 50.0))
    v = onboard.view(0.05)  # seen at about 10° off: the pan moves 120°/s · 0.05 s = 6° toward it
    assert v.reading == pytest.approx((10.0, 50.0), abs=0.5) and v.pointing == pytest.approx(
        (6.0, 50.0), abs=0.1
    )
    onboard.view(0.0, turned_deg=30.0)  # the robot turned 30° left: the pan first 30° right
    assert dev.points[2] == pytest.approx((-24.0, 50.0), abs=0.1)
    dev.frame = render_onboard(None, (0.0, 0.0, 0.0), (0.0, 50.0), OPTICS, OnboardParams(), rng)
    assert onboard.view(0.1).reading is None
    n = len(dev.points)
    onboard.view(0.1, turned_deg=30.0)  # not tracking: the camera turns with the robot (a search)
    assert len(dev.points) == n


# ----------------------------------------------------------------------- the shim, mode ch6


def _views(log):
    return [r for r in log if r["type"] == "view"]


def test_one_ch6_episode_over_real_pipes_is_plotted_as_a_run_on_a_track(tmp_path):
    log = tmp_path / "ch6.jsonl"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    r = subprocess.run(
        [sys.executable, "-m", "briq.cli", "hw", "run", "--camera", "sim", "--robot", "sim", "--pump", "sim",
         "--servo", "sim", "--arena", "track_ch6", "--iterations", "8", "--log", str(log), "--",
         sys.executable, "-m", "briq.cli", "step", "--mode", "ch6", "--seed", "2"],
        capture_output=True, text=True, timeout=120, env=env,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stdout.splitlines()
    assert re.fullmatch(r"episode 1: aborted \(budget\), 8 iterations, \d+ s", lines[0]), lines
    assert lines[-1] == "briq hw run: 1 episode(s) done, 8 action(s) (controller exit 0)"
    records = [json.loads(x) for x in log.read_text().splitlines()]
    head = records[0]
    assert head["servo"] == "sim" and head["trajectory"] == [list(p) for p in TRACK.points]
    obs = [x for x in records if x["type"] == "line" and x["in"].get("type") == "observation"]
    assert all("insect" not in x["in"] and "camera" in x["in"] for x in obs)
    assert all((x["in"]["camera"] is None) == (x["out"]["type"] == "search") for x in obs)
    kinds = [x["out"]["type"] for x in obs]
    assert kinds.count("actions") == 8 and "search" in kinds
    # a search reply is carried out: the servos to (0, elevation), the robot turning in place
    # toward the heading (counter-clockwise: the right wheel forward) before anything else;
    # a robot still moving when the search comes (backing off a near insect) gets there
    # within the acceleration limit's three commands (400 mm/s², 0.2 s a command)
    searched = 0
    for k, rec in enumerate(records):
        if rec["type"] != "line" or rec["out"].get("type") != "search":
            continue
        (cmd,) = rec["out"]["actions"]
        turn = (cmd["heading"] - rec["in"]["robots"][0]["heading"] + 180.0) % 360.0 - 180.0
        after = records[k + 1 :]
        view = next(x for x in after if x["type"] == "view")
        tracked = "camera" in view or "frame's edge" in view["lost"]  # then the servos follow it
        assert tracked or view["pointing"] == [0.0, cmd["camera"]["elevation"]], view
        before = [x for x in records[:k] if x["type"] == "command"]
        moving = bool(before) and (before[-1]["left"], before[-1]["right"]) != (0, 0)
        upto = after[: next((i for i, x in enumerate(after) if x["type"] == "line"), len(after))]
        commands = [x for x in upto if x["type"] == "command"]
        if abs(turn) > 10.0:
            spins = [i for i, c in enumerate(commands) if c["left"] == -c["right"] != 0]
            assert spins and spins[0] <= (2 if moving else 0), (moving, commands[:4])
            first = commands[spins[0]]
            assert (first["right"] > 0) == (turn > 0), (turn, first)
            searched += 1
    assert searched >= 3
    assert len([x for x in records if x["type"] == "spray"]) == 8
    # every reading against the rig's truth at that moment
    views = [v for v in _views(records) if "camera" in v]
    assert len(views) > 50
    close = 0
    for v in views:
        ins, (rob,) = v["truth"]["insect"], v["truth"]["robots"]
        truth = aim(tuple(rob), tuple(ins[:2]), r1=20.0, l=30.0, h1=60.0)
        d_az = abs((v["camera"]["azimuth"] - truth[0] + 180.0) % 360.0 - 180.0)
        close += d_az <= BOUND_DEG and abs(v["camera"]["elevation"] - truth[1]) <= BOUND_DEG
    assert close >= 0.99 * len(views), (close, len(views))
    # briq plot reads it as a run on a track (cli/plot_track.py)
    from briq.cli.files import first_record
    from briq.cli.plot_track import is_track_log, read_track_log

    assert is_track_log(first_record(str(log)))
    header, its = read_track_log(str(log))
    assert header["trajectory"] == head["trajectory"] and len(its) == 7  # the 8th's path unfinished
    assert all(it["robot"] is not None and len(it["path"]) >= 1 for it in its)


class After:
    """A controller whose n-th observation first runs ``then`` (a hostile case begins)."""

    def __init__(self, inner, n, then):
        self.inner, self.n, self.then, self.seen = inner, n, then, 0

    def ask(self, msg):
        if msg.get("type") == "observation":
            self.seen += 1
            if self.seen == self.n:
                self.then()
        return self.inner.ask(msg)

    def close(self):
        return 0


def _ch6_run(seed, brain_of, sp=None):
    sim = open_sim(ARENA, 1, seed, params=CH6, onboard=True, timeout_s=0.05)
    try:
        log = []
        sp = sp or ShimParams(drive_frame_s=1.0, wait_frame_s=2.0, iterations=30)
        code, why = run(sim.hw, brain_of(sim), sp, log.append)
        return code, why, log, sim
    finally:
        sim.close()


def test_a_servo_port_that_stops_answering_stops_the_robot_and_the_log_says_why():
    def silence(sim):
        def go():
            sim.servos.silent = True

        return After(InProcessController("ch6", 2), 3, go)

    code, why, log, sim = _ch6_run(2, silence)
    assert code == 1 and why.startswith(
        f"servos: the servos at '{sim.servos.path}' did not answer 'A,"
    )
    stops = [r["why"] for r in log if r["type"] == "stop"]
    assert stops == [why]
    assert sim.robots[0].log[-2:] == [b"D,0,0", b"S"]  # the robot stopped
    assert sim.rig.wheels[0] == (0.0, 0.0)


def test_an_insect_the_camera_never_sees_ends_the_episode_lost_after_a_search_cycle():
    def blind(sim):
        sim.onboard_camera.hidden = True
        return InProcessController("ch6", 4)

    sp = ShimParams(drive_frame_s=1.0, wait_frame_s=2.0, search_cycle=6)
    code, why, log, _ = _ch6_run(4, blind, sp)
    assert code == 0, why
    ends = [r for r in log if r["type"] == "episode"]
    assert [(e["result"], e["reason"]) for e in ends] == [("failure", "lost")]
    obs = [r for r in log if r["type"] == "line" and r["in"].get("type") == "observation"]
    assert len(obs) == 7 and all(o["in"]["camera"] is None for o in obs)
    assert all(v.get("lost") == "no dark blob in the on-board frame" for v in _views(log))


def test_a_ch6_episode_ends_at_its_time_limit_as_the_simulators_does():
    sp = ShimParams(drive_frame_s=1.0, wait_frame_s=2.0, max_episode_s=30.0)
    code, why, log, _ = _ch6_run(3, lambda sim: InProcessController("ch6", 3), sp)
    assert code == 0, why
    (ep,) = [r for r in log if r["type"] == "episode"]
    assert (ep["result"], ep["reason"], ep["ended_by"]) == ("failure", "time-out", "shim")
    assert 30.0 <= ep["lap_s"] < 30.0 + 25.0  # checked at the first observation after it
