"""#25 item 5, unbounded readers: `briq plot /dev/zero` grew to 1.6 GB and never ended.

Every reader of a user file now refuses what is no regular file (a FIFO is not waited
on, /dev/zero is not read), a line over 1 MiB (``briq.codec.MAX_LINE_BYTES``, as `briq
step`), and a file over its size limit (1 GiB for logs, records and sweep journals,
64 MiB for state files), naming the file and the limit, with exit 2 and nothing written.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from briq.cli.files import MAX_RECORDS_BYTES, LogError, SetupError, bounded_lines, json_lines
from briq.cli.statefile import MAX_STATE_BYTES
from briq.cli.sweep import read_journal
from briq.codec import MAX_LINE_BYTES
from briq.data import DataFileError

TIMEOUT_S = 20  # a reader that blocks or never ends fails here, not by hanging the suite
NOT_REGULAR = "not a regular file (a FIFO or a device may never end)"
LINE_LIMIT = "is longer than 1048576 bytes (1 MiB), the most briq reads in a line"
SWEEP = ["sweep", "ch4", "--set", "alpha=0.1", "--seeds", "1", "--episodes", "1", "--quiet"]


def briq(*args: str, cwd) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "briq.cli", *args], cwd=cwd, capture_output=True, text=True,
        timeout=TIMEOUT_S, stdin=subprocess.DEVNULL,
    )  # fmt: skip


def long_line_file(path) -> None:
    """A JSON line of 2 MiB: valid JSON, one line, twice the line limit."""
    path.write_bytes(b'{"type": "run", "pad": "' + b"x" * (2 * MAX_LINE_BYTES) + b'"}\n')


def assert_refused(r: subprocess.CompletedProcess[str], message: str, tmp_path) -> None:
    assert r.returncode == 2, r.stderr
    assert message in r.stderr
    assert "Traceback" not in r.stderr
    assert not list(tmp_path.glob("*.png"))


# ----------------------------------------------------------------------------- briq plot


def test_plot_of_dev_zero_ends_with_exit_2_naming_the_limit(tmp_path):
    r = briq("plot", "/dev/zero", "-o", str(tmp_path / "z"), cwd=tmp_path)
    assert_refused(r, f"/dev/zero: cannot read: {NOT_REGULAR}", tmp_path)


def test_plot_of_a_fifo_does_not_wait_for_a_writer(tmp_path):
    fifo = tmp_path / "log.jsonl"
    os.mkfifo(fifo)
    r = briq("plot", str(fifo), cwd=tmp_path)
    assert_refused(r, f"{fifo}: cannot read: {NOT_REGULAR}", tmp_path)


def test_plot_of_a_file_with_one_2_mib_line_names_the_line_limit(tmp_path):
    log = tmp_path / "log.jsonl"
    long_line_file(log)
    r = briq("plot", str(log), cwd=tmp_path)
    assert_refused(r, f"{log}: line 1 {LINE_LIMIT}", tmp_path)


def test_plot_names_the_line_over_the_limit_after_good_lines(tmp_path):
    log = tmp_path / "log.jsonl"
    log.write_bytes(b'{"type": "run"}\n\n' + b'{"a": "' + b"y" * (MAX_LINE_BYTES + 1) + b'"}')
    with pytest.raises(LogError, match=re.escape(f"{log}: line 3 {LINE_LIMIT}")):
        list(json_lines(str(log)))


def test_a_line_of_exactly_the_limit_is_read(tmp_path):
    log = tmp_path / "log.jsonl"
    pad = MAX_LINE_BYTES - len(b'{"a": ""}')
    log.write_bytes(b'{"a": "' + b"z" * pad + b'"}\n')
    [(where, value)] = list(json_lines(str(log)))
    assert where == f"{log}: line 1" and len(value["a"]) == pad


def test_a_log_over_the_size_limit_is_refused_before_it_is_read(tmp_path):
    log = tmp_path / "log.jsonl"
    with open(log, "wb") as fh:  # sparse: no disk used
        fh.truncate(MAX_RECORDS_BYTES + 1)
    r = briq("plot", str(log), cwd=tmp_path)
    assert_refused(
        r, f"{log}: larger than 1073741824 bytes (1 GiB), the most briq reads of a log", tmp_path
    )


def test_a_file_growing_past_the_limit_while_read_is_refused(tmp_path):
    log = tmp_path / "log.jsonl"
    log.write_bytes(b'{"a": 1}\n' * 100)
    with pytest.raises(DataFileError, match="larger than 500 bytes, the most briq reads of a log"):
        list(bounded_lines(str(log), limit=500))  # the size check at open passes a smaller file
    assert [n for n, _, _ in bounded_lines(str(log), limit=900)] == list(range(1, 101))


def test_bounded_lines_tells_a_last_line_without_its_newline(tmp_path):
    p = tmp_path / "j.jsonl"
    p.write_bytes(b"a\nb\n")
    assert [(raw, last) for _, raw, last in bounded_lines(str(p))] == [(b"a", False), (b"b", False)]
    p.write_bytes(b"a\nb")
    assert [(raw, last) for _, raw, last in bounded_lines(str(p))] == [(b"a", False), (b"b", True)]


# ----------------------------------------------------------------------------- briq state show


def test_state_show_of_dev_zero_ends_with_exit_2(tmp_path):
    r = briq("state", "show", "/dev/zero", cwd=tmp_path)
    assert_refused(r, f"state file /dev/zero is {NOT_REGULAR}", tmp_path)


def test_state_show_of_a_fifo_does_not_wait_for_a_writer(tmp_path):
    fifo = tmp_path / "s.json"
    os.mkfifo(fifo)
    r = briq("state", "show", str(fifo), cwd=tmp_path)
    assert_refused(r, f"state file {fifo} is {NOT_REGULAR}", tmp_path)


@pytest.mark.parametrize("command", [["state", "show"], ["step", "--state"], ["run", "--state"]])
def test_a_state_file_over_the_size_limit_names_the_limit(tmp_path, command):
    """Every reader of a state file (`briq state show`, and `briq step`/`briq run`
    resuming one) reads it through one bounded reader (cli/statefile.load_state)."""
    state = tmp_path / "s.json"
    with open(state, "wb") as fh:
        fh.truncate(MAX_STATE_BYTES + 1)
    before = os.stat(state)
    r = briq(*command, str(state), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert (f"state file {state}: larger than 67108864 bytes (64 MiB), the most briq reads "
            "of a state file") in r.stderr  # fmt: skip
    assert "Traceback" not in r.stderr
    after = os.stat(state)
    assert (after.st_size, after.st_mtime_ns) == (before.st_size, before.st_mtime_ns)


# ----------------------------------------------------------------------------- briq sweep --resume


def test_sweep_resume_of_a_fifo_does_not_wait_for_a_writer(tmp_path):
    fifo = tmp_path / "j.jsonl"
    os.mkfifo(fifo)
    r = briq(*SWEEP, "--resume", str(fifo), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert f"resume {fifo}: cannot write: not a regular file" in r.stderr
    assert "Traceback" not in r.stderr


def test_sweep_resume_of_a_journal_with_a_2_mib_line_names_the_line_limit(tmp_path):
    journal = tmp_path / "j.jsonl"
    long_line_file(journal)
    before = journal.read_bytes()
    r = briq(*SWEEP, "--resume", str(journal), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert f"briq sweep: resume {journal}: line 1 {LINE_LIMIT}" in r.stderr
    assert "Traceback" not in r.stderr
    assert journal.read_bytes() == before  # never replaced


def test_read_journal_refuses_a_fifo_itself(tmp_path):
    fifo = tmp_path / "j.jsonl"
    os.mkfifo(fifo)
    with pytest.raises(SetupError, match=re.escape(f"resume {fifo}: cannot read: {NOT_REGULAR}")):
        read_journal(str(fifo))


def test_read_journal_still_drops_a_last_line_cut_short_and_nothing_else(tmp_path):
    journal = tmp_path / "j.jsonl"
    journal.write_bytes(b'{"a": 1}\n{"a": 2}\n{"cut')
    assert read_journal(str(journal)) == [{"a": 1}, {"a": 2}]
    journal.write_bytes(b'{"a": 1}\n{"cut\n')
    with pytest.raises(SetupError, match="line 2 is not JSON"):
        read_journal(str(journal))
    assert read_journal(str(tmp_path / "none.jsonl")) is None
