"""`briq calibrate`, `report` and `predict` end to end (#24): --quick runs every step;
Ctrl-C keeps what finished and the same command goes on to the same posterior; bad
options, priors and folders are refused before anything runs, naming them."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from briq import calibration as cal

BRIQ = [sys.executable, "-m", "briq.cli"]


def briq(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*BRIQ, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout)


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`briq calibrate --quick` run once, uninterrupted, on two workers."""
    cwd = tmp_path_factory.mktemp("quick")
    r = briq("calibrate", "--quick", "--out", "run", "--jobs", "2", "--quiet", cwd=cwd)
    assert r.returncode == 0, r.stderr
    assert "stopped: 2 generations (plan.generations)" in r.stdout
    assert r.stdout.count("\ngeneration ") == 2
    return cwd / "run"


def _posterior(folder: Path) -> tuple[list, list]:
    doc = json.loads((folder / "posterior.json").read_text())
    return doc["points"], doc["weights"]


def test_quick_runs_every_step_and_report_reads_it(quick, tmp_path):
    r = briq("calibrate", "report", str(quick), "--plots", str(tmp_path / "plots"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for name in cal.load_priors().statistics:  # every held-in statistic beside the thesis'
        assert name in r.stdout
    for p in cal.load_priors().params:  # every parameter with its prior and posterior
        assert p.name in r.stdout
    assert (tmp_path / "plots" / "calibration-marginals.png").stat().st_size > 10_000
    assert (tmp_path / "plots" / "calibration-checks.png").stat().st_size > 10_000
    # a quick run's point is not what the simulator ships; the shipped run's is (#24)
    point = [x for x in r.stdout.splitlines() if x.startswith("point: particle")]
    assert len(point) == 1 and point[0].endswith("shipped: the simulator's defaults, not the point")


def test_the_shipped_report_says_the_defaults_are_its_point(tmp_path):
    r = briq("calibrate", "report", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    last = r.stdout.rstrip().splitlines()[-1]
    assert last.endswith("shipped: the simulator's defaults, the point to three significant digits")


def test_predict_puts_the_held_out_tables_beside_the_thesis_under_both_readings(quick, tmp_path):
    r = briq("calibrate", "predict", str(quick), "--draws", "1", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "25 mm = 25 mm, briq default" in r.stdout and "25 cm = 250 mm" in r.stdout
    for line in ("ch4.success_rate", "ch4-simple.success_rate", "ch4.difference",
                 "ch5.success_rate", "ch5-noshare.success_rate", "ch4.insect_3_rate"):  # fmt: skip
        assert r.stdout.count(f"\n{line} ") == 2, line
    assert "   0.500  yes" in r.stdout or "   0.500   no" in r.stdout  # Table 4.2's 16/32


def test_ctrl_c_keeps_what_finished_and_the_same_command_goes_on(quick, tmp_path):
    cmd = [*BRIQ, "calibrate", "--quick", "--out", "run", "--jobs", "2", "--quiet"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    journal = tmp_path / "run" / "pilot.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (
        journal.exists() and journal.read_text().count("\n")
    ):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "briq calibrate: interrupted" in err and "the same command goes on" in err
    assert "Traceback" not in err
    assert not (tmp_path / "run" / "posterior.json").exists()
    r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert _posterior(tmp_path / "run") == _posterior(quick)


def test_a_dask_local_cluster_gives_the_same_posterior(quick, tmp_path):
    # the second executor: Dask's, through briq sweep's options (cli/executors.py)
    if not os.environ.get("CI"):  # CI installs every extra: there a missing one fails
        pytest.importorskip("distributed")
    r = briq("calibrate", "--quick", "--out", "run", "--executor", "dask", "--scheduler",
             "local:2", "--quiet", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert _posterior(tmp_path / "run") == _posterior(quick)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--population", "7"], "plan.population: the folder's run has 3, this call 7"),
        (["--seed", "5"], "plan.seed: the folder's run has 0, this call 5"),
    ],
)
def test_a_folder_of_another_run_is_refused_naming_the_field(quick, tmp_path, args, message):
    r = briq("calibrate", "--quick", "--out", str(quick), *args, cwd=tmp_path)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr


def test_bad_priors_are_refused_naming_them(tmp_path):
    text = (Path(cal.__file__).parent / "data" / "calibration_priors.toml").read_text()
    (tmp_path / "p.toml").write_text(text.replace("high = 3.0", "high = 0.1", 1))
    r = briq("calibrate", "--quick", "--out", "run", "--priors", "p.toml", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "insect.response_rate_per_s: bounds out of order" in r.stderr
    assert not (tmp_path / "run" / "pilot.jsonl").exists()


def test_a_report_of_a_folder_without_a_run_says_so(tmp_path):
    (tmp_path / "empty").mkdir()
    r = briq("calibrate", "report", "empty", cwd=tmp_path)
    assert r.returncode == 2
    assert "empty: no posterior.json; run briq calibrate --out empty first" in r.stderr


def test_without_pyabc_the_command_names_the_extra(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    (tmp_path / "pyabc.py").write_text("raise ImportError('no pyabc here')\n")
    r = subprocess.run([*BRIQ, "calibrate", "--quick", "--out", "run"], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    assert r.returncode == 2
    assert 'pip install "briq[calibrate]"' in r.stderr and "Traceback" not in r.stderr


def test_on_a_terminal_the_bar_moves_through_the_pilot_and_the_generations(tmp_path):
    from tests.cli.test_progress import BAR, on_a_terminal

    code, out, err = on_a_terminal(
        "calibrate", "--quick", "--out", str(tmp_path / "run"), "--jobs", "1"
    )
    assert code == 0, err
    assert BAR in err and "pilot: 4 evaluated" in err and "generation 1: " in err
    assert "generation 0: epsilon" in err  # a line per finished generation
    assert BAR not in out and "stopped: 2 generations" in out
