"""`briq fuzzy`: exact stdout, stderr and exit codes."""

import json

import pytest
from click.testing import CliRunner

import briq
from briq.cli.main import cli


@pytest.fixture
def run():
    def _run(*args, input=None):
        return CliRunner().invoke(cli, list(args), input=input, catch_exceptions=False)

    return _run


def test_prints_the_output(run):
    r = run("fuzzy", "reward_ch4", "30", "-40")
    assert r.exit_code == 0
    assert r.stdout == "-0.5878048780487803\n"
    assert r.stderr == ""


def test_explain_prints_the_firing_table(run):
    r = run("fuzzy", "reward_ch4", "30", "-40", "--explain")
    assert r.exit_code == 0
    assert r.stdout == (
        "dd = 30: GD=0.8  VG=0.2\n"
        "de = -40: VB=0.6  BD=0.4\n"
        "rule  dd  de  -> reward strength\n"
        "   4  VG  BD  -> BD     0.2\n"
        "   5  VG  VB  -> VB     0.2\n"
        "   9  GD  BD  -> BD     0.4\n"
        "  10  GD  VB  -> VB     0.6\n"
        "levels: VB=0.6  BD=0.4\n"
        "reward = -0.5878048780487803\n"
    )


def test_fcl_and_fll_print_the_rule_base(run):
    r = run("fuzzy", "expertise_ch5", "--fcl")
    assert r.exit_code == 0
    assert r.stdout == briq.to_fcl(briq.load_rulebase("expertise_ch5"))
    r = run("fuzzy", "reward_ch5", "--fll")
    assert r.stdout == briq.to_fll(briq.load_rulebase("reward_ch5"))


def test_json_lines_from_stdin_one_reply_per_line(run):
    lines = (
        '[30, -40]\n{"dd": 0, "de": 0}\n\n[1]\n{"dd": 1}\nnope\n[NaN, 1]\n[true, 1]\n[100, 100]\n'
    )
    r = run("fuzzy", "reward_ch4", input=lines)
    assert r.exit_code == 65
    assert r.stdout.splitlines() == [
        '{"output":-0.5878048780487803}',
        '{"output":0.0}',
        '{"type":"error","line":3,"error":"empty line (expected [dd, de] or {\\"dd\\": .., \\"de\\": ..})"}',
        '{"type":"error","line":4,"error":"expected 2 numbers (dd, de), got 1"}',
        '{"type":"error","line":5,"error":"expected the fields dd, de; missing de"}',
        '{"type":"error","line":6,"error":"not JSON: Expecting value: line 1 column 1 (char 0)"}',
        '{"type":"error","line":7,"error":"not JSON: NaN is not allowed (expected a finite number)"}',
        '{"type":"error","line":8,"error":"dd: expected a finite number, got true"}',
        '{"output":0.8333333333333333}',
    ]
    assert r.stderr.splitlines() == [
        'briq: line 3: empty line (expected [dd, de] or {"dd": .., "de": ..})',
        "briq: line 4: expected 2 numbers (dd, de), got 1",
        "briq: line 5: expected the fields dd, de; missing de",
        "briq: line 6: not JSON: Expecting value: line 1 column 1 (char 0)",
        "briq: line 7: not JSON: NaN is not allowed (expected a finite number)",
        "briq: line 8: dd: expected a finite number, got true",
    ]


def test_explain_on_stdin_gives_json(run):
    r = run("fuzzy", "reward_ch4", "--explain", input="[30, -40]\n")
    assert r.exit_code == 0
    reply = json.loads(r.stdout)
    assert reply["output"] == -0.5878048780487803
    assert reply["empty"] is False
    assert [f["rule"] for f in reply["fired"]] == [4, 5, 9, 10]
    assert reply["fired"][3] == {
        "rule": 10,
        "if": {"dd": "GD", "de": "VB"},
        "then": "VB",
        "strength": 0.6,
    }


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("fuzzy", "reward_ch4", "30"), "Error: reward_ch4 takes 2 inputs (dd, de), got 1\n"),
        (("fuzzy", "reward_ch4", "30", "nan"), "Error: input 'de' must be finite, got nan\n"),
        (
            ("fuzzy", "nosuch", "1"),
            "Error: nosuch: not a shipped rule base (reward_ch4, reward_ch5, expertise_ch5) and not a .toml, .json, .fcl or .fll file\n",
        ),
    ],
)
def test_usage_errors_exit_2_without_traceback(run, args, message):
    r = run(*args)
    assert r.exit_code == 2
    assert r.stdout == ""
    assert r.stderr.endswith(message)
    assert "Traceback" not in r.stderr


def test_a_bad_rule_base_file_is_named(run, tmp_path):
    p = tmp_path / "bad.fcl"
    p.write_text("FUNCTION_BLOCK x\nFUZZIFY\n", encoding="utf-8")
    r = run("fuzzy", str(p), "1")
    assert r.exit_code == 2
    assert f"Error: {p}: line 2: expected a variable name, got the end of the text" in r.stderr


def test_resolution_option(run):
    exact = run("fuzzy", "reward_ch4", "30", "-40").stdout
    sampled = run("fuzzy", "reward_ch4", "30", "-40", "--resolution", "10000").stdout
    assert exact != sampled
    assert abs(float(exact) - float(sampled)) < 1e-7


def test_a_deeply_nested_line_is_a_bad_line_not_a_crash():
    r = CliRunner().invoke(cli, ["fuzzy", "reward_ch4"], input="[" * 100_000 + "\n[30, -40]\n")
    assert r.exit_code == 65
    err = "not JSON that briq reads: nested deeper than 100 levels"
    assert r.stdout.splitlines()[0] == json.dumps(
        {"type": "error", "line": 1, "error": err}, separators=(",", ":")
    )
    assert json.loads(r.stdout.splitlines()[1])["output"] == pytest.approx(-241 / 410, abs=1e-12)
