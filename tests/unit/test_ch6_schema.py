"""The golden ch6 transcript's lines meet the protocol schema's ch6 entries (#14).

jsonschema is not a dependency; this checks the subset of JSON Schema the ch6
entries use (type, required, properties, items, const, enum, oneOf, not-required,
min/max, minItems/maxItems) and fails on anything else.
"""

import json
from importlib import resources
from pathlib import Path

import pytest

SCHEMA = json.loads(
    resources.files("briq.data").joinpath("protocol.schema.json").read_text("utf-8")
)
DEFS = SCHEMA["$defs"]
TRANSCRIPTS = Path(__file__).resolve().parents[1] / "golden" / "transcripts"
TYPES = {"object": dict, "array": list, "string": str, "boolean": bool, "null": type(None)}
KNOWN = {
    "type",
    "required",
    "properties",
    "items",
    "const",
    "enum",
    "oneOf",
    "not",
    "minimum",
    "maximum",
    "exclusiveMinimum",
    "exclusiveMaximum",
    "minItems",
    "maxItems",
    "description",
    "$ref",
}


def problems(v, s, where="$"):
    unknown = set(s) - KNOWN
    assert not unknown, f"the checker does not know {unknown}"
    if "$ref" in s:
        return problems(v, DEFS[s["$ref"].rsplit("/", 1)[1]], where)
    if "oneOf" in s:
        ok = [alt for alt in s["oneOf"] if not problems(v, alt, where)]
        return [] if len(ok) == 1 else [f"{where}: matches {len(ok)} of oneOf"]
    out = []
    if "enum" in s and v not in s["enum"]:
        out.append(f"{where}: {v!r} is not one of {s['enum']}")
    if "const" in s and v != s["const"]:
        out.append(f"{where}: {v!r} is not {s['const']!r}")
    if "type" in s:
        types = s["type"] if isinstance(s["type"], list) else [s["type"]]

        def fits(t):
            if t in ("number", "integer"):
                return (
                    isinstance(v, int | float)
                    and not isinstance(v, bool)
                    and (t == "number" or isinstance(v, int))
                )
            return isinstance(v, TYPES[t])

        if not any(fits(t) for t in types):
            return [f"{where}: {v!r} is not {types}"]
    for key, test in (
        ("minimum", lambda a, b: a >= b),
        ("maximum", lambda a, b: a <= b),
        ("exclusiveMinimum", lambda a, b: a > b),
        ("exclusiveMaximum", lambda a, b: a < b),
    ):
        if key in s and not test(v, s[key]):
            out.append(f"{where}: {v!r} fails {key} {s[key]}")
    if isinstance(v, dict):
        out += [f"{where}.{k}: missing" for k in s.get("required", []) if k not in v]
        if "not" in s and all(k in v for k in s["not"]["required"]):
            out.append(f"{where}: has {s['not']['required']}")
        for k, sub in s.get("properties", {}).items():
            if k in v:
                out += problems(v[k], sub, f"{where}.{k}")
    if isinstance(v, list):
        if len(v) < s.get("minItems", 0) or len(v) > s.get("maxItems", len(v)):
            out.append(f"{where}: {len(v)} items")
        out += [
            p for i, x in enumerate(v) for p in problems(x, s.get("items", {}), f"{where}[{i}]")
        ]
    return out


def lines(name):
    return [json.loads(x) for x in (TRANSCRIPTS / name).read_text().splitlines()]


def test_every_ch6_input_line_is_one_of_the_protocol_messages():
    for m in lines("ch6.in.jsonl"):
        assert problems(m, {"oneOf": SCHEMA["oneOf"]}) == []


@pytest.mark.parametrize("kind", ["actions", "search", "hello"])
def test_ch6_replies_meet_their_entries(kind):
    replies = [r for r in lines("ch6.out.jsonl") if r["type"] == kind]
    assert replies
    for r in replies:
        assert problems(r, DEFS[f"ch6_{kind}_reply"]) == []


def test_the_checker_can_fail():
    r = next(r for r in lines("ch6.out.jsonl") if r["type"] == "actions")
    r["actions"][0]["cell"] = 21
    del r["iteration"]
    assert problems(r, DEFS["ch6_actions_reply"]) == [
        "$.iteration: missing",
        "$.actions[0].cell: 21 fails maximum 20",
    ]
    ch4_obs = {
        "type": "observation",
        "t": 0,
        "insect": {"x": 1, "y": 1, "heading": 0},
        "robots": [{"id": 1, "x": 1, "y": 1}],
    }
    assert problems(ch4_obs, DEFS["ch6_observation"]) == [
        "$: has ['insect']",
        "$.robots[0].heading: missing",
    ]
