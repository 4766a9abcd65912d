"""`briq sweep` end to end: the same bytes on every executor, journal, resume, refusals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from briq import codec, sweeps
from briq.cli.main import cli
from briq.sim.model import SimParams

SMALL = ["sweep", "ch4", "--set", "insect.follow_speed_mm_s=20,40", "--set", "standoff_mm=230",
         "--seeds", "2", "--episodes", "2", "--seed", "7", "--quiet"]  # fmt: skip

REACT = SimParams().robot.react_s  # the default: a cell that sets it is the base


def invoke(*args: str) -> Any:
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def briq(*args: str, **kw: Any) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "briq.cli", *args], capture_output=True,
                          text=True, timeout=600, **kw)  # fmt: skip


def need(module: str) -> None:
    """CI installs every extra: there a missing one fails instead of skipping."""
    if not os.environ.get("CI"):
        pytest.importorskip(module)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, str]:
    """The small sweep's records and table, run serially in this process."""
    out = tmp_path_factory.mktemp("ref") / "ref.jsonl"
    r = invoke(*SMALL, "--jobs", "1", "--json", str(out))
    assert r.exit_code == 0, r.output
    return out.read_bytes(), r.output


def test_records_are_the_sweeps_in_canonical_order(reference: tuple[bytes, str]) -> None:
    data, output = reference
    recs = [codec.loads(line) for line in data.splitlines()]
    assert len(recs) == 2 * 2 * 2
    assert [(r["cell"], r["seed"], r["episode"]) for r in recs] == [
        (c, s, e) for c in range(2) for s in range(2) for e in range(2)
    ]
    assert {r["insect.follow_speed_mm_s"] for r in recs} == {20, 40}
    lines = output.splitlines()
    assert lines[0] == ("briq sweep ch4: 2 cells (grid) x 2 seeds x 2 episodes, modes ch4, "
                        "root seed 7; 4 tasks to run")  # fmt: skip
    assert lines[1].split()[:4] == ["#", "insect.follow_speed_mm_s", "standoff_mm", "mode"]
    assert lines[2].split()[:4] == ["0", "20", "230", "ch4"]
    assert lines[-1].startswith("records: ")


def test_a_process_pool_gives_the_same_bytes(reference: tuple[bytes, str], tmp_path: Path) -> None:
    out = tmp_path / "pool.jsonl"
    r = briq(*SMALL, "--jobs", "2", "--json", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes() == reference[0]
    assert r.stdout.replace(str(out), "X") == reference[1].replace(
        reference[1].splitlines()[-1], "records: X"
    )


def test_a_dask_local_cluster_gives_the_same_bytes(
    reference: tuple[bytes, str], tmp_path: Path
) -> None:
    need("distributed")
    out = tmp_path / "dask.jsonl"
    r = briq(*SMALL, "--executor", "dask", "--scheduler", "local:2", "--json", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes() == reference[0]


@pytest.mark.parametrize(
    ("sig", "code", "word", "jobs"),
    [(signal.SIGINT, 130, "interrupted", "1"), (signal.SIGTERM, 143, "terminated", "2")],
    ids=["sigint-serial", "sigterm-pool"],
)
def test_an_interrupted_sweep_loses_nothing(
    tmp_path: Path, sig: signal.Signals, code: int, word: str, jobs: str
) -> None:
    """A signal after the first task: exit 130 (Ctrl-C) or 143 (SIGTERM; it used to end
    the sweep with no word and leave pool workers behind), the finished tasks are in the
    file, and --resume ends with the bytes of a sweep never interrupted."""
    args = ["sweep", "ch4", "--set", "standoff_mm=230", "--seeds", "6", "--episodes", "2",
            "--seed", "3", "--quiet"]  # fmt: skip
    whole = tmp_path / "whole.jsonl"
    assert briq(*args, "--jobs", "1", "--json", str(whole)).returncode == 0
    cut = tmp_path / "cut.jsonl"
    proc = subprocess.Popen([sys.executable, "-m", "briq.cli", *args, "--jobs", jobs, "--json", str(cut)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not cut.exists() or cut.read_bytes().count(b"\n") < 2):
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the sweep finished before the signal arrived")
    assert proc.returncode == code, err
    assert f"briq sweep: {word} after" in err and f"--resume {cut} goes on" in err
    kept = cut.read_bytes()
    assert kept and kept.endswith(b"\n")
    assert set(kept.splitlines()) < set(whole.read_bytes().splitlines())
    r = briq(*args, "--jobs", jobs, "--resume", str(cut))
    assert r.returncode == 0, r.stderr
    n = kept.count(b"\n") // 2
    assert f"{6 - n} tasks to run, {n} finished before" in r.stdout
    assert cut.read_bytes() == whole.read_bytes()


def test_resume_after_a_torn_write(reference: tuple[bytes, str], tmp_path: Path) -> None:
    """A journal in another order, the last task cut mid-line: resume runs that task again."""
    lines = reference[0].splitlines(keepends=True)
    journal = tmp_path / "j.jsonl"
    journal.write_bytes(b"".join(lines[6:8] + lines[0:2] + lines[4:5] + [lines[5][:40]]))
    r = invoke(*SMALL, "--jobs", "1", "--resume", str(journal))
    assert r.exit_code == 0, r.output
    assert "2 tasks to run, 2 finished before" in r.output
    assert journal.read_bytes() == reference[0]


def test_json_refuses_an_existing_file_and_resume_of_a_finished_sweep_runs_nothing(
    reference: tuple[bytes, str], tmp_path: Path
) -> None:
    out = tmp_path / "done.jsonl"
    out.write_bytes(reference[0])
    r = invoke(*SMALL, "--jobs", "1", "--json", str(out))
    assert r.exit_code == 2
    assert f"json {out}: the file exists; give --resume {out} to go on with it" in r.output
    assert out.read_bytes() == reference[0]
    r = invoke(*SMALL, "--jobs", "1", "--resume", str(out))
    assert r.exit_code == 0 and "0 tasks to run, 4 finished before" in r.output
    assert r.output.splitlines()[1:-1] == reference[1].splitlines()[1:-1]  # the same table
    assert out.read_bytes() == reference[0]


def test_resume_of_a_missing_file_runs_everything(
    reference: tuple[bytes, str], tmp_path: Path
) -> None:
    journal = tmp_path / "new.jsonl"
    r = invoke(*SMALL, "--jobs", "1", "--resume", str(journal))
    assert r.exit_code == 0 and "4 tasks to run" in r.output
    assert journal.read_bytes() == reference[0]


def test_resume_refuses_another_sweeps_records_and_keeps_them(
    reference: tuple[bytes, str], tmp_path: Path
) -> None:
    journal = tmp_path / "other.jsonl"
    journal.write_bytes(reference[0])
    other = [a if a != "7" else "8" for a in SMALL]  # another root seed
    r = invoke(*other, "--jobs", "1", "--resume", str(journal))
    assert r.exit_code == 2
    assert f"briq sweep: resume {journal}: record 1: root seed 7, this sweep's is 8" in r.output
    assert journal.read_bytes() == reference[0]
    journal.write_bytes(reference[0][:-1] + b"\nnot json\n{}\n")
    r = invoke(*SMALL, "--jobs", "1", "--resume", str(journal))
    assert r.exit_code == 2 and "line 9 is not JSON" in r.output


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--scheduler", "local:2"], "--scheduler is for --executor dask"),
        (["--executor", "dask", "--jobs", "2"], "--jobs is for --executor process"),
        (["--executor", "dask"], "--executor dask needs --scheduler"),
        (
            ["--executor", "dask", "--scheduler", "local:0"],
            "local:N needs a whole number N of workers in [1, 256]",
        ),
        (
            ["--executor", "dask", "--scheduler", "local:99999"],
            "local:N needs a whole number N of workers in [1, 256]",
        ),
        (["--json", "/dev/stdout"], "json /dev/stdout: cannot write: a device or process file"),
        (["--mode", "ch5"], "--mode ch5: not a mode of ch4 (ch4, ch4-simple)"),
        (
            ["--json", "/no/such/folder/x.jsonl"],
            "json /no/such/folder/x.jsonl: cannot write: no such folder",
        ),
        (["--json", "a.jsonl", "--resume", "b.jsonl"], "--resume FILE writes FILE"),
        (["--set", "standoff_mm=1"], "standoff_mm: the axis is given twice"),
    ],
)
def test_refusals(
    extra: list[str], message: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    if "dask" in extra and "--jobs" not in extra and "--scheduler" in extra:
        need("distributed")
    monkeypatch.chdir(tmp_path)
    r = invoke(*SMALL, *extra)
    assert r.exit_code == 2, r.output
    assert message in r.output
    assert not list(tmp_path.iterdir())  # refused before anything is written


def test_ch3_refuses_a_learners_options() -> None:
    r = invoke("sweep", "ch3", "--set", "robot.react_s=6", "--config", "x.toml", "--quiet")
    assert (
        r.exit_code == 2
        and "--config: not an option of sweep ch3 (it takes --arena, --sim-config)" in r.output
    )


def test_the_help_shows_the_issues_example() -> None:
    r = invoke("sweep", "--help")
    assert "--set insect.follow_speed_mm_s=15,30,60 --set standoff_mm=200,230,260" in r.output


# ----------------------------------------------------------------------------- a lost worker


def _die_once(marker: str, fn: Any, *args: Any) -> Any:
    """The first call kills its worker process outright; later calls run ``fn``."""
    if not os.path.exists(marker):
        Path(marker).touch()
        os._exit(1)
    return fn(*args)


class _Dying(Executor):
    """Dask's executor, but the first task to start kills its worker."""

    def __init__(self, inner: Executor, marker: str) -> None:
        self.inner, self.marker = inner, marker

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        return self.inner.submit(_die_once, self.marker, fn, *args)


def test_a_worker_lost_mid_sweep_has_its_task_run_again(tmp_path: Path) -> None:
    need("distributed")
    from distributed import Client, LocalCluster

    plan = sweeps.plan_sweep("ch4", {"standoff_mm": [200, 230]}, seeds=2, episodes=1, seed=4)
    marker = tmp_path / "killed"
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        result = sweeps.run_sweep(
            plan, executor=_Dying(client.get_executor(pure=False), str(marker))
        )
    assert marker.exists()  # a worker did die
    assert result.records == sweeps.run_sweep(plan).records


def test_workers_with_another_briq_are_refused(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The workers' briq and numpy must be this process's, or the records could differ."""
    need("distributed")
    import briq as the_package

    real = the_package.__version__
    monkeypatch.setattr(the_package, "__version__", "0.0.0-other")  # here only, not on the workers
    out = tmp_path / "x.jsonl"
    r = invoke(*SMALL, "--executor", "dask", "--scheduler", "local:1", "--json", str(out))
    assert r.exit_code == 2, r.output
    assert f"has briq {real} and numpy" in r.output and "this is briq 0.0.0-other" in r.output
    assert not out.exists()  # refused before the file is made


def test_config_and_sim_config_are_the_base(tmp_path: Path) -> None:
    """A value in --sim-config (or --config) is the base every cell starts from: the same
    episodes as giving it with --set."""
    (tmp_path / "sim.toml").write_text("[insect]\nfollow_speed_mm_s = 15\n")
    (tmp_path / "learner.toml").write_text("standoff_mm = 200\n")
    common = ["sweep", "ch4", "--seeds", "2", "--episodes", "2", "--quiet", "--jobs", "1"]
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    r = invoke(*common, "--set", f"robot.react_s={REACT}", "--sim-config", str(tmp_path / "sim.toml"),
               "--config", str(tmp_path / "learner.toml"), "--json", str(a))  # fmt: skip
    assert r.exit_code == 0, r.output
    r = invoke(*common, "--set", "insect.follow_speed_mm_s=15", "--set", "standoff_mm=200",
               "--json", str(b))  # fmt: skip
    assert r.exit_code == 0, r.output
    drop = ("robot.react_s", "insect.follow_speed_mm_s", "standoff_mm", "sweep")
    ra = [
        {k: v for k, v in codec.loads(x).items() if k not in drop}
        for x in a.read_bytes().splitlines()
    ]
    rb = [
        {k: v for k, v in codec.loads(x).items() if k not in drop}
        for x in b.read_bytes().splitlines()
    ]
    assert ra == rb
    plain = tmp_path / "c.jsonl"
    assert invoke(*common, "--set", f"robot.react_s={REACT}", "--json", str(plain)).exit_code == 0
    rc = [
        {k: v for k, v in codec.loads(x).items() if k not in drop}
        for x in plain.read_bytes().splitlines()
    ]
    assert rc != ra  # the base did change the episodes
