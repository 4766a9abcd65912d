"""#25 items 2 and 4: no command clobbers another's file, and a full disk says what it kept.

Item 2: with `briq step --state lk.json` running, `briq experiment --json lk.json`
replaced the locked state with records (exit 0), `briq sim --log lk.json --append`
appended into it, and `briq step --state x.json --log x.json --append` logged into
the file the next save replaces. Every writer now holds the state file's lock rule
(``FILE.lock``) or refuses a file another briq process holds (exit 75, naming it),
and one command refuses two of its own outputs on one file (exit 2).

Item 4: on a full disk `briq sweep` lost its `--resume` message (closing the buffered
journal raised again) and `briq experiment --json` exited 2 with its records lost
and no word of it.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from briq.cli.main import cli

OBS = {"type": "observation", "t": 0.0, "insect": {"x": 1695.8, "y": 1406.25, "heading": 180.0},
       "robots": [{"id": "r1", "x": 2000.0, "y": 1600.0}]}  # fmt: skip


def briq(*args: str, **kw) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "briq.cli", *args], capture_output=True,
                          text=True, timeout=120, **kw)  # fmt: skip


@contextlib.contextmanager
def step_holding(state: Path, mode: str = "ch4"):
    """A `briq step` holding ``state`` (its first reply read), stopped at the end."""
    p = subprocess.Popen(
        [sys.executable, "-m", "briq.cli", "step", "--mode", mode, "--seed", "1",
         "--state", str(state)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        p.stdin.write(b'{"type":"hello"}\n')
        p.stdin.flush()
        assert json.loads(p.stdout.readline())["type"] == "hello"
        yield p
    finally:
        p.stdin.close()
        p.wait(30)


def test_no_command_writes_a_file_a_running_briq_step_holds(tmp_path):
    state = tmp_path / "lk.json"
    with step_holding(state, "ch5"):
        before = state.read_bytes()
        held = "lk.json is in use by briq step pid"
        r = briq("experiment", "ch4", "--seeds", "1", "--episodes", "1", "--jobs", "1",
                 "--json", str(state))  # fmt: skip
        assert r.returncode == 75 and held in r.stderr, r.stderr
        r = briq("sim", "--episodes", "1", "--log", str(state), "--append", "--",
                 sys.executable, "-m", "briq.cli", "step")  # fmt: skip
        assert r.returncode == 75 and held in r.stderr, r.stderr
        r = briq("run", "--episodes", "1", "--quiet", "--log", str(state), "--append")
        assert r.returncode == 75 and held in r.stderr, r.stderr
        r = briq("sweep", "ch4", "--set", "alpha=0.5", "--seeds", "1", "--episodes", "1",
                 "--quiet", "--resume", str(state))  # fmt: skip
        assert r.returncode == 75 and "is in use by briq step pid" in r.stderr, r.stderr
        r = briq("step", "--log", str(state), "--append", input='{"type":"hello"}\n')
        assert r.returncode == 75 and held in r.stderr, r.stderr
        assert state.read_bytes() == before  # nothing of theirs got in


def test_a_plot_is_not_written_over_a_file_another_briq_holds(tmp_path):
    if not os.environ.get("CI"):
        pytest.importorskip("matplotlib")
    log = tmp_path / "run.jsonl"
    assert briq("run", "--episodes", "1", "--quiet", "--log", str(log)).returncode == 0
    png = tmp_path / "p-curves.png"
    with step_holding(png):  # a state file named like the plot, held by briq step
        before = png.read_bytes()
        r = briq("plot", str(log), "-o", str(tmp_path / "p"))
        assert r.returncode == 75, r.stderr
        assert f"plot {png} is in use by briq step pid" in r.stderr
        assert png.read_bytes() == before


@pytest.mark.parametrize("command", ["step", "run"])
def test_one_command_refuses_two_of_its_outputs_on_one_file(tmp_path, command):
    x = tmp_path / "x.json"
    args = ["--state", str(x), "--log", str(x), "--append"]
    extra = ["--episodes", "1", "--quiet"] if command == "run" else []
    r = briq(command, *args, *extra, input="")
    assert r.returncode == 2
    assert f"--state and --log name one file ({x}): give each its own" in r.stderr
    link = tmp_path / "y.json"
    link.symlink_to(x)  # another name for the same file
    r = briq(command, "--state", str(x), "--log", str(link), *extra, input="")
    assert r.returncode == 2 and "--state and --log name one file" in r.stderr
    assert not x.exists() or x.read_text() == ""


# ----------------------------------------------------------------------------- item 4


def test_experiment_json_on_a_full_disk_is_exit_74_and_says_so(tmp_path, monkeypatch):
    def full(path, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr("briq.cli.run.write_atomic", full)
    out = tmp_path / "ex.jsonl"
    r = CliRunner().invoke(cli, ["experiment", "ch4", "--seeds", "1", "--episodes", "2",
                                 "--jobs", "1", "--json", str(out)])  # fmt: skip
    assert r.exit_code == 74, r.output
    assert f"json {out}: cannot write the records: No space left on device" in r.output
    assert "the table above is whole" in r.output and "success rate" in r.output


def test_a_sweep_on_a_full_disk_says_what_it_kept_and_resumes(tmp_path, monkeypatch):
    import briq.cli.sweep as sweep_cli

    real, calls = sweep_cli._append, []

    def full_after_two(journal, data):
        calls.append(1)
        if len(calls) > 2:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(journal, data)

    args = ["sweep", "ch4", "--set", "alpha=0.5,0.9", "--seeds", "2", "--episodes", "1",
            "--jobs", "1", "--quiet"]  # fmt: skip
    j = tmp_path / "j.jsonl"
    monkeypatch.setattr(sweep_cli, "_append", full_after_two)
    r = CliRunner().invoke(cli, [*args, "--executor", "process", "--json", str(j)])
    assert r.exit_code == 74, r.output
    assert (f"cannot append a finished task: No space left on device; the 2 tasks before it "
            f"are there: free some space, then --resume {j} goes on") in r.output  # fmt: skip
    monkeypatch.setattr(sweep_cli, "_append", real)
    again = CliRunner().invoke(cli, [*args, "--resume", str(j)])
    assert again.exit_code == 0, again.output
    assert "2 finished before" in again.output
    whole = tmp_path / "whole.jsonl"
    assert CliRunner().invoke(cli, [*args, "--json", str(whole)]).exit_code == 0
    assert j.read_bytes() == whole.read_bytes()


@pytest.fixture
def tiny(tmp_path):
    """An 8 KiB tmpfs (a full disk), where mounting one is allowed (root on Linux)."""
    where = tmp_path / "tiny"
    where.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8k", "tmpfs", str(where)],
                       capture_output=True, text=True)  # fmt: skip
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        yield where
    finally:
        for _ in range(50):
            if subprocess.run(["umount", str(where)], capture_output=True).returncode == 0:
                break
            time.sleep(0.1)


def test_on_a_real_full_disk_the_message_survives_closing(tiny):
    """The journal and the locks hold no buffered bytes: closing them on a full disk
    raises nothing that would hide the message (the bug on 7d38153)."""
    r = briq("sweep", "ch4", "--set", "alpha=0.5,0.7,0.9", "--seeds", "4", "--episodes", "4",
             "--jobs", "1", "--quiet", "--json", str(tiny / "j.jsonl"))  # fmt: skip
    assert r.returncode == 74, r.stderr
    assert "goes on" in r.stderr and "briq: No space left" not in r.stderr
    r = briq("experiment", "ch4", "--seeds", "6", "--episodes", "8", "--jobs", "1",
             "--json", str(tiny / "ex.jsonl"))  # fmt: skip
    assert r.returncode == 74, r.stderr
    assert "cannot write the records" in r.stderr and "briq: No space left" not in r.stderr


def test_a_device_given_as_an_output_takes_no_lock_beside_it(tmp_path):
    """`--log /dev/stdout` (or /dev/null, /dev/full): a device is no file to clobber, and
    its folder is not briq's to write a lock into (a user could not, and would be refused)."""
    for dev in ("/dev/null", "/dev/full"):
        lock = Path(dev + ".lock")
        assert not lock.exists()
        r = briq("step", "--log", dev, "--append", input='{"type":"hello"}\n')
        assert r.returncode in (0, 74), r.stderr  # /dev/full: the log fails, the replies go on
        assert not lock.exists()
