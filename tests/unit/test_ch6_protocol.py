"""`briq step --mode ch6`'s messages and controller, through the one ``handle`` of every
mode: parsing, replies, errors that change nothing."""

import json
import re

import numpy as np
import pytest

from briq.agents.hierarchical import HierConfig, hier_from_dict, hier_to_dict, init_hier
from briq.chapters import controller_params
from briq.chapters.ch6 import Ch6ObservationMsg
from briq.geometry.camera import aim
from briq.protocol import BAD_MESSAGE, ControllerState, EpisodeEnd, Hello, ProtocolError, handle
from briq.protocol import parse as parse_message
from briq.sim.ch6 import load_track
from briq.tasks.ch6 import load_ch6_params

P = load_ch6_params()
TRACK = load_track("track_ch6")
CFG = HierConfig(P, TRACK.points, TRACK.closed)
PARAMS = controller_params("ch6", seed=7)


def parse_ch6_message(obj):
    return parse_message(PARAMS, obj)


def init_ch6_state():
    return ControllerState(PARAMS.chapter.init(PARAMS.config))


def handle_ch6(params, state, msg, rng):
    return handle(params, state, msg, rng)


ROBOT = {"id": "r1", "x": 780.0, "y": 735.0, "heading": 0.0}


def obs(t=0.0, camera=None, robot=ROBOT, **extra):
    return {"type": "observation", "t": t, "robots": [robot], "camera": camera, **extra}


def camera_on(xy, robot=ROBOT):
    az, el = aim((robot["x"], robot["y"], robot["heading"]), xy, r1=P.r1_mm, l=P.l_mm, h1=P.h1_mm)
    return {"azimuth": az, "elevation": el}


def test_parse_observations_seen_and_unseen():
    m = parse_ch6_message(obs(1.0, {"azimuth": 3.0, "elevation": 40.0, "contour": [[0, 0]] * 8}))
    assert isinstance(m, Ch6ObservationMsg) and m.robot_ids == ("r1",)
    assert m.observation.robot == (780.0, 735.0, 0.0)
    assert m.observation.sighting.contour == ((0.0, 0.0),) * 8
    m = parse_ch6_message({"type": "observation", "t": 1.0, "robots": [ROBOT]})
    assert m.observation.sighting is None
    assert isinstance(parse_ch6_message({"type": "hello", "id": 3}), Hello)
    assert parse_ch6_message({"type": "episode_end", "result": "aborted"}) == EpisodeEnd("aborted")


@pytest.mark.parametrize(
    ("message", "error"),
    [
        (
            obs(robot={"id": "r1", "x": 1.0, "y": 1.0}),
            "observation.robots[0].heading: missing (expected a number)",
        ),
        (obs(camera={"azimuth": 1.0}), "observation.camera.elevation: missing (expected a number)"),
        (
            obs(camera={"azimuth": 1.0, "elevation": 30.0, "contour": [[1, "x"]]}),
            'observation.camera.contour[0].y: expected a number, got "x"',
        ),
        (
            obs(insect={"x": 1, "y": 1, "heading": 0}),
            "observation.insect: mode ch6 sees the insect through the camera only",
        ),
        (
            {"type": "observation", "t": 0.0, "robots": []},
            "observation.robots: mode ch6 drives 1 robot",
        ),
        ({"type": "nope"}, 'unknown type "nope"'),
    ],
)
def test_parse_errors_name_the_field(message, error):
    with pytest.raises(ProtocolError, match=re.escape(error)):
        parse_ch6_message(message)


def test_handle_acts_searches_and_ends():
    rng = np.random.default_rng(7)
    st = init_ch6_state()
    st, r = handle_ch6(PARAMS, st, parse_ch6_message(obs(0.0, camera_on((980.0, 735.0)))), rng)
    assert r["type"] == "actions" and r["iteration"] == 1
    a = r["actions"][0]
    assert a["robot"] == "r1" and a["spray"] is True and a["insect"]["x"] == pytest.approx(980.0)
    assert 0 <= a["cell"] < 21 and 1 <= a["behavior_state"] <= 8
    st, r = handle_ch6(PARAMS, st, parse_ch6_message(obs(5.0)), rng)
    assert r == {
        "type": "search",
        "k": 0,
        "actions": [
            {
                "robot": "r1",
                "heading": 0.0,
                "camera": {"azimuth": 0.0, "elevation": 20.0},
                "spray": False,
            }
        ],
        "updates": 2,  # every reply carries the update count (#22)
    }
    st, r = handle_ch6(
        PARAMS, st, parse_ch6_message({"type": "episode_end", "result": "aborted", "id": 9}), rng
    )
    assert r == {
        "type": "episode_end",
        "result": "aborted",
        "reason": None,
        "episode": 0,
        "iterations": 1,
        "ended_by": "shim",
        "id": 9,
        "updates": 3,
    }
    assert st.learner.episodes == 1 and st.learner.hier.pending is None


@pytest.mark.parametrize(
    ("first", "second", "error"),
    [
        (obs(5.0), obs(4.0), "t went backwards: 4.0 after 5.0"),  # ch4's words (#22)
        (
            obs(0.0),
            obs(1.0, robot={**ROBOT, "id": "r2"}),
            'observation.robots: robot id "r2" was not there before (known: "r1")',
        ),
        (
            obs(0.0),
            obs(1.0, robot={**ROBOT, "x": 5000.0}),
            "robot position (5000.0, 735.0) is outside the platform",
        ),
        (
            obs(0.0),
            obs(1.0, {"azimuth": 0.0, "elevation": 95.0}),
            "observation.camera.elevation: must be in (0, 90), got 95.0",
        ),
        (
            obs(0.0),
            obs(1.0, {"azimuth": 0.0, "elevation": 30.0, "contour": [[0, 0]] * 3}),
            "observation: a contour needs at least 8 points, got 3",
        ),
    ],
)
def test_bad_observations_change_nothing(first, second, error):
    rng = np.random.default_rng(0)
    st, _ = handle_ch6(PARAMS, init_ch6_state(), parse_ch6_message(first), rng)
    before = rng.bit_generator.state
    with pytest.raises(BAD_MESSAGE, match=re.escape(error)):
        handle_ch6(PARAMS, st, parse_ch6_message(second), rng)
    assert rng.bit_generator.state == before


def test_hier_state_round_trips_and_checks_its_config():
    rng = np.random.default_rng(1)
    st = init_ch6_state()
    for t in range(5):
        st, _ = handle_ch6(
            PARAMS, st, parse_ch6_message(obs(float(t), camera_on((980.0, 735.0 + 10 * t)))), rng
        )
    d = json.loads(json.dumps(hier_to_dict(st.learner.hier, CFG)))
    back = hier_from_dict(d, CFG)
    assert hier_to_dict(back, CFG) == d
    assert np.array_equal(back.q_behavior, st.learner.hier.q_behavior)
    other = HierConfig(P, TRACK.points[:-1], True)
    with pytest.raises(ValueError, match=re.escape("trajectory differ from this configuration's")):
        hier_from_dict(d, other)
    d["tries"][0][0] = -1
    with pytest.raises(ValueError, match=re.escape("tries must be 5 lists of 21 counts >= 0")):
        hier_from_dict(d, CFG)
    assert hier_to_dict(init_hier(), CFG)["pending"] is None
