"""`briq step --mode ch6` end to end: the state file resumes a run, bad lines are answered (#14)."""

import json
from pathlib import Path

from click.testing import CliRunner

from briq.cli.main import cli

TRANSCRIPTS = Path(__file__).resolve().parents[1] / "golden" / "transcripts"


def step(*args, input=b""):
    return CliRunner().invoke(
        cli, ["step", "--mode", "ch6", *args], input=input, catch_exceptions=False
    )


def test_a_state_file_resumes_where_the_run_stopped(tmp_path):
    lines = (TRANSCRIPTS / "ch6.in.jsonl").read_bytes().splitlines(keepends=True)
    whole = step("--seed", "7", input=b"".join(lines))
    state = tmp_path / "brain.json"
    first = step("--seed", "7", "--state", str(state), input=b"".join(lines[:10]))
    saved = json.loads(state.read_text())
    assert saved["mode"] == "ch6" and saved["learner"]["schema"] == "briq.hier/1"
    rest = step("--state", str(state), input=b"".join(lines[10:]))
    assert (first.exit_code, rest.exit_code) == (0, 0)
    resumed = [json.loads(x) for x in (first.stdout_bytes + rest.stdout_bytes).splitlines()]
    saved_updates = [x.pop("saved_updates") for x in resumed]  # with --state (#22)
    assert saved_updates == [x["updates"] for x in resumed]  # --save-every 1: every one saved
    assert resumed == [json.loads(x) for x in whole.stdout_bytes.splitlines()]


def test_bad_lines_get_error_replies_and_exit_65():
    good = (TRANSCRIPTS / "ch6.in.jsonl").read_bytes().splitlines(keepends=True)[1]
    bad = b'{"type":"observation","t":0,"robots":[{"id":"r1","x":1,"y":1}]}\n'
    r = step("--seed", "1", input=bad + good)
    out = [json.loads(x) for x in r.stdout_bytes.splitlines()]
    assert r.exit_code == 65
    assert out[0] == {
        "type": "error",
        "line": 1,
        "error": "observation.robots[0].heading: missing (expected a number)",
        "updates": 0,  # the state's update count, as every error reply carries (#11)
    }
    assert out[1]["type"] == "search"  # the transcript starts with the insect unseen
    assert (
        r.stderr
        == "briq step: line 1: observation.robots[0].heading: missing (expected a number)\n"
    )


def test_setup_errors_exit_2(tmp_path):
    r = step("--rulebase", "reward_ch4")
    assert (r.exit_code, r.stderr) == (
        2,
        "briq step: --rulebase: mode ch6 has no rule base, got 'reward_ch4'\n",
    )
    ch4_state = tmp_path / "ch4.json"
    assert CliRunner().invoke(cli, ["step", "--state", str(ch4_state)], input=b"").exit_code == 0
    r = step("--state", str(ch4_state))
    assert (
        r.exit_code == 2
        and "was written by mode 'ch4', not 'ch6'; it was left untouched" in r.stderr
    )
