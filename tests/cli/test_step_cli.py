"""`briq step` through CliRunner: exact stdout, stderr and exit codes."""

import io
import json
import math
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

import briq
from briq.cli import step as step_mod
from briq.cli.main import cli
from tests.streams import Trickle

START = {"x": 1695.8333333333333, "y": 1406.25, "heading": 180.0}


def obs(t=0.0, insect=None, robots=None, **extra):
    d = {
        "type": "observation",
        "t": t,
        "insect": insect or START,
        "robots": robots or [{"id": "r1", "x": 2000.0, "y": 1600.0}],
    }
    d.update(extra)
    return json.dumps(d)


def run(*args, input=""):
    return CliRunner().invoke(
        cli, ["step", "--seed", "3", *args], input=input, catch_exceptions=False
    )


BAD_LINES = [
    ("nope", "not JSON: Expecting value: line 1 column 1 (char 0)"),
    ("[" * 100_000, "not JSON that briq reads: nested deeper than 100 levels"),
    (
        '{"type": ' + "[" * 100_000 + "}",
        "not JSON that briq reads: nested deeper than 100 levels",
    ),
    ("[1, 2]", "expected a JSON object, got list"),
    ('{"t": 1}', 'missing "type" (expected observation, episode_end or hello)'),
    ('{"type": "dance"}', 'unknown type "dance" (expected observation, episode_end or hello)'),
    (
        json.dumps({"type": "observation", "insect": START, "robots": []}),
        "observation.t: missing (expected a number)",
    ),
    (obs(t="soon"), 'observation.t: expected a number, got "soon"'),
    ('{"type": "observation", "t": NaN}', "NaN is not allowed (expected a finite number)"),
    (
        '{"type": "observation", "t": Infinity}',
        "Infinity is not allowed (expected a finite number)",
    ),
    (obs(insect={"x": 1.0, "y": 2.0}), "observation.insect.heading: missing (expected a number)"),
    (
        obs(insect={"x": 5000.0, "y": 2.0, "heading": 0.0}),
        "insect position (5000.0, 2.0) is outside the platform [0, 2200.0] x [0, 1800.0] mm",
    ),
    (
        obs(robots=[{"id": "r1", "x": 1.0, "y": 1.0}, {"id": "r2", "x": 2.0, "y": 2.0}]),
        "observation.robots: this mode drives 1 robot(s), got 2",
    ),
    (
        obs(robots=[{"x": 1.0, "y": 1.0}]),
        "observation.robots[0].id: missing (expected a string or a number)",
    ),
    (
        '{"type": "episode_end", "result": "meh"}',
        'episode_end.result: expected success, failure or aborted, got "meh"',
    ),
    ("\xff\xfe", "not JSON"),
]


@pytest.mark.parametrize(("line", "message"), BAD_LINES)
def test_each_kind_of_bad_line_gets_an_error_reply_and_briq_goes_on(line, message):
    r = run(input=f"{line}\n{obs()}\n")
    assert r.exit_code == 65
    out = r.stdout.splitlines()
    assert len(out) == 2
    err = json.loads(out[0])
    assert err["type"] == "error" and err["line"] == 1
    assert err["error"].startswith(message)
    assert r.stderr == f"briq step: line 1: {err['error']}\n"
    assert (
        json.loads(out[1])["type"] == "actions"
    )  # the next line is served as if the bad one never came


def test_over_long_line_is_an_error_and_skipped():
    long = '{"type": "hello", "pad": "' + "x" * (1 << 20) + '"}'
    r = run(input=f"{long}\n{json.dumps({'type': 'hello'})}\n")
    assert r.exit_code == 65
    out = r.stdout.splitlines()
    assert json.loads(out[0]) == {
        "type": "error",
        "line": 1,
        "error": "line is longer than 1048576 bytes",
        "updates": 0,
    }
    assert json.loads(out[1])["type"] == "hello"


def test_unknown_robot_id_and_time_going_backwards():
    lines = [obs(t=10.0), obs(t=20.0, robots=[{"id": "r9", "x": 1.0, "y": 1.0}]), obs(t=5.0)]
    r = run(input="\n".join(lines) + "\n")
    out = [json.loads(x) for x in r.stdout.splitlines()]
    assert out[1]["error"] == 'observation.robots: robot id "r9" was not there before (known: "r1")'
    assert out[2]["error"] == "t went backwards: 5.0 after 10.0"
    assert r.exit_code == 65


def test_on_error_stop_ends_at_the_first_bad_line():
    r = run("--on-error", "stop", input=f"{obs()}\nnope\n{obs(t=1.0)}\n")
    assert r.exit_code == 65
    assert len(r.stdout.splitlines()) == 2


def test_hello_and_ids_are_echoed():
    r = run(input=json.dumps({"type": "hello", "id": 42}) + "\n" + obs(id="a") + "\n")
    assert r.exit_code == 0
    hello, actions = (json.loads(x) for x in r.stdout.splitlines())
    assert hello == {
        "type": "hello",
        "briq": "0.1.0",
        "protocol": 1,
        "mode": "ch4",
        "episodes": 0,
        "seed": 3,
        "arena": {
            "name": "maze_ch4",
            "size_mm": [2200.0, 1800.0],
            "insect_start": [1730.0, 1370.0, 180.0],
            "robot_start": [1450.0, 1650.0, 180.0],
        },
        "id": 42,
        "updates": 0,
    }
    assert actions["id"] == "a" and actions["actions"][0]["robot"] == "r1"
    assert actions["updates"] == 1


def test_episode_end_from_the_shim_and_when_nothing_is_in_progress():
    end = json.dumps({"type": "episode_end", "result": "aborted", "reason": "lost insect"})
    r = run(input=f"{end}\n{obs()}\n{end}\n")
    a, _, c = (json.loads(x) for x in r.stdout.splitlines())
    assert a["ended_by"] == "none" and a["note"] == "no episode in progress: nothing changed"
    assert c == {
        "type": "episode_end",
        "result": "aborted",
        "reason": "lost insect",
        "episode": 0,
        "iterations": 1,
        "ended_by": "shim",
        "updates": 2,
    }
    assert a["updates"] == 0  # nothing changed


def test_explain_adds_the_firing_table():
    spray = {"t": 4.0, "insect": START, "robots": [{"id": "r1", "x": 1650.0, "y": 1406.25}]}
    moved = {"x": 1665.8333333333333, "y": 1406.25, "heading": 180.0}
    r = run("--explain", input=f"{obs()}\n{obs(t=10.0, insect=moved, spray_start=spray)}\n")
    second = json.loads(r.stdout.splitlines()[1])["actions"][0]
    gx, gy = briq.subgoal(1, briq.load_arena("maze_ch4"))
    dd = math.hypot(START["x"] - gx, START["y"] - gy) - math.hypot(moved["x"] - gx, moved["y"] - gy)
    assert second["dd"] == pytest.approx(dd, abs=1e-9) and second["de"] == pytest.approx(30.0)
    assert second["explain"]["output"] == second["reward"]
    assert second["explain"]["fired"]


def test_state_file_round_trip_continues_the_same_run(tmp_path):
    world = (
        (Path(__file__).parents[1] / "golden" / "transcripts" / "ch4.in.jsonl")
        .read_text()
        .splitlines()
    )
    cfg = str(Path(__file__).parents[1] / "golden" / "transcripts" / "config.toml")
    whole = (
        CliRunner()
        .invoke(cli, ["step", "--seed", "7", "--config", cfg], input="\n".join(world) + "\n")
        .stdout
    )
    state = tmp_path / "s.json"
    first = (
        CliRunner()
        .invoke(
            cli,
            ["step", "--seed", "7", "--config", cfg, "--state", str(state)],
            input="\n".join(world[:6]) + "\n",
        )
        .stdout
    )
    second = (
        CliRunner()
        .invoke(
            cli, ["step", "--config", cfg, "--state", str(state)], input="\n".join(world[6:]) + "\n"
        )
        .stdout
    )

    # With --state every reply also says what the file holds: here always all of it.
    def without_saved(out):
        replies = [json.loads(x) for x in out.splitlines()]
        assert all(r.pop("saved_updates") == r["updates"] for r in replies)
        return replies

    assert without_saved(first) + without_saved(second) == [
        json.loads(x) for x in whole.splitlines()
    ]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "is corrupt (not JSON"),
        (
            json.dumps({"schema": "briq.step-state/0"}),
            "has schema 'briq.step-state/0', this briq reads 'briq.step-state/1'",
        ),
    ],
)
def test_unusable_state_files_are_refused_and_left_untouched(tmp_path, content, message):
    state = tmp_path / "s.json"
    state.write_text(content)
    r = run("--state", str(state), input=obs() + "\n")
    assert r.exit_code == 2
    assert message in r.stderr and "Traceback" not in r.stderr
    assert r.stdout == ""
    assert state.read_text() == content


def test_state_of_another_mode_or_arena_is_refused(tmp_path):
    state = tmp_path / "s.json"
    run("--state", str(state), input=obs() + "\n")
    before = state.read_bytes()
    r = run("--state", str(state), "--mode", "ch4-simple", input=obs() + "\n")
    assert r.exit_code == 2
    assert f"state file {state} was written by mode 'ch4', not 'ch4-simple'" in r.stderr
    assert state.read_bytes() == before


def test_bad_lines_leave_the_state_unchanged(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    run("--state", str(a), input=f"{obs()}\n{obs(t=10.0)}\n")
    run(
        "--state",
        str(b),
        input=f"{obs()}\nnope\n{obs(insect={'x': -1.0, 'y': 0.0, 'heading': 0.0})}\n{obs(t=10.0)}\n",
    )
    assert json.loads(a.read_text()) == json.loads(b.read_text())


def test_bad_config_and_options_exit_2(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("max_iterations = 0\nspeed = 3\n")
    r = run("--config", str(cfg), input="")
    assert r.exit_code == 2
    assert re.search(r"unknown config key 'speed'", r.stderr)
    assert "max_iterations must be a positive integer or None, got 0" in r.stderr
    r = run("--arena", "nowhere", input="")
    assert r.exit_code == 2 and "not a shipped arena" in r.stderr


def test_log_file_gets_every_line_and_reply(tmp_path):
    log = tmp_path / "log.jsonl"
    run("--log", str(log), input=f"{obs()}\nnope\n")
    entries = [json.loads(x) for x in log.read_text().splitlines()]
    assert [e["line"] for e in entries] == [1, 2]
    assert entries[0]["in"]["type"] == "observation" and entries[0]["out"]["type"] == "actions"
    assert entries[1]["in"] == "nope" and entries[1]["out"]["type"] == "error"


class _Sink:
    """A stdout that forgets what it is given (so only briq's own memory is measured)."""

    def write(self, b):
        return len(b)

    def flush(self):
        pass


def test_memory_stays_flat_over_a_long_stream():
    import io
    import sys
    import tracemalloc

    from briq.cli import step as st

    def lines(n):
        out = []
        for k in range(n):
            out.append(
                obs(
                    t=10.0 * k,
                    insect={"x": START["x"] - (k % 40) * 2.0, "y": START["y"], "heading": 180.0},
                )
            )
            if k % 40 == 39:
                out.append(json.dumps({"type": "episode_end", "result": "aborted"}))
        return ("\n".join(out) + "\n").encode()

    def peak(n):
        data = io.BytesIO(lines(n))
        tracemalloc.start()
        st.run(
            mode="ch4",
            arena="maze_ch4",
            rulebase="reward_ch4",
            config_file=None,
            seed=1,
            state=None,
            save_every=1,
            log=None,
            explain=False,
            on_error="continue",
            stdin=data,
            stdout=_Sink(),
            stderr=sys.stderr,
        )
        _, top = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        return top

    small, large = peak(1_000), peak(8_000)
    assert large < small + 256 * 1024, (
        small,
        large,
    )  # eight times the lines, no growth beyond noise


class _CountingOut(io.BytesIO):
    writes = 0

    def write(self, b):
        self.writes += 1
        return super().write(b)


def _step_run(stdin):
    out, err = _CountingOut(), io.StringIO()
    code = step_mod.run(
        mode="ch4", arena="maze_ch4", rulebase="reward_ch4", config_file=None, seed=3,
        state=None, save_every=1, log=None, explain=False, on_error="continue",
        stdin=stdin, stdout=out, stderr=err,
    )  # fmt: skip
    return code, out.getvalue(), err.getvalue(), out.writes


def test_replies_are_the_same_bytes_however_the_input_arrives():
    """Lines read together are answered with one write (at most FLUSH_LINES replies each);
    a trickle of small reads gets the same bytes, in more writes."""
    lines = [
        obs(t=10.0 * k, insect={"x": 1695.0 - 3.0 * k, "y": 1406.25, "heading": 180.0})
        for k in range(120)
    ]
    lines[40] = "nope"  # an error in mid-batch: earlier replies go out before its stderr line
    data = ("\n".join(lines) + "\n").encode()
    code, out, err, writes = _step_run(io.BytesIO(data))
    t_code, t_out, t_err, t_writes = _step_run(Trickle(data, [1, 17, 300]))
    assert (code, out, err) == (t_code, t_out, t_err)
    assert code == 65 and out.count(b"\n") == 120
    assert json.loads(out.splitlines()[40]) == {
        "type": "error",
        "line": 41,
        "error": "not JSON: Expecting value: line 1 column 1 (char 0)",
        "updates": 40,
    }
    assert writes <= 120 // step_mod.FLUSH_LINES + 2 < t_writes
