"""The shipped JSON Schema and :func:`briq.protocol.parse_reply` agree on replies (#11)."""

from __future__ import annotations

import copy
import json
from importlib import resources
from pathlib import Path

import pytest

from briq.protocol import ProtocolError, parse_reply

jsonschema = pytest.importorskip(
    "jsonschema", reason="jsonschema (the test extra) checks the schema; not installed"
)

SCHEMA = json.loads(resources.files("briq.data").joinpath("protocol.schema.json").read_text())
TRANSCRIPTS = Path(__file__).parents[1] / "golden" / "transcripts"


def _schema_ok(reply) -> bool:
    schema = {k: v for k, v in SCHEMA.items() if k != "oneOf"}
    return jsonschema.Draft202012Validator({**schema, "$ref": "#/$defs/reply"}).is_valid(reply)


def _parser_ok(reply) -> bool:
    try:
        parse_reply(reply, n_actions=24 if "field" in reply else 8)
    except ProtocolError:
        return False
    return True


GOOD = [
    json.loads(line)
    for mode in ("ch4", "ch4-simple")
    for line in (TRANSCRIPTS / f"{mode}.out.jsonl").read_text().splitlines()
] + [
    {"type": "error", "line": 3, "error": "t went backwards", "updates": 4, "saved_updates": 4},
    {"type": "error", "line": 0, "error": "internal error: KeyError"},
]
ACTIONS = next(r for r in GOOD if r["type"] == "actions")
END = next(r for r in GOOD if r["type"] == "episode_end")
HELLO = next(r for r in GOOD if r["type"] == "hello")
TEAM = [
    json.loads(line)
    for mode in ("ch5", "ch5-noshare")
    for line in (TRANSCRIPTS / f"{mode}.out.jsonl").read_text().splitlines()
]
GOOD += TEAM
TEAM_ACTIONS = next(r for r in TEAM if r["type"] == "actions")
TEAM_END = next(r for r in TEAM if r["type"] == "episode_end")


def _with(reply, path, value):
    out = copy.deepcopy(reply)
    node = out
    for key in path[:-1]:
        node = node[key]
    if value is _DROP:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


_DROP = object()
BAD = [
    _with(ACTIONS, ("actions", 0, "action"), 99),
    _with(ACTIONS, ("actions", 0, "action"), 2.5),
    _with(ACTIONS, ("actions", 0, "state"), 64),
    _with(ACTIONS, ("actions", 0, "target", "x"), 1e308),
    _with(ACTIONS, ("actions", 0, "target", "x"), "a"),
    _with(ACTIONS, ("actions", 0, "target"), _DROP),
    _with(ACTIONS, ("actions", 0, "spray"), 1),
    _with(ACTIONS, ("actions", 0, "reward"), "0.5"),
    _with(ACTIONS, ("actions",), []),
    _with(ACTIONS, ("episode",), -1),
    _with(ACTIONS, ("updates",), 2**60),
    _with(ACTIONS, ("updates",), 1.5),
    _with(END, ("ended_by",), "nobody"),
    _with(END, ("result",), "won"),
    _with(END, ("iterations",), _DROP),
    _with(HELLO, ("protocol",), 2),
    _with(HELLO, ("seed",), 2**64),
    _with(HELLO, ("arena",), "maze_ch4"),
    _with(TEAM_ACTIONS, ("actions", 1, "action"), 24),
    _with(TEAM_ACTIONS, ("field",), -1),
    _with(TEAM_ACTIONS, ("order",), "r1"),
    _with(TEAM_END, ("sharing", "shared"), "yes"),
    _with(TEAM_END, ("sharing", "scores", 0, 0), -0.5),
    _with(TEAM_END, ("robots", 0, "reward"), "0.1"),
    _with(TEAM_END, ("robots", 0, "robot"), _DROP),
    {"type": "error", "line": "5", "error": "x"},
    {"type": "error", "line": 5},
    {"type": "nonsense"},
]


@pytest.mark.parametrize("reply", GOOD, ids=lambda r: r["type"])
def test_both_accept_every_reply_briq_writes(reply):
    assert _schema_ok(reply) and _parser_ok(reply)


@pytest.mark.parametrize("reply", BAD, ids=lambda r: r.get("type", "?"))
def test_both_refuse_each_bad_reply(reply):
    assert not _schema_ok(reply)
    assert not _parser_ok(reply)


def test_parse_reply_keeps_a_target_within_one_platform_size_of_the_platform():
    size = (2200.0, 1800.0)
    for x, ok in ((-2200.0, True), (4400.0, True), (-2200.1, False), (4400.1, False)):
        reply = _with(ACTIONS, ("actions", 0, "target", "x"), x)
        if ok:
            assert parse_reply(reply, size_mm=size) is reply
        else:
            with pytest.raises(ProtocolError, match=r"actions\[0\]\.target: .* off the"):
                parse_reply(reply, size_mm=size)
