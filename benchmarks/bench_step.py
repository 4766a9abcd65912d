"""`briq step` through real pipes: streamed throughput, lock-step round trip, saving cost,
start-up time and memory over a long stream.

Run:  python benchmarks/bench_step.py            (about two minutes)
      python benchmarks/bench_step.py --lines 1000000   (memory over a 10^6-line stream)

Byte-code caching matters for start-up: run it once with PYTHONDONTWRITEBYTECODE unset
so that briq's modules are compiled, as they are in any normal installation.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time

START_X, START_Y = 1695.8333333333333, 1406.25


def observation(k: int) -> bytes:
    return (
        json.dumps(
            {
                "type": "observation",
                "t": 10.0 * k,
                "insect": {"x": START_X - (k % 50) * 2.0, "y": START_Y, "heading": 180.0},
                "robots": [{"id": "r1", "x": 2000.0, "y": 1600.0}],
            }
        )
        + "\n"
    ).encode()


END = b'{"type": "episode_end", "result": "aborted"}\n'


def stream_lines(n: int):
    for k in range(n):
        yield observation(k) if k % 51 != 50 else END


def cmd(*extra: str) -> list[str]:
    return [sys.executable, "-m", "briq.cli", "step", "--seed", "1", *extra]


def env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}


def spawn(argv: list[str], bufsize: int = -1) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        argv,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        env=env(),
        bufsize=bufsize,
    )


def _peak_rss_kb(pid: int) -> int:
    """VmHWM of a live process (Linux): its own peak, not the parent's image it was forked from."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return -1


def streamed(n: int, *extra: str) -> tuple[float, int]:
    """Lines per second with the whole input written as fast as the pipe takes it; peak RSS (kB)."""
    p = spawn(cmd(*extra))
    data = b"".join(stream_lines(n))  # before the clock starts: briq is measured, not json.dumps
    count = [0]
    done = threading.Event()

    def drain() -> None:
        for _ in p.stdout:
            count[0] += 1
            if count[0] == n:
                done.set()
        done.set()

    th = threading.Thread(target=drain)
    th.start()
    t0 = time.perf_counter()
    for i in range(0, len(data), 1 << 16):
        p.stdin.write(data[i : i + (1 << 16)])
    p.stdin.flush()
    done.wait()
    dt = time.perf_counter() - t0
    rss = _peak_rss_kb(p.pid)  # read while briq still runs (it waits for more input)
    p.stdin.close()
    th.join()
    p.wait()
    assert count[0] == n, (count[0], n)
    return n / dt, rss


def _readline(fh) -> bytes:
    buf = b""
    while not buf.endswith(b"\n"):
        chunk = os.read(fh.fileno(), 65536)
        if not chunk:
            break
        buf += chunk
    return buf


def _roundtrips(argv: list[str], n: int) -> list[float]:
    """Round-trip times (s) of a filter: write one line, wait for its reply, then the next."""
    p = spawn(argv, bufsize=0)
    times = []
    for line in stream_lines(n):
        t0 = time.perf_counter()
        p.stdin.write(line)
        _readline(p.stdout)
        times.append(time.perf_counter() - t0)
    p.stdin.close()
    p.wait()
    return times


def lockstep(n: int, *extra: str) -> list[float]:
    """`briq step` in lock-step."""
    return _roundtrips(cmd(*extra), n)


def echo_lockstep(n: int) -> list[float]:
    """The floor: a bare Python echo filter, in lock-step."""
    code = "import sys\nfor l in sys.stdin.buffer:\n    sys.stdout.buffer.write(l); sys.stdout.buffer.flush()"
    return _roundtrips([sys.executable, "-c", code], n)


def startup(reps: int = 7) -> tuple[float, float]:
    def best(argv: list[str]) -> float:
        b = 1e9
        for _ in range(reps):
            t0 = time.perf_counter()
            subprocess.run(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, env=env())
            b = min(b, time.perf_counter() - t0)
        return b

    return best([sys.executable, "-c", "import numpy, click"]), best(cmd())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lines", type=int, default=100_000, help="streamed lines (default 100000)")
    args = ap.parse_args()
    rate, rss = streamed(args.lines)
    rate_small, rss_small = streamed(args.lines // 10)
    ls = lockstep(5000)
    echo = echo_lockstep(5000)
    with tempfile.TemporaryDirectory() as d:
        st = lockstep(1000, "--state", os.path.join(d, "s.json"))
        st10 = lockstep(1000, "--state", os.path.join(d, "t.json"), "--save-every", "10")
    base, ours = startup()
    med = statistics.median
    print(f"{'measure':<46} {'value':>14}")
    print(
        f"{'streamed, no --state (' + format(args.lines, ',') + ' lines)':<46} {rate:>10,.0f} l/s"
    )
    print(
        f"{'peak RSS at ' + format(args.lines // 10, ',') + ' / ' + format(args.lines, ',') + ' lines':<46} "
        f"{rss_small / 1024:>6.1f} / {rss / 1024:.1f} MB"
    )
    print(f"{'lock-step round trip, median, no --state':<46} {med(ls) * 1e6:>11.0f} us")
    print(
        f"{'bare Python echo filter, lock-step median':<46} {med(echo) * 1e6:>11.0f} us  ({1 / med(echo):,.0f}/s)"
    )
    print(f"{'lock-step with --state (fsync every step)':<46} {med(st) * 1e6:>11.0f} us")
    print(f"{'lock-step with --state --save-every 10':<46} {med(st10) * 1e6:>11.0f} us")
    print(f"{'start-up: python -c import numpy, click':<46} {base * 1e3:>11.0f} ms")
    print(f"{'start-up: briq step < /dev/null':<46} {ours * 1e3:>11.0f} ms  ({ours / base:.2f} x)")
    _ = rate_small


if __name__ == "__main__":
    main()
