"""#25 item 1: a signal never turns a computed reply into an internal error.

`briq step` fed a stream from a file and stopped by SIGTERM or SIGINT at a random
moment exits 143 or 130, writes every reply it computed (whole lines, none an internal
error), and the state it saved is never ahead of the replies: the last reply's
``updates`` is the saved state's. On 7d38153 the per-line ``except Exception`` caught
the signal's exception, raised inside the save's ``os.fsync``, and answered
``internal error: _Stop`` with the update already saved.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from briq.cli.statefile import load_state

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_protocol.py"


N = 1200


@functools.cache
def stream(mode: str) -> bytes:
    """``N`` lines the simulator sends mode ``mode`` (benchmarks/bench_protocol.py's)."""
    spec = importlib.util.spec_from_file_location("bench_protocol", BENCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return b"".join(mod.stream(mode, N))


@pytest.mark.parametrize("mode", ["ch4", "ch5", "ch6"])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["TERM", "INT"])
def test_a_signal_stops_briq_step_with_every_reply_written_and_no_update_ahead(tmp_path, mode, sig):
    lines = tmp_path / "in.jsonl"
    lines.write_bytes(stream(mode))
    state, out = tmp_path / "s.json", tmp_path / "out.jsonl"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    with lines.open("rb") as fin, out.open("wb") as fout:
        p = subprocess.Popen(
            [sys.executable, "-m", "briq.cli", "step", "--mode", mode, "--seed", "1",
             "--state", str(state)],
            stdin=fin, stdout=fout, stderr=subprocess.PIPE, env=env,
        )  # fmt: skip
        deadline = time.monotonic() + 60
        while out.stat().st_size < 2000 and time.monotonic() < deadline:  # answering lines
            time.sleep(0.01)
        time.sleep(random.Random(f"{mode}{sig}").uniform(0.0, 0.3))
        p.send_signal(sig)
        code = p.wait(60)
        err = p.stderr.read().decode()
    assert code == 128 + sig, err
    data = out.read_bytes()
    assert data.endswith(b"\n")  # no half a reply
    replies = [json.loads(x) for x in data.splitlines()]
    assert 1 < len(replies) < N  # it was stopped in the middle
    assert not [r for r in replies if r["type"] == "error"], err
    assert "internal error" not in err
    assert load_state(state)["updates"] == replies[-1]["updates"]
