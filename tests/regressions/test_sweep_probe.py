"""What the hostile probe of `briq sweep` found (#15), each pinned by a test."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from briq import sweeps
from briq.cli.main import cli
from briq.cli.statefile import StateLock

BASE = ["sweep", "ch4", "--set", "insect.follow_speed_mm_s=15,30", "--seeds", "2", "--episodes",
        "1", "--quiet", "--seed", "4"]  # fmt: skip
A = [*BASE, "--jobs", "1"]


def invoke(*args: str) -> Any:
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def ref(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    out = tmp_path_factory.mktemp("ref") / "ref.jsonl"
    assert invoke(*A, "--json", str(out)).exit_code == 0
    return out.read_bytes()


def _refused(args: list[str], path: Path, message: str, code: int = 2) -> None:
    before = path.read_bytes() if path.exists() else None
    r = invoke(*args)
    assert r.exit_code == code, r.output
    assert message in r.output
    assert (path.read_bytes() if path.exists() else None) == before  # left as it was


def test_resume_refuses_records_of_another_base_config(ref: bytes, tmp_path: Path) -> None:
    """H1: the records of a run under another --config were mixed in silently."""
    cfg = tmp_path / "cfg.toml"
    cfg.write_text("alpha = 0.9\nepsilon = 0.5\n")
    other = tmp_path / "other.jsonl"
    assert invoke(*A, "--config", str(cfg), "--json", str(other)).exit_code == 0
    half = tmp_path / "half.jsonl"
    half.write_bytes(b"".join(other.read_bytes().splitlines(keepends=True)[:2]))
    _refused([*A, "--resume", str(half)], half, "record 1 was written by another sweep")
    _refused([*A, "--resume", str(other)], other, "record 1 was written by another sweep")
    both = tmp_path / "both.jsonl"
    both.write_bytes(ref)
    _refused(
        [*A, "--config", str(cfg), "--resume", str(both)], both, "was written by another sweep"
    )


def test_resume_never_takes_a_stranger_for_a_torn_journal(tmp_path: Path) -> None:
    """H2: one line of anything, without a newline, was dropped as 'cut short' and the
    file replaced."""
    for data in (b"my precious notes, no newline at end", b"\x00\xff\xfe" * 10):
        notes = tmp_path / "notes.txt"
        notes.write_bytes(data)
        _refused([*A, "--resume", str(notes)], notes, "line 1 is not JSON")


def test_json_to_dev_stdout_is_refused_by_experiment_too(tmp_path: Path) -> None:
    """H3: /dev/stdout redirected to a file resolved to that file, which the atomic
    replace unlinked: the table and the records were lost with exit 0."""
    out = tmp_path / "so.txt"
    with out.open("w") as fh:
        r = subprocess.run([sys.executable, "-m", "briq.cli", "experiment", "ch4", "--seeds", "1",
                            "--episodes", "1", "--json", "/dev/stdout"], stdout=fh,
                           stderr=subprocess.PIPE, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 2
    assert "json /dev/stdout: cannot write: a device or process file" in r.stderr


def test_dev_stdout_through_dotdot_or_a_link_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Review of H3's fix: ``../../dev/stdout`` and a link to /dev/stdout got through."""
    monkeypatch.chdir(tmp_path)
    link = tmp_path / "out.jsonl"
    link.symlink_to("/dev/stdout")
    hop = tmp_path / "hop.jsonl"
    hop.symlink_to(link)
    ups = "../" * len(tmp_path.parts) + "dev/stdout"
    for name in (ups, str(link), str(hop)):
        r = invoke(*A, "--json", name)
        assert r.exit_code == 2, (name, r.output)
        assert "cannot write: a device or process file" in r.output
    assert link.is_symlink() and hop.is_symlink()


@pytest.mark.parametrize("name", ["insect.reactivity_sd_insect", "insect.reactivity_sd_day"])
def test_huge_reactivity_spread_is_refused_up_front(name: str) -> None:
    """H4: exp() of a draw overflowed in the run (exit 1, internal error)."""
    r = invoke("sweep", "ch4", "--set", f"{name}=1e9", "--seeds", "1", "--episodes", "1", "--quiet")
    assert r.exit_code == 2
    assert f"{name} must be in [0, 10]" in r.output


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("outcome", "banana", "record 1: outcome must be one of success, failure, aborted"),
        ("outcome", None, "record 1: outcome must be a str, got null"),
        ("iterations", "x", 'record 1: iterations must be an int, got "x"'),
        ("iterations", 1.5, "record 1: iterations must be an int, got 1.5"),
        ("lap_s", 12, "record 1: lap_s must be a float, got 12"),
        ("reactivity", "1", 'record 1: reactivity must be a float, got "1"'),
        ("insect", 0, "record 1: insect must be >= 1"),
    ],
)
def test_resume_checks_each_records_fields(
    ref: bytes, tmp_path: Path, field: str, value: Any, message: str
) -> None:
    """H5: an edited record was accepted (or crashed the summary with exit 1)."""
    lines = ref.splitlines(keepends=True)
    rec = json.loads(lines[0])
    rec[field] = value
    f = tmp_path / "edited.jsonl"
    f.write_bytes(b"".join([json.dumps(rec, separators=(",", ":")).encode() + b"\n", *lines[1:]]))
    _refused([*A, "--resume", str(f)], f, message)


def _server(reply: bytes | None) -> tuple[socket.socket, int]:
    """A local TCP server that answers every connection with ``reply`` (None: silence)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()

    def serve() -> None:
        conns = []
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            conns.append(c)
            if reply is not None:
                c.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    return srv, srv.getsockname()[1]


@pytest.mark.parametrize(
    "reply", [None, b"HTTP/1.1 400 Bad Request\r\n\r\n" * 4], ids=["silent", "http"]
)
def test_a_scheduler_that_is_not_one_exits_2_in_time(reply: bytes | None, tmp_path: Path) -> None:
    """H6: a peer that is no Dask scheduler gave MemoryError (exit 1), or a hang."""
    if not os.environ.get("CI"):
        pytest.importorskip("distributed")
    srv, port = _server(reply)
    try:
        t = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "briq.cli", *BASE, "--executor", "dask",
                            "--scheduler", f"tcp://127.0.0.1:{port}"],
                           capture_output=True, text=True, timeout=120)  # fmt: skip
        took = time.monotonic() - t
    finally:
        srv.close()
    assert r.returncode == 2, r.stderr
    assert f"--scheduler tcp://127.0.0.1:{port}: " in r.stderr
    assert "internal error" not in r.stderr
    assert took < 60


def test_an_unusable_protocol_exits_2() -> None:
    """H7: ucx:// raised a TypeError (exit 1)."""
    if not os.environ.get("CI"):
        pytest.importorskip("distributed")
    r = invoke(*BASE, "--executor", "dask", "--scheduler", "ucx://127.0.0.1:1")
    assert r.exit_code == 2, r.output
    assert "--scheduler ucx://127.0.0.1:1: cannot connect to a Dask scheduler" in r.output


def test_another_episodes_count_is_refused_even_when_short_is_last(tmp_path: Path) -> None:
    """M1: a file whose only pair was 'short' (another --episodes) was dropped silently."""
    one = tmp_path / "one.jsonl"
    args = [
        "sweep",
        "ch4",
        "--set",
        "insect.follow_speed_mm_s=15",
        "--seeds",
        "1",
        "--jobs",
        "1",
        "--quiet",
    ]
    assert invoke(*args, "--episodes", "1", "--json", str(one)).exit_code == 0
    _refused([*args, "--episodes", "3", "--resume", str(one)], one, "was written by another sweep")
    _refused([*args, "--episodes", "1", "--mode", "ch4", "--mode", "ch4-simple", "--resume", str(one)],
             one, "was written by another sweep")  # fmt: skip


# M2 (SIGTERM ended the sweep with no word): tests/cli/test_sweep_cli.py, test_an_interrupted_sweep_loses_nothing[sigterm-pool].


def test_two_sweeps_on_one_file_are_refused(tmp_path: Path) -> None:
    """M12: two sweeps on one --json file both exited 0, one's records lost."""
    out = tmp_path / "busy.jsonl"
    lock = StateLock(out, "json file", "briq sweep", "x")
    lock.acquire()
    try:
        r = invoke(*A, "--json", str(out))
    finally:
        lock.release()
    assert r.exit_code == 75, r.output
    assert f"json file {out} is in use by briq sweep pid {os.getpid()}" in r.output


def test_resume_of_a_missing_file_says_so(tmp_path: Path) -> None:
    """L5: a typo in --resume silently started from scratch."""
    f = tmp_path / "typo.jsonl"
    r = invoke(*A, "--resume", str(f))
    assert r.exit_code == 0
    assert f"4 tasks to run ({f} does not exist yet)" in r.output


def test_resume_messages_name_resume(tmp_path: Path) -> None:
    """L4: --resume's problems were reported as --json's."""
    f = tmp_path / "bad.jsonl"
    f.write_bytes(b"[1]\n")
    r = invoke(*A, "--resume", str(f))
    assert (
        r.exit_code == 2
        and f"briq sweep: resume {f}: record 1: not a record of this sweep" in r.output
    )


# ----------------------------------------------------------------------------- the API


def test_api_modes_as_a_string_and_numpy_values() -> None:
    """M13: modes="ch4" was read letter by letter; numpy scalars stayed numpy in records."""
    with pytest.raises(
        sweeps.SweepError, match="modes must be a list of mode names, got the string 'ch4'"
    ):
        sweeps.plan_sweep("ch4", {"standoff_mm": [230]}, modes="ch4")  # type: ignore[arg-type]
    plan = sweeps.plan_sweep("ch4", {"standoff_mm": np.array([200.0, 230.0])}, seeds=1, episodes=1)
    assert [type(v) for v in plan.axes[0].values] == [float, float]
    assert plan.cells[0].label == "standoff_mm=200.0"
    for bad, message in (
        (None, "axes must be"),
        ("x", "axes must be"),
        ([("a", [1])], "a list of Axis"),
    ):
        with pytest.raises(sweeps.SweepError, match=message):
            sweeps.plan_sweep("ch4", bad)  # type: ignore[arg-type]
    with pytest.raises(sweeps.SweepError, match="parameter name must be a string, got 3"):
        sweeps.plan_sweep("ch4", {3: [1]})  # type: ignore[dict-item]
    with pytest.raises(sweeps.SweepError, match="configs must map modes to LearnerConfig"):
        sweeps.plan_sweep("ch4", {"standoff_mm": [230]}, configs={"ch4": None})  # type: ignore[dict-item]
    with pytest.raises(sweeps.SweepError, match=r"seed must be an integer in \[0, 2\^53\)"):
        sweeps.plan_sweep("ch4", {"standoff_mm": [230]}, seed=2**64)


def test_a_huge_grid_is_refused_before_it_is_built() -> None:
    """M11: 100^4 cells were built before the size check (minutes)."""
    axes = {
        f"insect.{k}": list(range(1, 101))
        for k in ("walk_speed_mm_s", "c_half", "p_ignore", "antenna_mm")
    }
    t = time.monotonic()
    with pytest.raises(sweeps.SweepError, match="100000000 cells x 20 seeds is more than"):
        sweeps.plan_sweep("ch4", axes)
    assert time.monotonic() - t < 5


def test_minus_zero_is_not_zero_on_resume() -> None:
    """L6: -0.0 and 0.0 counted as the same value, so a resumed file's bytes differed."""
    plan = sweeps.plan_sweep("ch4", {"standoff_mm": [230.0]}, seeds=1, episodes=1)
    recs = list(sweeps.run_sweep(plan).records)
    with pytest.raises(sweeps.SweepError, match=r"cell 0 has standoff_mm=230\.0 in this sweep"):
        sweeps.finished(plan, [{**recs[0], "standoff_mm": 230}])
    plan0 = sweeps.plan_sweep("ch4", {"insect.arrive_mm": [0.0]}, seeds=1, episodes=1)
    rec = {**sweeps.run_sweep(plan0).records[0]}
    with pytest.raises(
        sweeps.SweepError, match=r"insect\.arrive_mm=0\.0 in this sweep, the record -0\.0"
    ):
        sweeps.finished(plan0, [{**rec, "insect.arrive_mm": -0.0}])


def test_a_key_mismatch_names_the_key() -> None:
    """M7: both key lists were cut to 70 characters, so they looked the same."""
    plan = sweeps.plan_sweep("ch4", {"standoff_mm": [230]}, seeds=1, episodes=1)
    rec = sweeps.run_sweep(plan).records[0]
    less = {k: v for k, v in rec.items() if k != "reactivity"}
    with pytest.raises(
        sweeps.SweepError, match="record 1: not a record of this sweep: no reactivity"
    ):
        sweeps.finished(plan, [less])
    with pytest.raises(sweeps.SweepError, match="unknown note"):
        sweeps.finished(plan, [{**rec, "note": 1}])
