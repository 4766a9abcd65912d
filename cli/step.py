"""`briq step`: the JSON-lines controller a hardware shim talks to (docs/protocol.md).

The process holds the only state (a :class:`Session`) and does the I/O: read the
lines of one batch → decode and parse each (``briq.protocol``, pure) → ``handle``
(pure) → encode the reply → write the batch's replies at once and flush. The
session saves the state file after updates (``--save-every``), at every
episode's end and at exit.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import traceback
from types import FrameType
from typing import IO, Any

from briq import codec
from briq.cli.chapters import configure
from briq.cli.files import SetupError, culprit, distinct_outputs, hold_output, open_log
from briq.cli.lines import iter_line_batches
from briq.cli.session import Session, StateNotSaved, start_session
from briq.cli.statefile import StateLock
from briq.protocol import BAD_MESSAGE, error_reply

EX_OK, EX_SOFTWARE, EX_DATAERR, EX_IOERR = 0, 1, 65, 74


FLUSH_LINES = 32
"""Replies are written when the lines read together have all been answered, and at
least every this many lines: one ``write`` per batch instead of one per line. A
lock-step shim sends one line at a time, so each reply is written at once."""


def _flush(stdout: IO[bytes], unsent: list[bytes]) -> None:
    """Write and flush the replies not yet written (emptied first: a signal during the
    write can then never make a reply go out twice)."""
    if unsent:
        data = b"".join(unsent)
        unsent.clear()
        stdout.write(data)
    stdout.flush()


def _silence(stdout: IO[bytes]) -> None:
    """The shim went away: point stdout at /dev/null, so that the exit's flush is quiet."""
    with contextlib.suppress(OSError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, stdout.fileno())


class _Stop(BaseException):
    """SIGTERM or SIGINT: stop with exit code 128 + the signal. Not an ``Exception``, so
    that the per-line ``except Exception`` (briq's own bug) never takes it (#25)."""

    def __init__(self, code: int) -> None:
        self.code = code


class _Signals:
    """SIGTERM and SIGINT while `briq step` runs (#25).

    While it waits (reading a line, writing replies) a signal stops it at once. While
    it answers a line (the learner's update, the state's save, the log), the signal is
    kept until that line's reply is queued: the reply is then written and the process
    stops, so the saved state is never ahead of the replies the shim got. A second
    signal while one is kept stops at once.
    """

    def __init__(self) -> None:
        self.busy = False
        self.pending: int | None = None

    def handler(self, signum: int, frame: FrameType | None) -> None:
        if self.busy and self.pending is None:
            self.pending = 128 + signum
            return
        raise _Stop(self.pending or 128 + signum)

    def check(self) -> None:
        """Stop now if a signal came while the last line was answered."""
        if self.pending is not None:
            raise _Stop(self.pending)

    def flush(self, stdout: IO[bytes], unsent: list[bytes]) -> None:
        """:func:`_flush`, a first signal kept until the write is whole (no half a reply)."""
        self.busy = True
        try:
            _flush(stdout, unsent)
        finally:
            self.busy = False
        self.check()


def _encode(reply: dict[str, Any]) -> bytes:
    return codec.dumps(reply).encode("utf-8") + b"\n"


class Log:
    """The ``--log`` file: one JSON line per line answered. A failed write (a full disk)
    is said once on stderr and ends the logging; the replies go on (exit 74 at the end)."""

    def __init__(self, fh: IO[str], path: str, stderr: IO[str]) -> None:
        self.fh: IO[str] | None = fh
        self.path, self.stderr = path, stderr
        self.failed = False

    def write(self, obj: dict[str, Any]) -> None:
        if self.fh is None:
            return
        try:
            self.fh.write(codec.dumps(obj) + "\n")
            self.fh.flush()
        except OSError as exc:
            self.failed = True
            self.stderr.write(
                f"briq step: log {self.path}: cannot write: {exc.strerror or exc}; "
                "logging stopped, the replies go on\n"
            )
            self.stderr.flush()
            self.close()

    def close(self) -> None:
        if self.fh is not None:
            fh, self.fh = self.fh, None
            with contextlib.suppress(OSError):
                fh.close()


def _answer_line(
    session: Session,
    raw: bytes,
    n: int,
    log: Log | None,
    stdout: IO[bytes],
    unsent: list[bytes],
    stderr: IO[str],
) -> dict[str, Any]:
    """Answer line ``n``: queue its reply (a bad line's or a failed save's error reply too)
    and log it."""
    logged_in: Any = None
    try:
        reply, logged_in = session.answer(raw)
    except (*BAD_MESSAGE, StateNotSaved) as exc:
        if isinstance(exc, StateNotSaved):
            logged_in = codec.loads(raw)  # it was read: only the save failed
        else:
            session.bad = True
        reply = session.stamp(error_reply(n, str(exc), session.state.updates))
        _flush(stdout, unsent)  # earlier replies go out before the stderr line
        stderr.write(f"briq step: line {n}: {exc}\n")
        stderr.flush()
    unsent.append(_encode(reply))
    if log is not None:
        if logged_in is None:
            logged_in = raw.decode("utf-8", "replace")[:1000]
        log.write({"line": n, "in": logged_in, "out": reply})
    return reply


def run(
    *,
    mode: str,
    arena: str | None,
    rulebase: str | None,
    config_file: str | None,
    seed: int | None,
    state: str | None,
    save_every: int,
    log: str | None,
    explain: bool,
    on_error: str,
    stdin: IO[bytes],
    stdout: IO[bytes],
    stderr: IO[str],
    debug: bool = False,
    append: bool = False,
    force_config: bool = False,
) -> int:
    """The whole `briq step` process; returns the exit code.

    A bad line gets an error reply and changes nothing; so does a line whose update
    could not be saved (the learner goes back to its last saved state). An internal
    error (a bug of briq's) still writes every reply already computed, then an
    error reply for the line it happened on and one line on stderr, and exits 1.
    Exit codes, the first that applies: 1 a bug, 130/143 a signal, 74 a failed
    save, log or stdout write, 65 a bad line, else 0.
    """
    lock: StateLock | None = None
    log_file: Log | None = None
    session: Session | None = None
    unsent: list[bytes] = []  # replies computed but not yet written
    code = EX_OK
    old_handlers = {}
    outputs = contextlib.ExitStack()  # the locks of the outputs beside the state
    try:
        params = configure(
            mode, arena=arena, rulebase=rulebase, config_file=config_file, explain=explain,
            seed=seed,
        )  # fmt: skip
        distinct_outputs({"--state": state, "--log": log})
        session, lock = start_session(params, state, save_every, force_config)
        if log is not None:
            hold_output(outputs, log, "log", "briq step")
            log_file = Log(open_log(log, append), log, stderr)
        signals = _Signals()
        for sig in (signal.SIGTERM, signal.SIGINT):
            old_handlers[sig] = signal.signal(sig, signals.handler)
        n = 0
        stop_now = False
        for batch in iter_line_batches(stdin):
            for raw in batch:
                n += 1
                signals.busy = True
                try:
                    reply = _answer_line(session, raw, n, log_file, stdout, unsent, stderr)
                except OSError:
                    raise  # stdout refused a write: below
                except Exception as exc:  # briq's own bug: answer what was answered, then stop
                    unsent.append(_encode(error_reply(n, f"internal error: {type(exc).__name__}")))
                    _flush(stdout, unsent)
                    if debug:
                        traceback.print_exc(file=stderr)
                    stderr.write(
                        f"briq step: line {n}: internal error{culprit(exc)}: {type(exc).__name__}: {exc}"
                        " (run with --debug for details)\n"
                    )
                    code = EX_SOFTWARE
                    stop_now = True
                    break
                finally:
                    signals.busy = False
                signals.check()  # a signal during the line: its reply is queued, now stop
                if reply["type"] == "error" and on_error == "stop":
                    stop_now = True
                    break
                if len(unsent) >= FLUSH_LINES:
                    signals.flush(stdout, unsent)
            signals.flush(stdout, unsent)  # before the next read, which may block
            if stop_now:
                break
    except SetupError as exc:
        stderr.write(f"briq step: {exc}\n")
        return exc.code
    except _Stop as stop:
        code = stop.code
        try:
            _flush(stdout, unsent)  # replies already computed still reach the shim
        except OSError:
            _silence(stdout)
    except BrokenPipeError:
        _silence(stdout)  # the shim went away: save (below) and end quietly
    except OSError as exc:  # stdout refused a write (a full disk, /dev/full)
        _silence(stdout)
        stderr.write(f"briq step: stdout: cannot write: {exc.strerror or exc}; stopped\n")
        code = EX_IOERR
    finally:
        for sig, h in old_handlers.items():
            signal.signal(sig, h)
        try:
            if session is not None:
                try:
                    session.save(force=True)
                except StateNotSaved as exc:
                    stderr.write(f"briq step: at exit: {exc}\n")
        finally:
            if log_file is not None:
                log_file.close()
            outputs.close()
            if lock is not None:
                lock.release()
    if code == EX_OK and session is not None:
        failed = session.io_failed or (log_file is not None and log_file.failed)
        code = EX_IOERR if failed else EX_DATAERR if session.bad else EX_OK
    return code


def main_step(**kwargs: Any) -> None:
    """Entry from click: real stdio, exit with the code (2 if stdin or stdout is closed)."""
    for name in ("stdin", "stdout"):
        if getattr(sys, name) is None:
            sys.stderr.write(f"briq step: {name} is closed: nothing to read or to answer\n")
            sys.exit(2)
    debug = "--debug" in sys.argv[1:]
    code = run(
        stdin=sys.stdin.buffer, stdout=sys.stdout.buffer, stderr=sys.stderr, debug=debug, **kwargs
    )
    sys.exit(code)
