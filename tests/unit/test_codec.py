"""briq.codec: strict JSON in and out, every refusal pinned to its message."""

import math
import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from briq.codec import MAX_DEPTH, TOO_DEEP, JsonError, dumps, loads

DEEPER = "not JSON that briq reads: nested deeper than 100 levels"


def nested(depth):
    """[[...[]...]] with ``depth`` lists."""
    value = []
    for _ in range(depth - 1):
        value = [value]
    return value


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("0", 0),
        ("-0.0", -0.0),
        ("1e308", 1e308),
        (" [1, 2.5, null, true, false] ", [1, 2.5, None, True, False]),
        ('{"a": {"b": [{}]}}', {"a": {"b": [{}]}}),
        ('"\\u00e9\\n"', "é\n"),
        ('{"a": 1, "A": 2}', {"a": 1, "A": 2}),  # keys are case-sensitive: not duplicates
        ('[{"k": 1}, {"k": 2}]', [{"k": 1}, {"k": 2}]),  # the same key in two objects
        ('"[[[[' + "[" * 200 + '"', "[[[[" + "[" * 200),  # brackets inside a string
        ("[" * MAX_DEPTH + "]" * MAX_DEPTH, nested(MAX_DEPTH)),
        ("[" + ",".join(["[]"] * 300) + "]", [[]] * 300),  # many brackets, shallow
        (b'{"x": "\xc3\xa9"}', {"x": "é"}),
        (bytearray(b"[1]"), [1]),
    ],
)
def test_loads_accepts_strict_json(text, expected):
    assert loads(text) == expected


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("NaN", "NaN is not allowed (expected a finite number)"),
        ('{"t": Infinity}', "Infinity is not allowed (expected a finite number)"),
        ("[1, -Infinity]", "-Infinity is not allowed (expected a finite number)"),
        ('{"k": 1, "k": 2}', 'duplicate key "k"'),
        ('{"a": {"b": 1, "b": 1}}', 'duplicate key "b"'),
        ('[0, {"x": [{"é": 1, "é": 2}]}]', 'duplicate key "\\u00e9"'),
        ("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1), DEEPER),
        ('{"a":' * (MAX_DEPTH + 1) + "1" + "}" * (MAX_DEPTH + 1), DEEPER),
        ("[" * 100_000, DEEPER),
        ('{"type": ' + "[" * 100_000 + "}", DEEPER),
        ("", "not JSON: Expecting value: line 1 column 1 (char 0)"),
        ("nope", "not JSON: Expecting value: line 1 column 1 (char 0)"),
        ("[1,]", "not JSON: Expecting value: line 1 column 4 (char 3)"),
        ('{"a": 1} x', "not JSON: Extra data: line 1 column 10 (char 9)"),
        ('"open', "not JSON: Unterminated string starting at: line 1 column 1 (char 0)"),
        ("{'a': 1}", "not JSON: Expecting property name enclosed in double quotes"),
        (b"\xff\xfe", "not UTF-8: 'utf-8' codec can't decode byte 0xff in position 0"),
        (b'["\xe9"]', "not UTF-8: 'utf-8' codec can't decode byte 0xe9 in position 2"),
    ],
)
def test_loads_refuses_with_a_message(text, message):
    with pytest.raises(JsonError, match=re.escape(message)):
        loads(text)


def test_json_error_is_a_value_error():
    assert issubclass(JsonError, ValueError)


def test_recursion_limit_is_a_json_error_not_a_crash(monkeypatch):
    # Within MAX_DEPTH, but called where the stack is already nearly exhausted: the
    # decoder's RecursionError must come out as TOO_DEEP. A decoder that gives up that
    # way stands in for the deep stack (how deep the real one is depends on the Python).
    class GivesUp:
        def decode(self, text):
            raise RecursionError("maximum recursion depth exceeded")

    monkeypatch.setattr("briq.codec._DECODER", GivesUp())
    with pytest.raises(JsonError, match=re.escape(TOO_DEEP)):
        loads("[[1]]")
    assert TOO_DEEP == "not JSON that briq reads: nested deeper than Python's recursion limit"


@pytest.mark.parametrize(
    ("obj", "expected"),
    [
        ({"a": [1, 2.5, "é"]}, '{"a":[1,2.5,"\\u00e9"]}'),
        ({"b": None, "a": True}, '{"b":null,"a":true}'),  # insertion order, not sorted
        ((1, (2,)), "[1,[2]]"),
        ("line\nbreak", '"line\\nbreak"'),
        (-0.0, "-0.0"),
        (0.1, "0.1"),
        ({1: 2}, '{"1":2}'),
    ],
)
def test_dumps_writes_one_compact_ascii_line(obj, expected):
    assert dumps(obj) == expected


@pytest.mark.parametrize(
    ("obj", "message"),
    [
        (math.nan, "NaN at $ is not allowed (expected a finite number)"),
        ([1.0, math.inf], "Infinity at $[1] is not allowed (expected a finite number)"),
        (
            {"a": [0, {"b c": -math.inf}]},
            '-Infinity at $["a"][1]["b c"] is not allowed (expected a finite number)',
        ),
        ({"é": math.nan}, 'NaN at $["\\u00e9"] is not allowed'),
    ],
)
def test_dumps_refuses_non_finite_numbers_and_names_them(obj, message):
    with pytest.raises(JsonError, match=re.escape(message)):
        dumps(obj)


def test_dumps_refuses_a_container_inside_itself():
    loop: list = [1.0]
    loop.append(loop)
    with pytest.raises(
        JsonError, match=re.escape("cannot write as JSON: Circular reference detected")
    ):
        dumps(loop)


def test_dumps_leaves_a_type_json_has_no_form_for_as_a_type_error():
    with pytest.raises(TypeError, match=re.escape("Object of type set is not JSON serializable")):
        dumps({"s": {1}})


def test_round_trip_of_nested_data():
    data = {"q": [[0.0, -1.5e-300, 1e300]], "meta": {"name": "maze_ch4", "ok": True, "none": None}}
    assert loads(dumps(data)) == data
    assert loads(dumps(data).encode("ascii")) == data


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(), inner, max_size=5),
    max_leaves=30,
)


@given(json_values)
def test_loads_inverts_dumps(value):
    text = dumps(value)
    assert loads(text) == value
    # One line of ASCII: a lock-step protocol can frame it by its newline.
    assert text.isascii()
    assert "\n" not in text


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1e400", "number 1e400 is out of range (expected a finite number)"),
        ('{"x": -1e400}', "number -1e400 is out of range (expected a finite number)"),
        (
            "1" + "0" * 400,
            "number " + "1" + "0" * 39 + "... is out of range (expected a finite number)",
        ),
        ("9" * 5000, "number " + "9" * 40 + "... is out of range (expected a finite number)"),
    ],
)
def test_numbers_no_float_holds_are_refused(text, message):
    """Python reads 1e400 as inf and a 400-digit integer as an int no float holds."""
    with pytest.raises(JsonError, match=re.escape(message)):
        loads(text)


def test_the_extreme_floats_themselves_are_read():
    assert loads("[1.7976931348623157e308, -1e308, 5e-324, 1e-400]") == [
        1.7976931348623157e308, -1e308, 5e-324, 0.0,
    ]  # fmt: skip
    assert loads("9" * 308) == int("9" * 308)
