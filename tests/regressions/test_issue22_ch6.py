"""One test per user-facing bug of mode ch6 that issue #22's hostile probe found (main 7d38153)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from click.testing import CliRunner

from briq.cli.main import cli
from briq.geometry.contour import heading_from_contour

TRANSCRIPTS = Path(__file__).resolve().parents[1] / "golden" / "transcripts"
SEEN = json.loads((TRANSCRIPTS / "ch6.in.jsonl").read_text().splitlines()[18])  # o18: a contour
ROBOT = SEEN["robots"][0]
CONTOUR = SEEN["camera"]["contour"]


def line(obj) -> str:
    return json.dumps(obj) + "\n"


def seen(t=0.0, robot=ROBOT, **camera) -> str:
    """An observation of the golden transcript's first sighting, its camera fields replaced."""
    return line({"type": "observation", "t": t, "robots": [robot], "camera": {**SEEN["camera"], **camera}})


def unseen(t=0.0, robot=ROBOT) -> str:
    return line({"type": "observation", "t": t, "robots": [robot], "camera": None})


def step(*args, input=""):
    return CliRunner().invoke(cli, ["step", "--mode", "ch6", *args], input=input)


def replies(r) -> list[dict]:
    return [json.loads(x) for x in r.stdout.splitlines()]


# ----------------------------------------------------------------------------- 1. legal numbers


def test_1_a_contour_in_units_of_2e200_answers_as_the_same_shape_in_mm():
    big = [[math.ldexp(x, 657), math.ldexp(y, 657)] for x, y in CONTOUR]  # about 2e200
    assert 1e200 < max(abs(c) for p in big for c in p) < 1e201
    mm, huge = step("--seed", "1", input=seen()), step("--seed", "1", input=seen(contour=big))
    assert (mm.exit_code, huge.exit_code) == (0, 0)
    assert huge.stdout == mm.stdout  # a power of two is exact: the very bytes


def test_1_b_a_contour_scaled_by_1e160_gives_the_same_heading():
    scaled = [[x * 1e160, y * 1e160] for x, y in CONTOUR]
    r = step("--seed", "1", input=seen(contour=scaled))
    assert r.exit_code == 0, r.output
    got = replies(r)[0]["actions"][0]["insect"]["heading"]
    assert got == pytest.approx(heading_from_contour(CONTOUR), abs=1e-9)
    tiny = [[x * 1e-300, y * 1e-300] for x, y in CONTOUR]  # any unit: down as well as up
    assert heading_from_contour(tiny) == pytest.approx(heading_from_contour(CONTOUR), abs=1e-9)


def test_1_c_a_contour_offset_to_minus_1e308_is_degenerate_as_sent_an_error_reply():
    offset = [[x, y - 1e308] for x, y in CONTOUR]  # every y is -1e308 in floating point
    r = step("--seed", "1", input=seen(contour=offset))
    assert r.exit_code == 65
    assert replies(r) == [
        {"type": "error", "line": 1, "updates": 0,
         "error": "observation: degenerate contour: its points lie on one line or one point"},
    ]  # fmt: skip


def test_1_d_heading_and_azimuth_of_1e308_are_directions_like_any_other():
    turns = math.fmod(1e308, 360.0)
    robot = {**ROBOT, "x": 780.0, "y": 735.0}
    huge = step("--seed", "1", input=seen(robot={**robot, "heading": 1e308}, azimuth=1e308,
                                          elevation=45.0, contour=None))  # fmt: skip
    same = step("--seed", "1", input=seen(robot={**robot, "heading": turns}, azimuth=turns,
                                          elevation=45.0, contour=None))  # fmt: skip
    assert (huge.exit_code, same.exit_code) == (0, 0)
    assert huge.stdout == same.stdout and replies(huge)[0]["type"] == "actions"
    lost = step("--seed", "1", input=unseen(robot={**robot, "heading": 1e308}) * 2)
    headings = [x["actions"][0]["heading"] for x in replies(lost)]
    assert headings == [turns, (turns + 45.0) % 360.0]  # the search turns from 1e308 too


# ----------------------------------------------------------------------------- 5. off the track

HELLO = line({"type": "hello"})
END = line({"type": "episode_end", "result": "aborted"})


def test_5_a_camera_reading_whose_floor_point_is_off_the_track_is_refused():
    r = step("--seed", "1", input=seen(azimuth=1, elevation=89.99999999999999, contour=None) + HELLO)
    error = (
        "observation.camera (azimuth 1.0, elevation 89.99999999999999): insect position "
        "(3.623573434675269e+17, -1.918541385302596e+16) is outside the platform "
        "[0, 1960.0] x [0, 1470.0] mm"
    )
    out = replies(r)
    assert r.exit_code == 65
    assert out[0] == {"type": "error", "line": 1, "error": error, "updates": 0}
    assert (out[1]["type"], out[1]["iterations"]) == ("hello", 0)  # nothing changed
    assert r.stderr == f"briq step: line 1: {error}\n"


# ----------------------------------------------------------------------------- 6. the small ones


def test_6_a_a_repeated_episode_end_changes_nothing_as_in_ch4():
    r = step("--seed", "1", input=unseen() + END + END + END + HELLO)
    out = replies(r)
    assert r.exit_code == 0
    assert [x["ended_by"] for x in out[1:4]] == ["shim", "none", "none"]
    assert out[2] == {
        "type": "episode_end", "result": None, "reason": None, "episode": 1, "iterations": 0,
        "ended_by": "none", "note": "no episode in progress: nothing changed",
    }  # fmt: skip
    assert out[4]["episodes"] == 1
    fresh = replies(step("--seed", "1", input=END))[0]  # nothing observed yet: no episode either
    assert (fresh["ended_by"], fresh["episode"]) == ("none", 0)


def test_6_c_t_may_start_again_in_a_new_episode_but_not_go_back_within_one():
    r = step("--seed", "1", input=unseen(5.0) + END + unseen(1.0) + unseen(0.5))
    out = replies(r)
    assert r.exit_code == 65
    assert [x["type"] for x in out] == ["search", "episode_end", "search", "error"]
    assert out[3]["error"] == "t went backwards: 0.5 after 1.0"  # ch4's words
