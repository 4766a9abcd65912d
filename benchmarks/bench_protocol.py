"""`briq step` in lock-step over real pipes, per mode, against a trivial echo process (#22).

    python benchmarks/bench_protocol.py                          # about a minute
    python benchmarks/bench_protocol.py --lines 300 --rounds 5 --importtime
    python benchmarks/bench_protocol.py --profile ch6            # where one line's time goes
    python benchmarks/bench_protocol.py --json                   # the results as one JSON object

Lock-step is what a hardware shim does: write one line, wait for its reply, write the
next. Each mode's controller (``--python -m briq.cli.main step --mode MODE --seed 1``,
importing briq from this checkout) gets a realistic stream, built before any clock
starts by the simulator's own functions: for ``ch4``, ``ch4-simple``, ``ch5`` and
``ch5-noshare`` the protocol messages that the simulator's loop
(:func:`briq.sim.run_episodes`) sends to the in-process controller of that mode and
seed, so the child sees the lines of a real ``briq sim`` session; for ``ch6`` the
messages the same loop sends on chapter 6's camera stage (a sighting carries the contour
:func:`briq.sim.camera.render_contour` draws, 72 points, rounded to µm as a camera
program would send them; an ``episode_end`` where the simulator starts a new episode).
A stream starts with ``hello``; its first ``--warmup`` lines are answered untimed, the
next ``--lines`` are timed one by one (``time.perf_counter_ns`` from the write to the
reply's newline). The floor is a bare Python echo filter (one ``readline``, one
``write`` and ``flush`` per line) on the same pipes, fed chapter 4's lines.

Every round starts a fresh child per mode and one echo child and runs them one after
another, the order rotated from round to round, so that the machine's load falls on
all alike; the table pools the rounds. Its ch6 rows split the stream: the lines that
carry a contour (the target's "ch6 with a contour") and the others (searches, the
shim's ``episode_end``). ``replies`` says whether every line got exactly one reply of a
valid type (``hello``, ``actions``, ``search``, ``episode_end``), none an ``error``.

Targets of #22, judged on the *gross* medians (the round trip as the shim sees it),
because the issue's own figures are gross (198, 328, 639 µs: 1.0, 1.66, 3.2 x ch4):
ch4 <= 200 µs, ch5 <= 1.5 x ch4, ch6 with a contour <= 2 x ch4. The net column (the
median minus the echo's) and the net ratio are printed beside them: they are what
briq itself costs, and what an optimisation moves.

Start-up: the wall time of ``briq --version`` (the CLI imported, nothing set up) and of
``briq step --mode ch4`` answering one ``hello`` (a controller set up too) against
``python -c "import numpy, click"``, medians of ``--startup-runs`` interleaved runs;
target <= 1.3 x for both. ``--importtime`` adds the ten imports of
``python -X importtime -c "import briq.cli.main"`` with the largest cumulative time.
Byte-code caching matters for start-up (compiling briq's sources costs about 100 ms):
the children run without PYTHONDONTWRITEBYTECODE, and every start-up case is run once
untimed first, so briq's modules are compiled to ``__pycache__`` (git-ignored), as pip
compiles them at an installation and as numpy's and click's already are.

``--profile MODE`` runs that mode's in-process path of a line (decode, parse, handle,
encode: the session ``briq step`` holds, its ``answer`` and the reply's encoding) in
this process under cProfile, over the stream's timed lines after the warm-up (for
ch6 only the lines with a contour are profiled; the others are answered unprofiled),
and prints the top entries by cumulative time, per line.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import io
import json
import os
import pstats
import statistics
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parents[1]
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))  # the checkout's briq, also for the stream builders

MODES = ("ch4", "ch4-simple", "ch5", "ch5-noshare", "ch6")
SEED = 1
VALID = frozenset({"hello", "actions", "search", "episode_end"})
ECHO = (
    "import sys\n"
    "r, w = sys.stdin.buffer, sys.stdout.buffer\n"
    "for line in r:\n"
    "    w.write(line)\n"
    "    w.flush()\n"
)
# mode row -> (what the target compares, the bound); "ch4" is absolute (µs), others x ch4
TARGETS = {"ch4": ("us", 200.0), "ch5": ("x", 1.5), "ch6 contour": ("x", 2.0)}
STARTUP_TARGET = 1.3


def child_env() -> dict[str, str]:
    """The children import this checkout's briq; PYTHONUNBUFFERED is removed, so a reply
    reaches the shim only because briq flushes it, and PYTHONDONTWRITEBYTECODE, so that
    briq's byte code is cached as in an installation."""
    drop = ("PYTHONUNBUFFERED", "PYTHONDONTWRITEBYTECODE")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(HERE), env.get("PYTHONPATH")) if p)
    return env


def briq_argv(python: str, *args: str) -> list[str]:
    return [python, "-m", "briq.cli.main", *args]


# ---------------------------------------------------------------- streams


class _Enough(Exception):
    """Raised inside the simulator's loop once the stream is long enough."""


def _encode(obj: Any) -> bytes:
    from briq import codec

    return codec.dumps(obj).encode("utf-8") + b"\n"


def sim_lines(mode: str, n: int, seed: int = SEED) -> list[bytes]:
    """``hello`` and the first ``n - 1`` messages the simulator's loop sends to mode
    ``mode``'s in-process controller seeded ``seed`` (what ``briq sim`` would send)."""
    import numpy as np

    from briq.chapters import controller_params
    from briq.experiments import mode_sim_params
    from briq.protocol import Controller, ControllerState, message_to_dict
    from briq.sim import ArenaStage, run_episodes, sim_rng

    params = controller_params(mode, seed=seed)
    config = params.config
    inner = Controller(params, np.random.default_rng(seed))
    lines = [_encode({"type": "hello", "id": "h1"})]

    class Recorder:
        def respond(self, state: Any, message: Any) -> tuple[Any, dict[str, Any]]:
            if len(lines) >= n:
                raise _Enough
            lines.append(_encode(message_to_dict(message)))
            return inner.respond(state, message)

    start = ControllerState(params.chapter.init(config))
    with contextlib.suppress(_Enough):
        run_episodes(
            Recorder(),
            start,
            ArenaStage(config.task.arena, mode_sim_params(mode)),
            10**6,
            sim_rng(seed, 0),
        )
    return lines


def ch6_lines(n: int, seed: int = SEED) -> list[bytes]:
    """``hello`` and the first ``n - 1`` lines a chapter-6 shim on the simulator sends: an
    observation per decision (every sighting with its rendered contour), an
    ``episode_end`` where the simulator starts a new episode."""
    import numpy as np

    from briq.chapters import controller_params
    from briq.protocol import Controller, ControllerState
    from briq.sim import run_episodes
    from briq.tasks.ch6 import Ch6ObservationMsg

    params = controller_params("ch6", seed=seed)
    inner = Controller(params, np.random.default_rng(seed))
    lines = [_encode({"type": "hello", "id": "h1"})]

    class Recorder:  # every message the loop sends, as a shim would write it
        def respond(self, state: Any, message: Any) -> Any:
            if len(lines) >= n:
                raise _Enough
            if isinstance(message, Ch6ObservationMsg):
                s = message.observation.sighting
                if s is not None and s.contour is not None:  # as the golden transcript rounds
                    rounded = tuple((round(x, 3), round(y, 3)) for x, y in s.contour)
                    obs = message.observation._replace(sighting=s._replace(contour=rounded))
                    message = message._replace(observation=obs)
                message = message._replace(id=f"o{len(lines)}")
            lines.append(_encode(params.chapter.encode(params.config, message)))
            return inner.respond(state, message)

    stage = params.chapter.stage(params.config, None)
    start = ControllerState(params.chapter.init(params.config))
    with contextlib.suppress(_Enough):
        run_episodes(
            Recorder(), start, stage, None, np.random.default_rng(seed + 1), iterations=10**6
        )
    return lines


def stream(mode: str, n: int) -> list[bytes]:
    return ch6_lines(n) if mode == "ch6" else sim_lines(mode, n)


def has_contour(line: bytes) -> bool:
    return b'"contour"' in line


# ---------------------------------------------------------------- lock-step


def _reply(fd: int, buf: bytearray) -> bytes:
    """One line from ``fd`` (its rest kept in ``buf``); b"" at the end."""
    while True:
        k = buf.find(b"\n")
        if k >= 0:
            line = bytes(buf[: k + 1])
            del buf[: k + 1]
            return line
        data = os.read(fd, 1 << 16)
        if not data:
            return b""
        buf += data


def lockstep(argv: list[str], lines: list[bytes], warmup: int) -> tuple[list[int], list[bytes]]:
    """Round trips (ns) of ``lines[warmup:]`` through the filter ``argv``, and every reply."""
    p = subprocess.Popen(
        argv,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        env=child_env(),
        bufsize=0,
    )
    if p.stdin is None or p.stdout is None:  # unreachable: Popen(PIPE) sets both
        raise RuntimeError("no pipes")
    wfd, rfd = p.stdin.fileno(), p.stdout.fileno()
    buf = bytearray()
    times, replies = [], []
    clock = time.perf_counter_ns
    try:
        for i, line in enumerate(lines):
            t0 = clock()
            os.write(wfd, line)
            reply = _reply(rfd, buf)
            t1 = clock()
            if not reply:
                break
            replies.append(reply)
            if i >= warmup:
                times.append(t1 - t0)
    finally:
        p.stdin.close()
        p.wait()
        p.stdout.close()
    return times, replies


def check_replies(replies: list[bytes], n_lines: int) -> dict[str, Any]:
    """What came back: the count per reply type, and the problems (an error, a type
    outside the protocol's, a line without a reply)."""
    kinds: Counter[str] = Counter()
    problems = []
    for i, r in enumerate(replies):
        try:
            kind = json.loads(r).get("type")
        except (ValueError, AttributeError):
            kind = "not JSON"
        kinds[str(kind)] += 1
        if kind not in VALID:
            problems.append(f"line {i + 1}: {r[:200].decode('utf-8', 'replace').strip()}")
    if len(replies) != n_lines:
        problems.append(f"{n_lines} lines, {len(replies)} replies")
    return {"types": dict(kinds), "problems": problems}


def us(ns: Iterable[int]) -> list[float]:
    return [v / 1000.0 for v in ns]


def p90(values: list[float]) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, round(0.9 * (len(s) - 1)))]


def run_rounds(python: str, modes: list[str], lines: int, rounds: int, warmup: int) -> dict:
    streams = {m: stream(m, warmup + lines) for m in modes}
    echo_lines = streams.get("ch4") or sim_lines("ch4", warmup + lines)
    names = [*modes, "echo"]
    times: dict[str, list[float]] = {"echo": []}
    checks: dict[str, list[dict[str, Any]]] = {m: [] for m in modes}
    for m in modes:
        if m == "ch6":
            times["ch6 contour"], times["ch6 other"] = [], []
        else:
            times[m] = []
    for r in range(rounds):
        k = r % len(names)
        for name in names[k:] + names[:k]:
            if name == "echo":
                t, _ = lockstep([python, "-c", ECHO], echo_lines, warmup)
                times["echo"] += us(t)
                continue
            argv = briq_argv(python, "step", "--mode", name, "--seed", str(SEED))
            t, replies = lockstep(argv, streams[name], warmup)
            checks[name].append(check_replies(replies, len(streams[name])))
            if name == "ch6":
                timed = streams[name][warmup : warmup + len(t)]
                for line, v in zip(timed, us(t), strict=True):
                    times["ch6 contour" if has_contour(line) else "ch6 other"].append(v)
            else:
                times[name] += us(t)
    return {"times": times, "checks": checks}


def summarise(times: dict[str, list[float]], checks: dict[str, list[dict]]) -> list[dict]:
    med = {k: statistics.median(v) for k, v in times.items() if v}
    echo, ch4 = med.get("echo"), med.get("ch4")
    rows = []
    for name, v in times.items():
        if not v:
            continue
        m = med[name]
        net = m - echo if echo is not None else None
        gross_x = m / ch4 if ch4 else None
        net_x = None
        if name != "echo" and ch4 and echo is not None and ch4 > echo:
            net_x = net / (ch4 - echo)
        target = TARGETS.get(name)
        met = None
        if target is not None:
            kind, bound = target
            value = m if kind == "us" else gross_x
            met = value is not None and value <= bound
        mode = name.split(" ")[0]
        problems = [p for c in checks.get(mode, []) for p in c["problems"]]
        types: Counter[str] = Counter()
        for c in checks.get(mode, []):
            types.update(c["types"])
        rows.append(
            {
                "row": name,
                "n": len(v),
                "median_us": m,
                "p90_us": p90(v),
                "net_us": net,
                "ratio_gross": gross_x,
                "ratio_net": net_x,
                "target": None
                if target is None
                else f"<= {target[1]:g}{' µs' if target[0] == 'us' else ' x ch4'}",
                "met": met,
                "reply_types": dict(types),
                "problems": problems[:5],
                "replies_ok": None if name == "echo" else not problems,
            }
        )
    return rows


# ---------------------------------------------------------------- start-up


def startup(python: str, runs: int) -> dict[str, Any]:
    """Median wall times (ms) of the interpreter with numpy and click, ``briq --version`` and
    ``briq step --mode ch4`` answering one hello, run in turn ``runs`` times."""
    hello = b'{"type": "hello"}\n'
    cases = {
        "python -c 'import numpy, click'": ([python, "-c", "import numpy, click"], b""),
        "briq --version": (briq_argv(python, "--version"), b""),
        "briq step --mode ch4 (one hello)": (
            briq_argv(python, "step", "--mode", "ch4", "--seed", "1"),
            hello,
        ),
    }
    got: dict[str, list[float]] = {k: [] for k in cases}
    for argv, data in cases.values():  # untimed: the byte code cached, the files in memory
        subprocess.run(argv, input=data, capture_output=True, env=child_env(), check=True)
    for _ in range(runs):
        for name, (argv, data) in cases.items():
            t0 = time.perf_counter()
            out = subprocess.run(argv, input=data, capture_output=True, env=child_env(), check=True)
            got[name].append((time.perf_counter() - t0) * 1e3)
            if data and b'"hello"' not in out.stdout:
                raise RuntimeError(f"{argv}: no hello reply: {out.stdout[:200]!r}")
    meds = {k: statistics.median(v) for k, v in got.items()}
    base = meds["python -c 'import numpy, click'"]
    return {k: {"median_ms": v, "ratio": v / base} for k, v in meds.items()}


def import_times(python: str, top: int = 10) -> list[dict[str, Any]]:
    """The ``top`` imports of ``import briq.cli.main`` by cumulative time (-X importtime)."""
    out = subprocess.run(
        [python, "-X", "importtime", "-c", "import briq.cli.main"],
        capture_output=True,
        text=True,
        env=child_env(),
        check=True,
    )
    rows = []
    for line in out.stderr.splitlines():
        if not line.startswith("import time:") or "[us]" in line:
            continue
        self_us, cum_us, name = line[len("import time:") :].split("|")
        depth = (len(name) - len(name.lstrip()) - 1) // 2  # -X importtime indents by nesting
        rows.append(
            {
                "module": name.strip(),
                "depth": depth,
                "self_us": int(self_us),
                "cumulative_us": int(cum_us),
            }
        )
    return sorted(rows, key=lambda r: -r["cumulative_us"])[:top]


# ---------------------------------------------------------------- profile


def in_process_session(mode: str) -> Any:
    """The session ``briq step --mode MODE --seed 1`` holds (no state file)."""
    from briq.cli.chapters import configure
    from briq.cli.session import start_session

    return start_session(configure(mode, seed=SEED), None, 1)[0]


def profile(mode: str, lines: int, warmup: int, top: int = 25) -> tuple[str, int]:
    """cProfile of one line's in-process path (decode, parse, handle, encode); the report
    and the number of lines profiled."""
    data = stream(mode, warmup + lines)
    session = in_process_session(mode)
    prof = cProfile.Profile()
    profiled = 0
    for i, line in enumerate(data):
        raw = line.rstrip(b"\n")
        on = i >= warmup and (mode != "ch6" or has_contour(line))
        if on:
            prof.enable()
        reply, _ = session.answer(raw)
        _encode(reply)
        if on:
            prof.disable()
            profiled += 1
        if reply["type"] not in VALID:
            raise RuntimeError(f"{mode} line {i + 1}: {reply}")
    st = pstats.Stats(prof)
    entries = []
    for (filename, lineno, name), (_, ncalls, tt, ct, _) in st.stats.items():
        where = filename
        for root in (str(HERE) + os.sep, sys.prefix + os.sep):
            where = where.replace(root, "")
        entries.append((ct, tt, ncalls, f"{where}:{lineno}({name})"))
    entries.sort(reverse=True)
    out = io.StringIO()
    out.write(f"cProfile, mode {mode}: {profiled} lines profiled; µs per line\n")
    out.write(f"{'cumulative':>10} {'own':>8} {'calls/line':>10}  function\n")
    for ct, tt, ncalls, where in entries[:top]:
        out.write(
            f"{1e6 * ct / profiled:>10.1f} {1e6 * tt / profiled:>8.1f} "
            f"{ncalls / profiled:>10.1f}  {where}\n"
        )
    return out.getvalue(), profiled


# ---------------------------------------------------------------- output


def _f(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def print_table(rows: list[dict]) -> None:
    head = [
        "mode",
        "n",
        "median µs",
        "p90 µs",
        "- echo µs",
        "x ch4 net",
        "x ch4 gross",
        "target",
        "met",
        "replies",
    ]
    table = [head]
    for r in rows:
        met = "-" if r["met"] is None else ("met" if r["met"] else "MISSED")
        ok = "-" if r["replies_ok"] is None else ("ok" if r["replies_ok"] else "BAD")
        table.append(
            [
                r["row"],
                str(r["n"]),
                _f(r["median_us"], ".0f"),
                _f(r["p90_us"], ".0f"),
                _f(r["net_us"], ".0f"),
                _f(r["ratio_net"], ".2f"),
                _f(r["ratio_gross"], ".2f"),
                r["target"] or "-",
                met,
                ok,
            ]
        )
    widths = [max(len(t[i]) for t in table) for i in range(len(head))]
    for t in table:
        print(
            "  ".join(
                c.ljust(w) if i in (0, 7) else c.rjust(w)
                for i, (c, w) in enumerate(zip(t, widths, strict=True))
            )
        )
    for r in rows:
        for p in r["problems"]:
            print(f"  {r['row']}: {p}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lines", type=int, default=1000, help="timed lines per mode and round")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=50, help="untimed lines first (hello included)")
    ap.add_argument("--python", default=sys.executable, help="interpreter of the children")
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--startup-runs", type=int, default=9)
    ap.add_argument("--importtime", action="store_true", help="the top 10 imports of the CLI")
    ap.add_argument("--profile", choices=MODES, help="cProfile one mode's in-process path")
    ap.add_argument("--json", action="store_true", help="print the results as one JSON object")
    args = ap.parse_args(argv)
    if min(args.lines, args.rounds, args.warmup, args.startup_runs) < 1:
        ap.error("--lines, --rounds, --warmup and --startup-runs must be at least 1")
    if args.profile:
        text, _ = profile(args.profile, args.lines, args.warmup)
        print(text, end="")
        return 0
    modes = [m for m in args.modes.split(",") if m]
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        ap.error(f"--modes: unknown {', '.join(unknown)} (expected some of {', '.join(MODES)})")
    res = run_rounds(args.python, modes, args.lines, args.rounds, args.warmup)
    rows = summarise(res["times"], res["checks"])
    up = startup(args.python, args.startup_runs)
    imports = import_times(args.python) if args.importtime else None
    version = subprocess.run(
        [args.python, "-c", "import sys, numpy; print(sys.version.split()[0], numpy.__version__)"],
        capture_output=True,
        text=True,
        env=child_env(),
        check=True,
    ).stdout.split()
    if args.json:
        print(
            json.dumps(
                {
                    "python": version[0],
                    "numpy": version[1],
                    "lines": args.lines,
                    "rounds": args.rounds,
                    "warmup": args.warmup,
                    "rows": rows,
                    "startup": up,
                    "imports": imports,
                }
            )
        )
        return 0
    print(
        f"lock-step round trips: python {version[0]}, numpy {version[1]}, {os.cpu_count()} CPUs, "
        f"{args.rounds} rounds x {args.lines} lines (+{args.warmup} warm-up), targets on gross medians"
    )
    print_table(rows)
    print()
    print(f"start-up, median of {args.startup_runs} runs (target <= {STARTUP_TARGET:g} x)")
    for name, v in up.items():
        met = (
            ""
            if name.startswith("python")
            else ("  met" if v["ratio"] <= STARTUP_TARGET else "  MISSED")
        )
        print(f"  {name:<36} {v['median_ms']:>7.1f} ms  {v['ratio']:.2f} x{met}")
    if imports:
        print()
        print("python -X importtime -c 'import briq.cli.main': top 10 by cumulative time")
        print(f"  {'cumulative':>10}  {'own':>7}  module (indented by nesting)")
        for r in imports:
            print(
                f"  {r['cumulative_us'] / 1e3:>7.1f} ms  {r['self_us'] / 1e3:>4.1f} ms  "
                f"{'  ' * r['depth']}{r['module']}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
