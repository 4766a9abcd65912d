"""What a newcomer's run of the README on a clean clone found (after #11, #12, #14, #16)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from click.testing import CliRunner

from briq.cli.main import cli

ROOT = Path(__file__).resolve().parents[2]


def test_a_controller_that_cannot_start_is_a_usage_error_of_briq_sim():
    r = CliRunner().invoke(cli, ["sim", "--episodes", "1", "--", "no-such-command-xyz"])
    assert r.exit_code == 2
    assert "briq sim: cannot start 'no-such-command-xyz'" in r.output


def test_the_seed_briq_run_ch6_prints_can_be_given_back():
    r = CliRunner().invoke(cli, ["run", "--mode", "ch6", "--iterations", "3", "--quiet"])
    assert r.exit_code == 0, r.output
    seed = int(re.search(r"seed (\d+)", r.output.splitlines()[0]).group(1))
    assert seed < 2**53
    again = CliRunner().invoke(
        cli, ["run", "--mode", "ch6", "--iterations", "3", "--quiet", "--seed", str(seed)]
    )
    assert again.exit_code == 0 and again.output == r.output


def test_the_example_shim_says_in_one_line_that_its_controller_cannot_start():
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "shim.py"), "--", "no-such-command-xyz"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert (
        r.stderr
        == "shim: cannot start the controller 'no-such-command-xyz': No such file or directory\n"
    )


def test_briq_run_ch6_refuses_the_options_it_would_ignore():
    """Since #22 the chapter refuses what it does not take (every mode runs --episodes)."""
    r = CliRunner().invoke(
        cli, ["run", "--mode", "ch6", "--episodes", "5", "--rulebase", "reward_ch5"]
    )
    assert (r.exit_code, r.output) == (
        2,
        "briq run: --rulebase: mode ch6 has no rule base, got 'reward_ch5'\n",
    )


def test_briq_fuzzy_refuses_fcl_and_fll_together():
    r = CliRunner().invoke(cli, ["fuzzy", "reward_ch4", "--fcl", "--fll"])
    assert r.exit_code == 2 and "--fcl and --fll: give one of them" in r.output


def test_every_experiment_refuses_json_into_a_missing_folder_before_it_runs(tmp_path):
    target = tmp_path / "nodir" / "x.json"
    for which in ("ch3", "ch4", "ch6"):
        r = CliRunner().invoke(cli, ["experiment", which, "--seeds", "1", "--json", str(target)])
        assert r.exit_code == 2, (which, r.output)
        assert f"json {target}: cannot write: no such folder" in r.output
