"""#25 item 9: Ctrl-C or SIGTERM on a sweep with a process pool ends it now, in one line,
with no orphan; a sweep killed with -9 takes its workers with it.

On 7d38153 the pool joined its running tasks first (up to a whole task, 27 s for ch5),
each worker printed its KeyboardInterrupt traceback on a terminal's Ctrl-C, and the
workers of a parent killed with -9 went on alone. The timeouts below are liveness
bounds, a small part of one task's time (a task here is 60 episodes of chapter 5):
a sweep that waited for its running tasks would miss them.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ARGS = ["sweep", "ch5", "--set", "robot.react_s=3,6", "--seeds", "2", "--episodes", "60",
        "--jobs", "2", "--quiet"]  # fmt: skip


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return (
        Path(f"/proc/{pid}").exists()
        and "Z" not in Path(f"/proc/{pid}/stat").read_text().split()[2]
    )


def _started(tmp_path: Path) -> tuple[subprocess.Popen[str], list[int]]:
    journal = tmp_path / "j.jsonl"
    p = subprocess.Popen([sys.executable, "-m", "briq.cli", *ARGS, "--json", str(journal)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(_children(p.pid)) < 2:
        time.sleep(0.05)
    time.sleep(1.0)  # the workers are inside their first tasks
    kids = _children(p.pid)
    assert len(kids) >= 2, "the pool did not start"
    return p, kids


def _gone(pids: list[int], within: float) -> list[int]:
    deadline = time.monotonic() + within
    while time.monotonic() < deadline and any(_alive(k) for k in pids):
        time.sleep(0.05)
    return [k for k in pids if _alive(k)]


@pytest.mark.skipif(not Path("/proc").exists(), reason="reads /proc for the workers")
@pytest.mark.parametrize(("sig", "code", "word", "group"),
                         [(signal.SIGINT, 130, "interrupted", True),
                          (signal.SIGTERM, 143, "terminated", False)],
                         ids=["ctrl-c-to-the-group", "sigterm"])  # fmt: skip
def test_a_signal_ends_a_pool_sweep_now_in_one_line(tmp_path, sig, code, word, group):
    p, kids = _started(tmp_path)
    if group:
        os.killpg(p.pid, sig)  # a terminal's Ctrl-C reaches every process of the group
    else:
        p.send_signal(sig)
    _, err = p.communicate(timeout=8)  # a running task alone takes longer
    assert p.returncode == code, err
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"briq sweep: {word} after"), err
    assert _gone(kids, 5) == []


@pytest.mark.skipif(not Path("/proc").exists(), reason="reads /proc for the workers")
def test_the_workers_die_with_a_sweep_killed_with_minus_9(tmp_path):
    p, kids = _started(tmp_path)
    p.kill()
    p.wait(10)
    assert _gone(kids, 5) == []  # not orphans computing for nobody
