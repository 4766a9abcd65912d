"""`briq step` answers the committed transcripts byte for byte (fixed seed)."""

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from briq import codec
from briq.chapters import controller_params
from briq.cli.main import cli

HERE = Path(__file__).parent / "transcripts"


def answered(mode: str) -> tuple[bytes, bytes]:
    """(what `briq step --mode MODE --seed 7` answers the committed input, the committed output)."""
    inp = (HERE / f"{mode}.in.jsonl").read_bytes()
    r = CliRunner().invoke(
        cli,
        ["step", "--mode", mode, "--seed", "7", "--config", str(HERE / "config.toml")],
        input=inp,
        catch_exceptions=False,
    )
    assert r.exit_code == 0, r.stderr
    assert r.stderr == ""
    expected = (HERE / f"{mode}.out.jsonl").read_bytes()
    assert len(expected.splitlines()) == len(inp.splitlines())
    return r.stdout_bytes, expected


@pytest.mark.parametrize("mode", ["ch4", "ch4-simple"])
def test_transcript(mode):
    got, expected = answered(mode)
    assert got == expected
    lines = expected.splitlines()
    assert b'"reason":"max_iterations"' in lines[13] and b'"ended_by":"shim"' in lines[-1]


@pytest.mark.parametrize("mode", ["ch5", "ch5-noshare"])
def test_ch5_transcript(mode):
    """Two robots (#13): one action per robot, the sharing reported at each episode's end."""
    got, expected = answered(mode)
    assert got == expected
    replies = [json.loads(x) for x in expected.splitlines()]
    assert all(len(x["actions"]) == 2 for x in replies if x["type"] == "actions")
    ends = [x for x in replies if x["type"] == "episode_end"]
    assert [e["ended_by"] for e in ends] == ["briq", "shim"]
    assert all(e["sharing"]["shared"] is (mode == "ch5") for e in ends)


STATES = Path(__file__).parent / "states"


def test_a_state_file_of_briq_0_1_0_resumes_the_same_run(tmp_path):
    """A state saved mid-episode by briq 0.1.0 (C kernel, tuple Q-table) loads and resumes.

    Until issue #12 the rest of the transcript got the very bytes 0.1.0 answered; the
    new maze and the 230 mm stand-off change the targets and states, so the expected
    replies were regenerated then (the state file itself is the one 0.1.0 saved). The
    update counts that replies carry since #11 are checked apart (counted from 0:
    that state has none).
    """
    state = tmp_path / "brain.json"
    state.write_bytes((STATES / "ch4-v0.1.0.state.json").read_bytes())
    r = CliRunner().invoke(
        cli,
        ["step", "--mode", "ch4", "--config", str(HERE / "config.toml"), "--state", str(state)],
        input=(STATES / "ch4-resume.in.jsonl").read_bytes(),
        catch_exceptions=False,
    )
    assert r.exit_code == 0, r.stderr
    replies = [json.loads(x) for x in r.stdout_bytes.splitlines()]
    counts = [(x.pop("updates"), x.pop("saved_updates")) for x in replies]
    assert [c[0] for c in counts] == [c[1] for c in counts] == list(range(1, len(replies) + 1))
    old = [json.loads(x) for x in (STATES / "ch4-resume.out.jsonl").read_bytes().splitlines()]
    assert [codec.dumps(x) for x in replies] == [codec.dumps(x) for x in old]


def test_ch6_transcript():
    """`briq step --mode ch6 --seed 7` answers the simulator's observations as the learner in
    the simulator's loop did (tests/golden/make_transcripts.py, #14). Regenerated for
    #22 when every reply gained ``updates``, and when ``hello`` came from the one
    ``handle`` of every mode (its ``seed`` now before ``iterations``); the rest of each
    line is #14's."""
    inp = (HERE / "ch6.in.jsonl").read_bytes()
    expected = (HERE / "ch6.out.jsonl").read_bytes()
    r = CliRunner().invoke(
        cli, ["step", "--mode", "ch6", "--seed", "7"], input=inp, catch_exceptions=False
    )
    assert (r.exit_code, r.stderr) == (0, "")
    assert r.stdout_bytes == expected
    replies = [json.loads(x) for x in expected.splitlines()]
    assert [x["updates"] for x in replies] == list(range(len(replies)))  # hello counts none
    lines = expected.splitlines()
    assert len(lines) == len(inp.splitlines())
    assert sum(b'"type":"actions"' in ln for ln in lines) == 14
    assert b'"type":"search"' in expected and b'"ended_by":"shim"' in lines[-1]


def one_robot_records() -> bytes:
    from dataclasses import replace

    import numpy as np

    from briq import experiments, sim
    from briq.geometry.maze import maze_ch4
    from tests.worlds import HAND_MAZE, HAND_PARAMS  # the defaults it was written with

    out: list[dict] = []
    for mode, seed in (("ch4", 3), ("ch4-simple", 4)):
        cfg = controller_params(mode).config
        cfg = replace(cfg, task=replace(cfg.task, arena=maze_ch4(HAND_MAZE)))
        experiments.learn_on_sim(mode, cfg, HAND_PARAMS, 2, np.random.default_rng(seed),
                                 sim.sim_rng(seed, 0), seed=seed, on_record=out.append)  # fmt: skip
    return "".join(codec.dumps(r) + "\n" for r in out).encode("utf-8")


def test_the_one_robot_simulator_is_byte_for_byte_the_one_before_several_robots():
    """Two episodes of each chapter-4 mode, every record of the closed loop (steps, paths,
    replies, ends): the committed file was written by briq at 867293e, before the
    simulator learned to drive several robots (#13); one robot must still give its bytes."""
    expected = (HERE / "sim-ch4-one-robot.jsonl").read_bytes()
    assert one_robot_records() == expected
    assert expected.count(b'"type":"episode"') == 4
