"""One test per user-facing bug of mode ch6 that issue #22's hostile probe found (main 7d38153)."""

from __future__ import annotations

import json
import math
import os
import re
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
    return line(
        {"type": "observation", "t": t, "robots": [robot], "camera": {**SEEN["camera"], **camera}}
    )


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
    r = step(
        "--seed", "1", input=seen(azimuth=1, elevation=89.99999999999999, contour=None) + HELLO
    )
    error = (
        "observation.camera (azimuth 1.0, elevation 89.99999999999999): insect position "
        "(3.573104397643585e+17, 6.3246929608922264e+16) is outside the platform "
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
        "ended_by": "none", "note": "no episode in progress: nothing changed", "updates": 2,
    }  # fmt: skip
    assert (out[4]["episodes"], out[4]["updates"]) == (1, 2)
    fresh = replies(step("--seed", "1", input=END))[0]  # nothing observed yet: no episode either
    assert (fresh["ended_by"], fresh["episode"]) == ("none", 0)


def test_6_c_t_may_start_again_in_a_new_episode_but_not_go_back_within_one():
    r = step("--seed", "1", input=unseen(5.0) + END + unseen(1.0) + unseen(0.5))
    out = replies(r)
    assert r.exit_code == 65
    assert [x["type"] for x in out] == ["search", "episode_end", "search", "error"]
    assert out[3]["error"] == "t went backwards: 0.5 after 1.0"  # ch4's words


# ----------------------------------------------------------------------------- 2, 3. one state-file rule


def saved_state(tmp_path, edit=None, input=None, name="brain.json"):
    """A ch6 state of seed 1 after one search (or ``input``), edited by ``edit(d)``; its path."""
    state = tmp_path / name
    assert step("--seed", "1", "--state", str(state), input=input or unseen()).exit_code == 0
    d = json.loads(state.read_text())
    if edit is not None:
        edit(d)
    state.write_text(json.dumps(d))
    return state


def refused(state, *args):
    """Resume ``state``: exit 2, the file untouched; the stderr line."""
    before = state.read_bytes()
    r = step("--state", str(state), *args, input=HELLO)
    assert (r.exit_code, r.stdout) == (2, "")
    assert state.read_bytes() == before
    return r.stderr


@pytest.mark.parametrize(
    ("key", "value", "shown"),
    [("state", -1, "state.state must be an integer in [0, 2^128), got -1"),
     ("has_uint32", 2**53, "has_uint32 must be 0 or 1, got 9007199254740992"),
     ("has_uint32", 2, "has_uint32 must be 0 or 1, got 2")],
)  # fmt: skip
def test_2_an_edited_rng_is_refused_with_exit_2_as_in_ch4(tmp_path, key, value, shown):
    def edit(d):
        if key == "state":
            d["rng"]["state"]["state"] = value
        else:
            d["rng"][key] = value

    state = saved_state(tmp_path, edit)
    assert refused(state) == (
        f"briq step: state file {state}: rng: not a PCG64 state ({shown}); it was left untouched\n"
    )
    ch4 = tmp_path / "ch4.json"  # the same edit, the same words: one rule
    assert CliRunner().invoke(cli, ["step", "--state", str(ch4)], input="").exit_code == 0
    d = json.loads(ch4.read_text())
    edit(d)
    ch4.write_text(json.dumps(d))
    r = CliRunner().invoke(cli, ["step", "--state", str(ch4)], input="")
    assert (r.exit_code, r.stderr) == (2, refused(state).replace(str(state), str(ch4)))


def test_3_a_seed_other_than_the_saved_one_is_refused_unless_force_config(tmp_path):
    state = saved_state(tmp_path)
    assert refused(state, "--seed", "5") == (
        f"briq step: state file {state} contradicts the options (seed: the state has 1, --seed "
        "gives 5); drop the options, or give --force-config to resume under them; it was left "
        "untouched\n"
    )
    r = step("--state", str(state), "--seed", "5", "--force-config", input=unseen())
    assert r.exit_code == 0
    saved = json.loads(state.read_text())
    assert saved["seed"] == 5  # the option won and is saved
    new = tmp_path / "new.json"  # a new seed restarts the random stream: as a fresh seed-5 run
    assert step("--seed", "5", "--state", str(new), input=unseen()).exit_code == 0
    assert saved["rng"] == json.loads(new.read_text())["rng"]


@pytest.mark.parametrize(
    ("where", "value", "error"),
    [
        ("seed", "abc", 'seed must be a non-negative integer or null, got "abc"'),
        ("seed", -7, "seed must be a non-negative integer or null, got -7"),
        ("episodes", -5, "episodes must be a non-negative integer, got -5"),
        ("episodes", True, "episodes must be a non-negative integer, got true"),
        ("t", "x", 't must be null or a finite number, got "x"'),
        ("updates", -1, "updates must be a non-negative integer, got -1"),
        ("learner.iterations", 10**300, "learner: iterations must be a non-negative integer, got 1000"),
        ("learner.tries", [[2**60] * 21] * 5, "learner: tries must be 5 lists of 21 counts >= 0"),
        ("robot_ids", [{"a": 1}], 'robot_ids must be null or 1 distinct ids (strings, or numbers '
                                  'within ±2^53) for mode ch6, got [{"a":1}]'),
        ("robot_ids", ["r1", "r2"], "robot_ids must be null or 1 distinct ids"),
    ],
)  # fmt: skip
def test_3_b_a_state_that_does_not_hold_what_ch6_writes_is_refused(tmp_path, where, value, error):
    def edit(d):
        *up, key = where.split(".")
        for k in up:
            d = d[k]
        d[key] = value

    state = saved_state(tmp_path, edit)
    msg = refused(state)
    assert msg.startswith(f"briq step: state file {state}: {error}"), msg
    assert msg.endswith("; it was left untouched\n")


def test_3_c_a_seed_beyond_2_53_is_reported_as_a_string_as_in_ch4(tmp_path):
    state = saved_state(tmp_path, lambda d: d.update(seed=2**60))
    r = step("--state", str(state), input=HELLO)
    assert (r.exit_code, replies(r)[0]["seed"]) == (0, str(2**60))


@pytest.mark.parametrize("value", ["3", 1.9, True])
def test_3_d_a_pending_action_of_no_integers_is_refused_not_coerced(tmp_path, value):
    robot = {**ROBOT, "x": 780.0, "y": 735.0}
    state = saved_state(tmp_path, input=seen(robot=robot, elevation=45.0, contour=None))
    d = json.loads(state.read_text())
    assert d["learner"]["pending"] is not None
    d["learner"]["pending"]["state"] = value
    state.write_text(json.dumps(d))
    assert "learner: pending must be null or a valid pending action, got " in refused(state)


# ----------------------------------------------------------------------------- 4. update counts


def test_4_replies_and_hello_carry_the_update_count_and_it_survives_a_restart(tmp_path):
    state = tmp_path / "brain.json"
    r = step("--seed", "1", "--state", str(state), input=HELLO + unseen(1.0) * 3)
    assert [(x["updates"], x["saved_updates"]) for x in replies(r)] == [(0, 0), (1, 1), (2, 2),
                                                                         (3, 3)]  # fmt: skip
    assert json.loads(state.read_text())["updates"] == 3
    r = step("--state", str(state), input=HELLO + "not json\n")
    hello, error = replies(r)
    assert (hello["updates"], hello["saved_updates"]) == (3, 3)
    assert (error["updates"], error["saved_updates"]) == (3, 3)  # it said 0
    without = replies(step("--seed", "1", input=HELLO + unseen()))  # no --state: no saved_updates
    assert [(x["updates"], "saved_updates" in x) for x in without] == [(0, False), (1, False)]


STATES = Path(__file__).resolve().parents[1] / "golden" / "states"


def test_4_a_ch6_state_saved_before_the_count_loads_with_the_count_it_would_have(tmp_path):
    """tests/golden/states/ch6-v0.1.0.state.json: saved by briq at 7d38153 (no `updates`,
    `robot_id` for `robot_ids`, the last `t` kept across the episode's end) after the
    transcript's first 19 observations and an `episode_end`: 20 updates."""
    old = STATES / "ch6-v0.1.0.state.json"
    assert "updates" not in json.loads(old.read_text())
    state = tmp_path / "brain.json"
    state.write_bytes(old.read_bytes())
    rest = (TRANSCRIPTS / "ch6.in.jsonl").read_text().splitlines(keepends=True)[20:]
    r = step("--state", str(state), input=HELLO + unseen(1.0) + "".join(rest))
    out = replies(r)
    assert r.exit_code == 0, r.output
    assert (out[0]["updates"], out[0]["saved_updates"], out[0]["episodes"]) == (20, 20, 1)
    assert out[1]["type"] == "search" and out[1]["updates"] == 21  # t = 1.0 begins the episode
    saved = json.loads(state.read_text())
    assert saved["robot_ids"] == ["r1"] and "robot_id" not in saved
    assert saved["updates"] == 21 + len(rest)


def test_3_e_a_robot_id_of_an_older_ch6_state_is_checked_by_the_same_rule(tmp_path):
    def legacy(d):  # as briq 0.1.0 wrote it: robot_id, no updates
        del d["robot_ids"], d["updates"]
        d["robot_id"] = {"a": 1}

    state = saved_state(tmp_path, legacy)
    assert "robot_ids must be null or 1 distinct ids" in refused(state)  # it loaded, then refused


@pytest.mark.parametrize(
    ("toml", "error"),
    [
        ("[camera]\nr1_mm = 1e308\n", "camera: r1_mm 1e+308, l_mm 30.0, h1_mm 60.0 see the floor "
         "1e+308 mm ahead at elevation_start_deg 20.0, beyond the trajectory's extent (1352.95 mm): "
         "the camera would never see the insect on it"),
        ("[camera]\nl_mm = 1e308\n", "camera: r1_mm 20.0, l_mm 1e+308, h1_mm 60.0 see the floor "
         "1.06418e+308 mm ahead"),
        ("[camera]\nh1_mm = 1e308\n", "camera: r1_mm 20.0, l_mm 30.0, h1_mm 1e+308 see the floor "
         "3.6397e+307 mm ahead"),
        ("[goal]\nm_mm = 1e308\nregoal_mm = 1e308\n", "m_mm must be below half the trajectory's "
         "extent (676.475 mm: a goal circle as large could hold the whole trajectory), got 1e+308"),
    ],
)  # fmt: skip
def test_6_b_a_config_no_sighting_could_pass_exits_2_at_start_naming_the_field(
    tmp_path, toml, error
):
    cfg = tmp_path / "ch6.toml"
    cfg.write_text(toml)
    r = step("--config", str(cfg), input=seen())
    assert (r.exit_code, r.stdout) == (2, "")
    assert r.stderr.startswith(f"briq step: config {cfg}: {error}"), r.stderr


def test_6_d_state_show_reads_a_ch6_state_through_its_chapter(tmp_path):
    """`briq state show` refused every ch6 state ("unknown mode"); its chapter reports it now."""
    state = tmp_path / "s.json"
    r = step("--seed", "3", "--state", str(state), input=seen() + unseen(5.0))
    assert r.exit_code == 0, r.stderr
    shown = CliRunner().invoke(cli, ["state", "show", str(state), "--json"])
    assert shown.exit_code == 0, shown.stderr
    s = json.loads(shown.stdout)
    assert (s["mode"], s["seed"], s["updates"], s["track"]) == ("ch6", 3, 2, "track_ch6")
    assert (s["iterations"], s["searches"], s["episodes"], s["episode_in_progress"]) == (
        1,
        1,
        0,
        True,
    )
    assert (
        sum(s["tries"]) == 0 and len(s["value_sums"]) == 8
    )  # the first action's outcome is unseen
    text = CliRunner().invoke(cli, ["state", "show", str(state)])
    assert text.exit_code == 0 and "mode ch6, track track_ch6 (29 points), seed 3" in text.stdout
    assert "1 iterations, 1 search commands, 2 updates" in text.stdout


def test_6_e_options_ch6_does_not_take_are_refused_not_dropped():
    """A --rulebase given to mode ch6 was silently dropped; its chapter refuses it now."""
    r = step("--rulebase", "reward_ch4", input="")
    assert r.exit_code == 2 and "--rulebase: mode ch6 has no rule base" in r.stderr
    r = step("--arena", "maze_ch4", input="")
    assert r.exit_code == 2 and "maze_ch4: not a shipped track (track_ch6)" in r.stderr


def test_6_f_an_unknown_mode_is_refused_naming_every_mode_served():
    r = CliRunner().invoke(cli, ["step", "--mode", "ch7"], input="")
    assert r.exit_code == 2
    assert "--mode: expected one of ch4, ch4-simple, ch5, ch5-noshare, ch6, got 'ch7'" in r.stderr


def test_6_g_a_saved_table_no_learner_could_write_is_refused_not_a_crash(tmp_path):
    """The probe: Q-values of 1e308 loaded, then their sums overflowed (internal error)."""
    state = tmp_path / "s.json"
    assert step("--seed", "3", "--state", str(state), input=seen()).exit_code == 0
    d = json.loads(state.read_text())
    d["learner"]["q_behavior"] = [[1e308] * 5] * 8
    state.write_text(json.dumps(d))
    r = step("--state", str(state), "--explain", input=seen(1.0))
    assert (
        r.exit_code == 2
        and "q_behavior must be a 8 x 5 table of finite numbers within ±1e+06" in r.stderr
    )
    shown = CliRunner().invoke(cli, ["state", "show", str(state)])
    assert shown.exit_code == 2 and "q_behavior must be" in shown.stderr


def test_6_h_state_show_checks_the_envelope_as_briq_step_does(tmp_path):
    state = tmp_path / "s.json"
    assert step("--seed", "3", "--state", str(state), input=seen()).exit_code == 0
    d = json.loads(state.read_text())
    d["updates"] = -1
    state.write_text(json.dumps(d))
    shown = CliRunner().invoke(cli, ["state", "show", str(state)])
    assert shown.exit_code == 2 and "updates must be a non-negative integer, got -1" in shown.stderr


def test_6_i_a_search_reply_briq_sim_could_not_carry_out_is_refused():
    from briq.chapters.ch6 import check_ch6_reply

    reply = {"type": "search", "k": 0, "actions": [{"robot": "r", "heading": 10.0, "spray": False,
             "camera": {"azimuth": 0.0, "elevation": 20.0}}]}  # fmt: skip
    assert check_ch6_reply(reply, (1960.0, 1470.0)) is reply
    for camera, error in (({"azimuth": 45.0, "elevation": 20.0}, "camera.azimuth: expected 0"),
                          ({"azimuth": 0.0, "elevation": 95.0}, "camera.elevation: expected a number in (0, 90)")):  # fmt: skip
        bad = {**reply, "actions": [{**reply["actions"][0], "camera": camera}]}
        with pytest.raises(ValueError, match=re.escape(error)):
            check_ch6_reply(bad, (1960.0, 1470.0))
    with pytest.raises(ValueError, match=re.escape("search.updates: expected an integer")):
        check_ch6_reply({**reply, "updates": -1}, (1960.0, 1470.0))


def test_6_j_state_show_refuses_a_fifo_at_once(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    shown = CliRunner().invoke(cli, ["state", "show", str(fifo)])
    assert shown.exit_code == 2 and "is not a regular file" in shown.stderr
