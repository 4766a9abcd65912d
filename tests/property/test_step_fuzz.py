"""Random bytes and random JSON into `briq step`: one reply per line, no traceback, state unchanged."""

import io
import json

from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from briq.cli import lines
from briq.cli.main import cli
from briq.testing import strategies as bst
from tests.streams import Trickle

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from(["type", "t", "insect", "robots", "x", "y", "id", "result"]),
            inner,
            max_size=5,
        )
    ),
    max_leaves=12,
)
line_strategy = st.one_of(
    st.binary(max_size=60).map(lambda b: b.replace(b"\n", b"")),
    json_values.map(lambda v: json.dumps(v).encode()),
    st.builds(
        lambda t, d: json.dumps({"type": t, **d}).encode(),
        st.sampled_from(["observation", "episode_end", "hello", "x"]),
        st.dictionaries(
            st.sampled_from(["t", "insect", "robots", "result", "id"]), json_values, max_size=4
        ),
    ),
)


extreme = st.one_of(
    st.floats(0.0, 1800.0),  # on the platform: some of these lines are valid
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([1e308, -1e308, 5e-324, -0.0, 2200.0, 1800.0, 0.0]),
    st.integers(-(10**20), 10**20),
)
pose = st.fixed_dictionaries({"x": extreme, "y": extreme, "heading": extreme})
robots = st.lists(
    st.fixed_dictionaries({"id": st.sampled_from([0, "r1"]), "x": extreme, "y": extreme}),
    min_size=1,
    max_size=1,
)
observations = st.builds(
    lambda t, insect, robots, spray: json.dumps(
        {"type": "observation", "t": t, "insect": insect, "robots": robots, **spray}
    ).encode(),
    extreme,
    pose,
    robots,
    st.one_of(
        st.just({}),
        st.builds(
            lambda t, i, r: {"spray_start": {"t": t, "insect": i, "robots": r}},
            extreme,
            pose,
            robots,
        ),
    ),
)
# ... and briq.testing's lines: every kind of bad one, and valid ones.
line_strategy = st.one_of(
    line_strategy, observations, bst.protocol_lines(valid=False), bst.protocol_lines()
)


@settings(max_examples=60, deadline=None)
@given(lines=st.lists(line_strategy, min_size=1, max_size=12))
def test_every_line_gets_exactly_one_json_reply_and_bad_lines_change_nothing(
    tmp_path_factory, lines
):
    state = tmp_path_factory.mktemp("fuzz") / "s.json"
    runner = CliRunner()
    runner.invoke(cli, ["step", "--seed", "1", "--state", str(state)], input=b"")
    before = state.read_bytes()
    data = b"".join(x + b"\n" for x in lines)
    r = runner.invoke(cli, ["step", "--state", str(state)], input=data, catch_exceptions=False)
    replies = [json.loads(x) for x in r.stdout_bytes.splitlines()]
    assert len(replies) == len(lines)
    assert "Traceback" not in r.stderr
    assert r.exit_code in (0, 65)
    kinds = {x["type"] for x in replies}
    assert kinds <= {"error", "hello", "actions", "episode_end"}
    changes_nothing = ("error", "hello")
    if all(x["type"] in changes_nothing or x.get("ended_by") == "none" for x in replies):
        assert state.read_bytes() == before
    assert (r.exit_code == 65) == ("error" in kinds)


def _readline_lines(stream, limit):
    """The oracle: the line reader briq had before batching, on ``readline(limit + 1)``."""
    while True:
        raw = stream.readline(limit + 1)
        if not raw:
            return
        if len(raw) > limit and not raw.endswith(b"\n"):
            rest = raw
            while rest and not rest.endswith(b"\n"):
                rest = stream.readline(limit + 1)
            yield raw
            continue
        if raw.endswith(b"\n"):
            raw = raw[:-1]
            if raw.endswith(b"\r"):
                raw = raw[:-1]
        yield raw


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.sampled_from([b"a", b"\n", b"\r", b"\r\n", b"xyz", b"\n\n"]), max_size=60).map(
        b"".join
    ),
    st.integers(1, 12),
    st.lists(st.integers(1, 40), min_size=1, max_size=5),
)
def test_batched_reading_yields_the_lines_readline_does(data, limit, sizes):
    """Lines, over-long lines (cut to limit + 1 bytes) and a last unterminated line alike,
    whatever sizes the reads come in."""
    want = list(_readline_lines(io.BytesIO(data), limit))
    batches = list(lines.iter_line_batches(Trickle(data, sizes), limit, chunk=64))
    assert [line for b in batches for line in b] == want
    assert all(batches)  # no empty batch
    assert list(lines.iter_raw_lines(Trickle(data, sizes), limit)) == want
