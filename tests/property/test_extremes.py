"""Issue #11's suite: a valid message or file with ONE value replaced by an extreme, at
every position, for every entry point. Never a traceback, never exit 1; a refused
line leaves the state file byte-identical; the Python API raises only its own errors.

The strategies live here (not in tests/strategies.py): a valid document, the paths of
its values, and the extremes (±1e308, 10**400, 5e-324, huge strings, deep nesting,
wrong types); non-UTF-8 bytes are put into the encoded text at any offset.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

import briq
from briq import sim
from briq.cli.main import cli
from briq.fuzzy.rulebase import rulebase_to_dict
from tests.streams import replaced

START = {"x": 1695.8333333333333, "y": 1406.25, "heading": 180.0}


def _deep(n: int) -> list:
    v: list = []
    for _ in range(n):
        v = [v]
    return v


EXTREMES = st.sampled_from(
    [1e308, -1e308, 10**400, -(10**400), 5e-324, -5e-324, 0, -1, 2**63, 1.5, True, None, "",
     "x" * 100_000, "é" * 1000, [], {}, _deep(150), {"a": _deep(150)}]
)  # fmt: skip


def paths(doc, prefix=()):
    """Every position of ``doc``: each key or index, nested ones included."""
    out = []
    if isinstance(doc, dict):
        items = doc.items()
    elif isinstance(doc, list):
        items = enumerate(doc)
    else:
        return out
    for k, v in items:
        out.append((*prefix, k))
        out.extend(paths(v, (*prefix, k)))
    return out


@st.composite
def mutated(draw, doc):
    """``doc`` with the value at one of its positions replaced by an extreme."""
    path = draw(st.sampled_from(paths(doc)))
    return replaced(doc, path, draw(EXTREMES))


@st.composite
def not_utf8(draw, text: str) -> bytes:
    """``text`` encoded, with a byte that is never UTF-8 put in at any offset."""
    data = text.encode()
    i = draw(st.integers(0, len(data)))
    return data[:i] + draw(st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80"])) + data[i:]


def no_crash(r, codes) -> None:
    """The CLI ended with one of ``codes``, by its own exit (never an exception)."""
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exception
    assert r.exit_code in codes, (r.exit_code, r.output)
    assert "Traceback" not in r.output and "internal error" not in r.output


def obs(t: float, x: float = START["x"]) -> dict:
    return {
        "type": "observation",
        "t": t,
        "id": f"o{t:g}",
        "insect": {**START, "x": x},
        "robots": [{"id": "r1", "x": 2000.0, "y": 1600.0, "heading": 90.0}],
        "spray_start": {"t": t - 1.0, "insect": {**START, "x": x + 1.0},
                        "robots": [{"id": "r1", "x": 1900.0, "y": 1500.0}]},
    }  # fmt: skip


MESSAGES = [
    {"type": "hello", "id": 1},
    obs(10.0),
    {"type": "episode_end", "result": "aborted", "reason": "operator", "id": "e"},
]


def _state(tmp: Path) -> Path:
    state = tmp / "s.json"
    first = json.dumps(obs(5.0, 1690.0)) + "\n"
    r = CliRunner().invoke(cli, ["step", "--seed", "1", "--state", str(state)], input=first)
    assert r.exit_code == 0
    return state


@given(st.integers(0, len(MESSAGES) - 1), st.data())
def test_briq_step_a_refused_line_leaves_the_state_byte_identical(tmp_path_factory, k, data):
    state = _state(tmp_path_factory.mktemp("s"))
    before = state.read_bytes()
    line = json.dumps(data.draw(mutated(MESSAGES[k])))
    r = CliRunner().invoke(cli, ["step", "--state", str(state)], input=line + "\n")
    no_crash(r, (0, 65))
    (reply,) = (json.loads(x) for x in r.stdout.splitlines())  # exactly one reply
    if reply["type"] == "error":
        assert r.exit_code == 65 and state.read_bytes() == before
        assert reply["updates"] == reply["saved_updates"] == 1
    else:
        assert r.exit_code == 0 and reply["saved_updates"] == reply["updates"]


@given(st.data())
def test_briq_step_a_line_that_is_not_utf8(tmp_path_factory, data):
    state = _state(tmp_path_factory.mktemp("s"))
    before = state.read_bytes()
    raw = data.draw(not_utf8(json.dumps(MESSAGES[data.draw(st.integers(0, 2))])))
    r = CliRunner().invoke(
        cli, ["step", "--state", str(state)], input=raw.replace(b"\n", b"") + b"\n"
    )
    no_crash(r, (65,))
    assert state.read_bytes() == before


@given(st.sampled_from([[30.0, -40.0], {"dd": 30.0, "de": -40.0}]), st.data())
def test_briq_fuzzy_stdin(line, data):
    r = CliRunner().invoke(
        cli, ["fuzzy", "reward_ch4"], input=json.dumps(data.draw(mutated(line))) + "\n"
    )
    no_crash(r, (0, 65))
    (reply,) = (json.loads(x) for x in r.stdout.splitlines())
    assert ("error" in reply) == (r.exit_code == 65)


CONFIG = {"alpha": {"start": 0.9, "delta": 0.01, "floor": 0.5}, "gamma": 0.9,
          "epsilon": 0.2, "max_iterations": 50, "max_seconds": 900.0, "standoff_mm": 230.0,
          "simple_threshold": 25.0}  # fmt: skip


def _arena() -> dict:
    return json.loads(json.dumps(briq.codec.loads_toml(
        (Path(briq.__file__).parent / "data" / "arenas" / "maze_ch4.toml").read_text()
    )))  # fmt: skip


ARENA = _arena()
RULEBASE = json.loads(json.dumps(rulebase_to_dict(briq.load_rulebase("reward_ch4"))))
SIM = json.loads(json.dumps(sim.sim_params_to_dict(sim.SimParams())))


@pytest.mark.parametrize(("option", "doc"), [("--config", CONFIG), ("--arena", ARENA),
                                             ("--rulebase", RULEBASE)])  # fmt: skip
@given(data=st.data())
def test_option_files_are_taken_or_refused_with_exit_2(tmp_path_factory, option, doc, data):
    f = tmp_path_factory.mktemp("f") / "file.json"
    text = json.dumps(data.draw(mutated(doc)))
    f.write_bytes(data.draw(st.sampled_from([text.encode(), *[data.draw(not_utf8(text))]])))
    r = CliRunner().invoke(cli, ["step", "--seed", "1", option, str(f)], input="")
    no_crash(r, (0, 2))


@given(data=st.data())
def test_a_state_file_is_taken_or_refused_and_left_untouched(tmp_path_factory, data):
    state = _state(tmp_path_factory.mktemp("s"))
    doc = json.loads(state.read_text())
    text = json.dumps(data.draw(mutated(doc)))
    state.write_text(text)
    r = CliRunner().invoke(cli, ["step", "--state", str(state)], input="")
    no_crash(r, (0, 2))
    if r.exit_code == 2:
        assert state.read_text() == text


@given(data=st.data())
def test_python_api_loaders_raise_only_their_own_errors(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("f")
    for doc, name, load, error in (
        (RULEBASE, "rb.json", briq.load_rulebase, briq.RuleBaseError),
        (ARENA, "a.json", briq.load_arena, briq.ArenaError),
    ):
        f = folder / name
        f.write_text(json.dumps(data.draw(mutated(doc))))
        with contextlib.suppress(error):
            load(f)
    with contextlib.suppress(sim.SimError):
        sim.sim_params_from_dict(data.draw(mutated(SIM)))
    cfg = briq.LearnerConfig()
    learner, _ = briq.step(cfg, briq.init_learner(cfg),
                           briq.Observation(0.0, (START["x"], START["y"], 180.0), (2000.0, 1600.0)),
                           np.random.default_rng(1))  # fmt: skip
    saved = json.loads(json.dumps(briq.learner_to_dict(learner, cfg)))
    with contextlib.suppress(briq.LearnerError):
        briq.learner_from_dict(data.draw(mutated(saved)), cfg)


NUMBERS = st.sampled_from([1e308, -1e308, 10**400, 5e-324, -5e-324, 0, 2**63, 0.5])


@given(NUMBERS, NUMBERS, st.sampled_from(["reward_ch4", "reward_ch5", "expertise_ch5"]))
def test_evaluate_is_finite_or_refuses(x, y, name):
    rb = briq.load_rulebase(name)
    xs = [x, y, 0.5][: len(rb.inputs)]
    try:
        out = briq.evaluate(rb, *xs)
    except briq.InferenceError:
        assert not all(briq.codec.is_finite_number(v) for v in xs)
        return
    lo, hi = rb.output.universe
    assert np.isfinite(out) and lo <= out <= hi
    arr = briq.evaluate(rb, *[np.array([v]) for v in xs])  # the batch path: the same
    assert np.isfinite(arr).all() and arr[0] == pytest.approx(out, abs=1e-12)


@given(data=st.data())
def test_a_sim_config_file_is_taken_or_refused_with_exit_2(tmp_path_factory, data):
    f = tmp_path_factory.mktemp("f") / "sim.json"
    f.write_text(json.dumps(data.draw(mutated(SIM))))
    # `true` answers nothing: a sim-config that loads ends at the controller (65).
    r = CliRunner().invoke(cli, ["sim", "--episodes", "1", "--sim-config", str(f), "--", "true"])
    no_crash(r, (2, 65))


def _run_log(tmp: Path) -> list[dict]:
    log = tmp / "run.jsonl"
    r = CliRunner().invoke(
        cli, ["run", "--episodes", "1", "--seed", "1", "--quiet", "--log", str(log)]
    )
    assert r.exit_code == 0
    return [json.loads(x) for x in log.read_text().splitlines()]


TRANSCRIPTS = Path(__file__).parents[1] / "golden" / "transcripts"


def _step_log(tmp: Path) -> list[dict]:
    log = tmp / "step.jsonl"
    args = ["step", "--seed", "7", "--config", str(TRANSCRIPTS / "config.toml"), "--log", str(log)]
    r = CliRunner().invoke(cli, args, input=(TRANSCRIPTS / "ch4.in.jsonl").read_text())
    assert r.exit_code == 0
    return [json.loads(x) for x in log.read_text().splitlines()]


@pytest.mark.parametrize("make_log", [_run_log, _step_log], ids=["run log", "step log"])
@given(data=st.data())
def test_a_plot_log_is_read_or_refused_with_its_line(tmp_path_factory, make_log, data):
    from briq.cli.plot import LogError, read_log

    folder = tmp_path_factory.mktemp("p")
    records = make_log(folder)
    k = data.draw(st.integers(0, len(records) - 1))
    records[k] = data.draw(mutated(records[k]))
    f = folder / "mutated.jsonl"
    f.write_text("".join(json.dumps(r) + "\n" for r in records))
    try:
        runs = read_log(str(f))
    except LogError as exc:
        assert exc.exit_code == 2 and str(f) in exc.message
        return
    assert all(r.episodes for r in runs)
