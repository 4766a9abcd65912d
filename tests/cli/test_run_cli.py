"""`briq run`, `briq sim`, `briq experiment`, `briq plot` and examples/shim.py end to end."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from briq.cli.main import cli
from briq.cli.statefile import load_state

ROOT = Path(__file__).resolve().parents[2]


def invoke(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def table(output: str) -> list[str]:
    """The summary rows (everything after the header line naming the run)."""
    lines = output.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("The number of episodes"))
    return lines[start:]


def test_run_prints_table_4_2_beside_the_thesis_and_is_reproducible():
    a = invoke("run", "--episodes", "3", "--seed", "1", "--quiet")
    assert a.exit_code == 0, a.output
    assert a.output.splitlines()[0] == "briq run: mode ch4, arena maze_ch4, seed 1, episodes 1-3"
    rows = table(a.output)
    assert rows[0].split() == ["The", "number", "of", "episodes", "3", "32"]
    assert "16 (50%)" in rows[1]  # the thesis' Exp. 1 column
    n_ok = int(rows[1].split()[3])
    n_fail = int(rows[2].split()[3])
    assert n_ok + n_fail == 3
    b = invoke("run", "--episodes", "3", "--seed", "1", "--quiet")
    assert b.output == a.output
    c = invoke("run", "--episodes", "3", "--seed", "1", "--quiet", "--mode", "ch4-simple")
    assert "6 (18.75%)" in table(c.output)[1]


def test_run_log_and_plot_write_pngs(tmp_path):
    if not os.environ.get("CI"):  # CI installs the plot extra: there a missing matplotlib fails
        pytest.importorskip("matplotlib")
    log = tmp_path / "run.jsonl"
    assert (
        invoke("run", "--episodes", "2", "--seed", "2", "--quiet", "--log", str(log)).exit_code == 0
    )
    recs = [json.loads(line) for line in log.read_text().splitlines()]
    assert recs[0]["type"] == "run" and recs[0]["seed"] == 2
    eps = [r for r in recs if r["type"] == "episode"]
    assert [e["episode"] for e in eps] == [0, 1]
    steps = [r for r in recs if r["type"] == "step"]
    assert sum(e["iterations"] for e in eps) == sum(r["reply"]["type"] == "actions" for r in steps)
    out = invoke("plot", str(log), "-o", str(tmp_path / "p"))
    assert out.exit_code == 0, out.output
    for name in ("p-curves.png", "p-path.png"):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_plot_without_matplotlib_says_how_to_get_it(tmp_path, monkeypatch):
    log = tmp_path / "run.jsonl"
    invoke("run", "--episodes", "1", "--seed", "2", "--quiet", "--log", str(log))
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    r = CliRunner().invoke(cli, ["plot", str(log)])
    assert r.exit_code == 2
    assert 'briq plot: needs matplotlib: pip install "briq[plot]"' in r.output


def test_plot_refuses_a_file_that_is_not_a_run_log(tmp_path):
    bad = tmp_path / "x.jsonl"
    bad.write_text('{"type": "hello"}\n')
    r = CliRunner().invoke(cli, ["plot", str(bad)])
    assert r.exit_code == 2  # bad input, not a bug of briq's (#11)
    assert "no episode records" in r.output


def test_run_with_state_continues_learning(tmp_path):
    state = tmp_path / "s.json"
    assert (
        invoke("run", "--episodes", "2", "--seed", "4", "--quiet", "--state", str(state)).exit_code
        == 0
    )
    assert load_state(state)["learner"]["episode"] == 2
    again = invoke("run", "--episodes", "2", "--quiet", "--state", str(state))
    assert (
        again.output.splitlines()[0] == "briq run: mode ch4, arena maze_ch4, seed 4, episodes 3-4"
    )
    assert load_state(state)["learner"]["episode"] == 4


def test_run_bad_sim_config_names_the_field(tmp_path):
    cfg = tmp_path / "sim.toml"
    cfg.write_text("[insect]\nwalk_speed = 3\n")
    r = CliRunner().invoke(cli, ["run", "--episodes", "1", "--sim-config", str(cfg)])
    assert r.exit_code == 2
    assert f"briq run: sim-config {cfg}: insect.walk_speed: unknown parameter" in r.output


def test_sim_over_pipes_equals_run_in_process():
    """The same seeds through a real `briq step` child give the same episodes as `briq run`."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    piped = subprocess.run(
        [sys.executable, "-m", "briq.cli", "sim", "--episodes", "3", "--seed", "5", "--compare", "ch4",
         "--", sys.executable, "-m", "briq.cli", "step", "--mode", "ch4", "--seed", "5"],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert piped.returncode == 0, piped.stderr
    local = invoke("run", "--episodes", "3", "--seed", "5", "--quiet")
    assert table(piped.stdout) == table(local.output)


def test_sim_without_a_controller_is_a_usage_error():
    r = CliRunner().invoke(cli, ["sim", "--episodes", "1"])
    assert r.exit_code == 2
    assert "give the controller command after --" in r.output


def test_experiment_is_the_same_serial_or_parallel():
    serial = invoke("experiment", "ch4", "--seeds", "2", "--episodes", "2", "--jobs", "1")
    parallel = invoke("experiment", "ch4", "--seeds", "2", "--episodes", "2", "--jobs", "2")
    assert serial.exit_code == 0, serial.output
    assert serial.output == parallel.output
    lines = serial.output.splitlines()
    assert lines[2].startswith("success rate") and "50.00% (16/32)" in lines[2]
    assert "Fisher exact p = 0.0169" in lines[-1]


def test_example_shim_runs_against_briq_step():
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "shim.py"), "--episodes", "2", "--seed", "3"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("controller: briq ") and "arena maze_ch4" in lines[0]
    assert [line.split(":")[0] for line in lines[1:]] == ["episode 1", "episode 2"]
