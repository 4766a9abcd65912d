"""`briq step` bugs that were fixed, one test each (issue #10)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from briq.cli import session as session_mod
from briq.cli.main import cli
from tests.streams import replaced

GOOD = {
    "type": "observation",
    "t": 0.0,
    "insect": {"x": 1695.8333333333333, "y": 1406.25, "heading": 180.0},
    "robots": [{"id": 0, "x": 2000.0, "y": 1600.0, "heading": 0.0}],
}
LATER = {
    **copy.deepcopy(GOOD),
    "t": 10.0,
    "spray_start": {
        "t": 5.0,
        "insect": {"x": 1695.8333333333333, "y": 1406.25, "heading": 180.0},
        "robots": [{"id": 0, "x": 1700.0, "y": 1400.0}],
    },
}
FIELDS = [
    ("t",),
    ("insect", "x"),
    ("insect", "y"),
    ("insect", "heading"),
    ("robots", 0, "x"),
    ("robots", 0, "y"),
    ("robots", 0, "heading"),
    ("robots", 0, "id"),
    ("spray_start", "t"),
    ("spray_start", "insect", "x"),
    ("spray_start", "insect", "y"),
    ("spray_start", "insect", "heading"),
    ("spray_start", "robots", 0, "x"),
    ("spray_start", "robots", 0, "y"),
    ("id",),
]


def _lines(*msgs):
    return "".join(json.dumps(m) + "\n" for m in msgs)


def _run(data):
    return CliRunner().invoke(cli, ["step", "--seed", "1"], input=data, catch_exceptions=False)


@pytest.mark.parametrize("value", [1e308, -1e308])
@pytest.mark.parametrize("path", FIELDS, ids=lambda p: ".".join(map(str, p)))
def test_extreme_finite_numbers_in_an_observation_get_a_reply(path, value):
    """1e308 in insect.x once ended briq step with an OverflowError from math.fsum (exit 1),
    and the reply to the good line read in the same batch was never written."""
    r = _run(_lines(GOOD, replaced(LATER, path, value), {"type": "hello"}))
    replies = [json.loads(x) for x in r.stdout.splitlines()]
    assert len(replies) == 3, r.stderr
    assert replies[0]["type"] == "actions" and replies[2]["type"] == "hello"
    assert r.exit_code in (0, 65) and "internal error" not in r.stderr
    if replies[1]["type"] == "error":
        assert r.exit_code == 65 and replies[1]["line"] == 2


@pytest.mark.parametrize("value", [1e308, -1e308])
@pytest.mark.parametrize(
    "msg", [{"type": "hello", "id": 0}, {"type": "episode_end", "result": "aborted", "id": 0}]
)
def test_extreme_finite_ids_of_hello_and_episode_end_are_echoed(msg, value):
    r = _run(_lines(GOOD, {**msg, "id": value}))
    replies = [json.loads(x) for x in r.stdout.splitlines()]
    assert r.exit_code == 0 and replies[1]["id"] == value


def test_an_internal_error_on_line_2_still_writes_line_1s_reply(monkeypatch):
    real = session_mod.handle
    calls = []

    def flaky(*args):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("boom")
        return real(*args)

    monkeypatch.setattr(session_mod, "handle", flaky)
    r = _run(_lines(GOOD, LATER, {"type": "hello"}))
    replies = [json.loads(x) for x in r.stdout.splitlines()]
    assert r.exit_code == 1
    assert [x["type"] for x in replies] == ["actions", "error"]
    assert replies[1] == {"type": "error", "line": 2, "error": "internal error: RuntimeError"}
    # the planted bug lives in this file, outside briq: the line says so (#22)
    here = Path(__file__).resolve()
    assert f"briq step: line 2: internal error in {here}, line " in r.stderr
    assert "(not briq's code): RuntimeError: boom" in r.stderr


@pytest.mark.parametrize(
    "line",
    [
        '{"type":"hello","extra":1e400}',
        '{"type":"observation","t":1.0,"insect":{"x":1.0,"y":1.0,"heading":0.0},'
        '"robots":[{"id":0,"x":1.0,"y":1.0,"heading":-1e400}]}',
        '{"type":"hello","id":' + "9" * 400 + "}",
    ],
)
def test_a_number_no_float_holds_is_a_bad_line_also_with_log(tmp_path, line):
    """1e400 was read as inf: with --log, writing the log line died on it (exit 1, the reply
    of the earlier line lost); without --log an infinite robot heading was accepted."""
    log = tmp_path / "run.jsonl"
    data = json.dumps(GOOD) + "\n" + line + "\n" + '{"type":"hello"}\n'
    r = CliRunner().invoke(
        cli, ["step", "--seed", "1", "--log", str(log)], input=data, catch_exceptions=False
    )
    replies = [json.loads(x) for x in r.stdout.splitlines()]
    assert [x["type"] for x in replies] == ["actions", "error", "hello"], r.stderr
    assert "is out of range (expected a finite number)" in replies[1]["error"]
    assert r.exit_code == 65 and len(log.read_text().splitlines()) == 3


def test_closed_stdin_is_a_usage_error_not_an_internal_one():
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "briq.cli", "step", "--seed", "1"],
        stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60,
        preexec_fn=lambda: __import__("os").close(0),
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == "briq step: stdin is closed: nothing to read or to answer"


def test_explain_in_simple_mode_carries_no_fuzzy_table():
    """The fuzzy firing table was attached to Algorithm 3's rewards, which it did not produce."""
    data = _lines(GOOD, LATER)
    r = CliRunner().invoke(
        cli, ["step", "--seed", "1", "--mode", "ch4-simple", "--explain"], input=data
    )
    second = json.loads(r.stdout.splitlines()[1])
    assert second["actions"][0]["reward"] is not None
    assert "explain" not in second["actions"][0]
    fuzzy = CliRunner().invoke(cli, ["step", "--seed", "1", "--explain"], input=data)
    entry = json.loads(fuzzy.stdout.splitlines()[1])["actions"][0]
    assert entry["explain"]["output"] == entry["reward"]
