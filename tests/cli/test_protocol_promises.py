"""Every promise of docs/protocol.md, checked once for every registered mode (#22): the
thesis' five and the toy chapter of tests/plugins, by one parametrized suite.

Each mode's lines are its golden transcript's (tests/golden/transcripts) or, for the
toy, its own; the promises are the protocol's, not a mode's: one reply per line in
order, the ``id`` echoed, ``hello``, the update count, the no-op ``episode_end``, bad
lines that change nothing (exit 65), a robot id that was not there before, and a state
file that resumes the same stream, and every reply as strict as the mode's own reader
(the chapter's ``check_reply``, what ``briq sim`` reads replies with)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from briq.cli import chapters
from briq.cli.main import cli
from briq.testing._schema import reply_problem

TRANSCRIPTS = Path(__file__).resolve().parents[1] / "golden" / "transcripts"
THESIS_MODES = ("ch4", "ch4-simple", "ch5", "ch5-noshare", "ch6")
MODES = (*THESIS_MODES, "toy")


@pytest.fixture(autouse=True)
def plugins(toy_plugin):
    """The toy chapter installed (tests/conftest.py)."""


def observations(mode: str, n: int = 3) -> list[dict]:
    """The mode's first ``n`` observations, ids removed (each test gives its own)."""
    if mode == "toy":
        return [{"type": "observation", "t": float(k), "robots": [{"id": "r1"}], "lamp": k % 2}
                for k in range(n)]  # fmt: skip
    lines = [json.loads(x) for x in (TRANSCRIPTS / f"{mode}.in.jsonl").read_text().splitlines()]
    obs = [x for x in lines if x["type"] == "observation"][:n]
    for o in obs:
        o.pop("id", None)
    return obs


def step(mode: str, objs: list, *args: str):
    text = "".join((x if isinstance(x, str) else json.dumps(x)) + "\n" for x in objs)
    r = CliRunner().invoke(cli, ["step", "--mode", mode, "--seed", "5", *args], input=text)
    return r, [json.loads(x) for x in r.stdout.splitlines()]


def params_of(mode: str):
    return chapters.configure(mode)


@pytest.mark.parametrize("mode", MODES)
def test_one_reply_per_line_in_order_each_echoing_its_id_and_strict(mode):
    obs = observations(mode)
    sent = [{"type": "hello", "id": "h"}, *({**o, "id": k} for k, o in enumerate(obs)),
            {"type": "episode_end", "result": "aborted", "id": "end"}]  # fmt: skip
    r, replies = step(mode, sent)
    assert r.exit_code == 0, r.stderr
    assert [x.get("id") for x in replies] == ["h", 0, 1, 2, "end"]
    p = params_of(mode)
    for reply in replies:  # every reply as strict as briq sim reads it
        assert p.chapter.check_reply(p.config, reply) is reply
        if mode in THESIS_MODES:  # and as the shipped JSON Schema says (the toy has its own)
            assert reply_problem(reply) is None, reply


@pytest.mark.parametrize("mode", MODES)
def test_hello_names_the_mode_the_protocol_the_seed_and_changes_nothing(mode):
    r, replies = step(mode, [{"type": "hello"}, {"type": "hello"}])
    assert r.exit_code == 0
    for h in replies:
        assert (h["type"], h["mode"], h["protocol"], h["seed"], h["updates"]) == (
            "hello", mode, 1, 5, 0,
        )  # fmt: skip
        assert isinstance(h["briq"], str) and h["episodes"] == 0


@pytest.mark.parametrize("mode", MODES)
def test_updates_count_what_changed_the_learner_and_nothing_else(mode):
    obs = observations(mode)
    sent = [{"type": "hello"}, obs[0], "not json", obs[1],
            {"type": "episode_end", "result": "aborted"}, {"type": "episode_end", "result": "aborted"}]  # fmt: skip
    r, replies = step(mode, sent)
    assert r.exit_code == 65  # one bad line
    assert [x["updates"] for x in replies] == [0, 1, 1, 2, 3, 3]
    bad, noop = replies[2], replies[5]
    assert (bad["type"], bad["line"]) == ("error", 3)
    assert (noop["type"], noop["ended_by"], noop["iterations"]) == ("episode_end", "none", 0)
    assert noop["note"] == "no episode in progress: nothing changed"


@pytest.mark.parametrize("mode", MODES)
def test_a_bad_line_changes_nothing_and_the_stream_goes_on(mode):
    obs = observations(mode, 2)
    with_bad = [
        obs[0],
        {"type": "observation"},
        {"type": "nope"},
        '{"type": "hello", "type": 1}',
        obs[1],
    ]
    r, replies = step(mode, with_bad)
    assert r.exit_code == 65
    assert [x["type"] for x in replies[1:4]] == ["error"] * 3
    assert [x["line"] for x in replies[1:4]] == [2, 3, 4]
    _, good = step(mode, obs)
    assert [replies[0], replies[4]] == good  # the same answers as without the bad lines
    assert r.stderr.count("briq step: line ") == 3


@pytest.mark.parametrize("mode", MODES)
def test_a_robot_that_was_not_there_before_is_refused(mode):
    obs = observations(mode, 2)
    other = json.loads(json.dumps(obs[1]))
    for where in (other, other.get("spray_start") or {"robots": [{}]}):
        where["robots"][0]["id"] = "intruder"
    r, replies = step(mode, [obs[0], other])
    assert r.exit_code == 65 and replies[1]["type"] == "error"
    assert 'robot id "intruder" was not there before' in replies[1]["error"]


@pytest.mark.parametrize("mode", MODES)
def test_a_state_file_resumes_the_same_stream_and_says_what_it_holds(mode, tmp_path):
    obs = observations(mode, 3)
    _, whole = step(mode, obs)
    state = tmp_path / "s.json"
    r1, first = step(mode, obs[:1], "--state", str(state))
    r2, rest = step(mode, [{"type": "hello"}, *obs[1:]], "--state", str(state))
    assert (r1.exit_code, r2.exit_code) == (0, 0), r1.stderr + r2.stderr
    hello, rest = rest[0], rest[1:]
    assert hello["saved_updates"] == hello["updates"] == 1  # the recovery recipe's step 3
    assert all(x["saved_updates"] == x["updates"] for x in [*first, *rest])
    strip = [{k: v for k, v in x.items() if k != "saved_updates"} for x in [*first, *rest]]
    assert strip == whole  # the same replies as one uninterrupted process
