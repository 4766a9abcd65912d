"""``check_shim``: does a shim talk to its controller as ``briq step``'s protocol asks?

The other way round from :func:`~briq.testing.check_controller`: the shim is run
against a scripted stand-in for ``briq step`` (``python -m
briq.testing._standin``, which answers with briq's own controller), twice:

1. **error reply**: line ``error_at`` gets an error reply; the controller exits
   cleanly (code 0) after replying to line ``exit_after``;
2. **controller exits**: the controller dies at line ``exit_after`` without a
   reply (code 1).

The promises (each a :class:`~briq.testing.CheckError` with its name):

- **valid lines**: every line is strict JSON, valid against the shipped schema, and
  taken by briq's controller (on the platform, time not going back, one robot id);
- **waits for each reply**: no line arrives before the reply to the one before;
- **handles error replies**: after one, the shim sends its next line or ends,
  without a traceback;
- **handles a controller exit**: the shim ends within ``timeout_s``, without a
  traceback, and (when the controller died) with a non-zero exit code.

The shim finds its controller on its command line: the token ``{controller}`` in
``command`` is replaced by the stand-in's command, or, without that token, the
stand-in's command is appended (``python examples/shim.py --`` then gets
``python -m briq.testing._standin ...``).
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from briq import codec
from briq.geometry.arena import Arena
from briq.testing import _schema
from briq.testing.controller import START, CheckError, as_argv
from briq.testing.strategies import check_task

VALID_LINES = "valid lines"
WAITS = "waits for each reply"
HANDLES_ERRORS = "handles error replies"
HANDLES_EXIT = "handles a controller exit"
RUNS_LONG_ENOUGH = "runs long enough to be checked"
SHIM_PROMISES = (VALID_LINES, WAITS, HANDLES_ERRORS, HANDLES_EXIT, RUNS_LONG_ENOUGH)

_TRACEBACK = "Traceback (most recent call last)"


@dataclass(frozen=True, slots=True)
class ShimReport:
    """What a passed check saw: lines sent and exit code in each scenario."""

    lines: tuple[int, int]
    exit_codes: tuple[int, int]


def _with_controller(shim: list[str], controller: list[str]) -> list[str]:
    if "{controller}" in shim:
        k = shim.index("{controller}")
        return [*shim[:k], *controller, *shim[k + 1 :]]
    return [*shim, *controller]


@dataclass(frozen=True, slots=True)
class _Run:
    events: list[dict[str, Any]]
    code: int | None
    stderr: str

    def lines(self) -> list[dict[str, Any]]:
        return [e for e in self.events if "line" in e]

    def exited(self) -> bool:
        return any(e.get("exited") or e.get("crashed") for e in self.events)


def _run(shim: list[str], standin: list[str], record: Path, timeout_s: float) -> _Run:
    argv = _with_controller(shim, [*standin, "--record", str(record)])
    with tempfile.TemporaryFile() as err:
        try:
            # A session of its own: a shim that hangs is stopped with its controller.
            proc = subprocess.Popen(
                argv,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=err,
                start_new_session=True,
            )
        except OSError as exc:
            raise CheckError(START, f"cannot run {argv[0]!r}: {exc.strerror or exc}") from None
        try:
            code: int | None = proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            code = None
        err.seek(0)
        stderr = err.read().decode("utf-8", "replace").strip()
    events = (
        [codec.loads(x) for x in record.read_text("utf-8").splitlines()] if record.exists() else []
    )
    return _Run(events, code, stderr)


def _tail(text: str, n: int = 600) -> str:
    return text[-n:]


def _judge_lines(run: _Run, scripted_error: int) -> None:
    for e in run.lines():
        raw = bytes.fromhex(e["line"])
        value, err = _schema.decode(raw)
        if err is None:
            err = _schema.message_problem(value)
        if err is None and e.get("refused"):
            err = f"briq's controller refused it: {e['refused']}"
        if err is not None and e["n"] != scripted_error:
            raise CheckError(VALID_LINES, err, e["n"], raw, _tail(run.stderr))
        if e.get("early"):
            raise CheckError(
                WAITS,
                f"line {e['n'] + 1} arrived before the reply to this line was written",
                e["n"],
                raw,
                _tail(run.stderr),
            )


def check_shim(
    command: str | Sequence[str],
    *,
    task: str = "ch4",
    arena: Arena | str | Path | None = None,
    error_at: int = 3,
    exit_after: int = 8,
    timeout_s: float = 30.0,
    delay_s: float = 0.02,
) -> ShimReport:
    """Run the shim ``command`` against a scripted controller and check how it talks to it.

    Args:
        command: the shim's command line (a list, or a string split like a shell);
            see the module docstring for where the controller's command goes.
        task: the task the stand-in runs (``"ch4"``).
        arena: the arena the stand-in runs on (a shipped name or a file; default
            ``maze_ch4``). An :class:`~briq.Arena` object cannot be passed to a process.
        error_at: the line that gets a scripted error reply (scenario 1).
        exit_after: the line at which the controller exits (both scenarios).
        timeout_s: the longest a scenario may take (the shim must end by then).
        delay_s: how long the stand-in waits before each reply, to catch a shim
            that writes its next line without waiting.

    Raises:
        CheckError: the first promise broken, with the line that broke it.
        ValueError: an unknown task, an empty command, ``error_at`` not before
            ``exit_after``.
    """
    if check_task(task) != "ch4":
        raise ValueError(f"task: check_shim's stand-in controller runs ch4 only, got {task!r}")
    if isinstance(arena, Arena):
        raise ValueError("arena: check_shim runs a process: pass a shipped name or a file path")
    if not (1 <= error_at < exit_after):
        raise ValueError(
            f"error_at, exit_after: expected 1 <= error_at < exit_after, got {error_at}, {exit_after}"
        )
    shim = as_argv(command)
    base = [sys.executable, "-m", "briq.testing._standin", "--mode", "ch4"]
    base += ["--arena", str(arena or "maze_ch4"), "--delay", str(delay_s)]
    with tempfile.TemporaryDirectory(prefix="briq-check-shim-") as tmp:
        first = _run(
            shim,
            [*base, "--error-at", str(error_at), "--exit-after", str(exit_after)],
            Path(tmp) / "error.jsonl",
            timeout_s,
        )
        code1 = _judge_error_scenario(first, error_at, exit_after, timeout_s)
        second = _run(
            shim,
            [*base, "--exit-after", str(exit_after), "--crash"],
            Path(tmp) / "exit.jsonl",
            timeout_s,
        )
        code2 = _judge_exit_scenario(second, exit_after, timeout_s)
    return ShimReport((len(first.lines()), len(second.lines())), (code1, code2))


def _hung(run: _Run, timeout_s: float, promise: str, what: str) -> CheckError:
    hint = ""
    if not run.exited():
        hint = f" (its last line was line {len(run.lines())}: is a line written but not flushed?)"
    return CheckError(
        promise,
        f"the shim was still running {timeout_s} s after it started; {what}{hint}",
        stderr=_tail(run.stderr),
    )


def _too_short(run: _Run, timeout_s: float, line: int, what: str, knob: str) -> CheckError:
    """The shim never reached the scripted line: that part of the check could not run."""
    n = len(run.lines())
    if run.code is None:
        return _hung(run, timeout_s, RUNS_LONG_ENOUGH, f"it sent {n} line(s)")
    return CheckError(
        RUNS_LONG_ENOUGH,
        f"the shim ended after {n} line(s) (exit code {run.code}), before line {line}, "
        f"{what}: let it run longer or lower {knob}",
        stderr=_tail(run.stderr),
    )


def _judge_error_scenario(run: _Run, error_at: int, exit_after: int, timeout_s: float) -> int:
    _judge_lines(run, error_at)
    n = len(run.lines())
    if n < error_at:
        raise _too_short(
            run, timeout_s, error_at, "which gets the scripted error reply", "error_at"
        )
    if _TRACEBACK in run.stderr:
        after = "the scripted error reply to" if n == error_at else "the controller exited after"
        which = error_at if n == error_at else exit_after
        promise = HANDLES_ERRORS if n == error_at else HANDLES_EXIT
        raise CheckError(
            promise,
            f"the shim crashed (a traceback) after {after} line {which}",
            stderr=_tail(run.stderr),
        )
    if run.code is None:
        if n == error_at:
            raise _hung(run, timeout_s, HANDLES_ERRORS, f"line {error_at} got an error reply")
        if run.exited():
            raise _hung(
                run, timeout_s, HANDLES_EXIT, f"the controller exited after line {exit_after}"
            )
        raise _hung(run, timeout_s, HANDLES_EXIT, f"it sent {n} line(s)")
    return run.code


def _judge_exit_scenario(run: _Run, exit_after: int, timeout_s: float) -> int:
    _judge_lines(run, 0)
    if not run.exited():
        raise _too_short(run, timeout_s, exit_after, "where the controller exits", "exit_after")
    if run.code is None:
        raise _hung(run, timeout_s, HANDLES_EXIT, f"the controller died at line {exit_after}")
    if _TRACEBACK in run.stderr:
        raise CheckError(
            HANDLES_EXIT,
            f"the shim crashed (a traceback) when the controller died at line {exit_after}",
            stderr=_tail(run.stderr),
        )
    if run.code == 0:
        raise CheckError(
            HANDLES_EXIT,
            f"the controller died at line {exit_after} (exit code 1) but the shim exited with 0, "
            "as if all had gone well",
            stderr=_tail(run.stderr),
        )
    return run.code
