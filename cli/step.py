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
from dataclasses import dataclass, replace
from pathlib import Path
from types import FrameType
from typing import IO, Any

import numpy as np

import briq
from briq import codec
from briq.cli.files import EX_TEMPFAIL, SetupError, build_config, open_log
from briq.cli.lines import iter_line_batches
from briq.cli.statefile import STATE_SCHEMA, StateFileError, StateLock, load_state, save_state
from briq.protocol import (
    BAD_MESSAGE,
    ControllerParams,
    ControllerState,
    decode_line,
    error_reply,
    handle,
    parse_message,
)

EX_OK, EX_SOFTWARE, EX_DATAERR = 0, 1, 65


@dataclass
class Session:
    """The mutable shell around the pure controller: what one process holds between lines."""

    params: ControllerParams
    state: ControllerState
    rng: np.random.Generator
    state_path: Path | None = None
    save_every: int = 1
    unsaved: int = 0
    bad: bool = False

    def snapshot(self) -> dict[str, Any]:
        ids = self.state.robot_ids
        return {
            "schema": STATE_SCHEMA,
            "briq": briq.__version__,
            "mode": self.params.mode,
            "seed": self.params.seed,
            "robot_ids": None if ids is None else list(ids),
            "rng": self.rng.bit_generator.state,
            "learner": briq.learner_to_dict(self.state.learner, self.params.config),
        }

    def save(self, force: bool = False) -> None:
        """Write the state if anything changed: always when forced, else every ``save_every`` updates."""
        if self.state_path is None or self.unsaved == 0:
            return
        if force or self.unsaved >= self.save_every:
            save_state(self.state_path, self.snapshot())
            self.unsaved = 0

    def update(self, state: ControllerState) -> None:
        """Take the controller's new state; it is saved when due."""
        if state is not self.state:
            self.state = state
            self.unsaved += 1

    def answer(self, raw: bytes) -> tuple[dict[str, Any], Any]:
        """One input line → (reply, what to log as input); a bad line raises a BAD_MESSAGE error."""
        obj = decode_line(raw)
        msg = parse_message(obj, self.params.n_robots)
        new, reply = handle(self.params, self.state, msg, self.rng)
        self.update(new)
        self.save(force=reply["type"] == "episode_end")  # an episode's end is always saved
        return reply, obj


def open_session(params: ControllerParams, state: Path | None, save_every: int) -> Session:
    """A fresh session, or the one saved in ``state`` (which must match mode and arena).

    A fresh session without a seed draws one from fresh entropy; it is reported in
    ``hello`` and saved, so that a run can be replayed.
    """
    saved = load_state(state) if state is not None else None
    if saved is None:
        seed = params.seed if params.seed is not None else int(np.random.SeedSequence().entropy)
        return Session(
            replace(params, seed=seed),
            ControllerState(briq.init_learner(params.config)),
            np.random.default_rng(seed),
            state_path=state,
            save_every=save_every,
        )
    if saved.get("mode") != params.mode:
        raise StateFileError(
            f"state file {state} was written by mode {saved.get('mode')!r}, not {params.mode!r}; "
            "it was left untouched"
        )
    try:
        learner = briq.learner_from_dict(saved.get("learner"), params.config)
    except briq.LearnerError as exc:
        raise StateFileError(f"state file {state}: {exc}; it was left untouched") from None
    rng = np.random.default_rng()
    try:
        rng.bit_generator.state = saved["rng"]
    except (KeyError, TypeError, ValueError) as exc:
        raise StateFileError(
            f"state file {state}: rng: not a PCG64 state ({exc}); it was left untouched"
        ) from None
    ids = saved.get("robot_ids")
    if ids is not None and not isinstance(ids, list):
        raise StateFileError(f"state file {state}: robot_ids must be a list or null, got {ids!r}")
    return Session(
        replace(params, seed=saved.get("seed")),
        ControllerState(learner, None if ids is None else tuple(ids)),
        rng,
        state_path=state,
        save_every=save_every,
    )


def lock_state(path: Path) -> StateLock:
    """Take the state file's lock; another process holding it is a SetupError (exit 75)."""
    lock = StateLock(path)
    try:
        lock.acquire()
    except StateFileError as exc:
        raise SetupError(str(exc), EX_TEMPFAIL) from None
    return lock


def start_session(
    params: ControllerParams, state: str | None, save_every: int
) -> tuple[Session, StateLock | None]:
    """Lock and open the state file (created at once, so a crash keeps the seed), or none."""
    path = Path(state) if state else None
    lock = lock_state(path) if path is not None else None
    try:
        session = open_session(params, path, save_every)
        if path is not None and not path.exists():
            save_state(path, session.snapshot())
    except StateFileError as exc:
        if lock is not None:
            lock.release()
        raise SetupError(str(exc)) from None
    except OSError as exc:
        if lock is not None:
            lock.release()
        raise SetupError(f"state file {path}: cannot write: {exc.strerror or exc}") from None
    return session, lock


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


class _Stop(Exception):
    def __init__(self, code: int) -> None:
        self.code = code


def _on_signal(signum: int, frame: FrameType | None) -> None:
    raise _Stop(128 + signum)


def _encode(reply: dict[str, Any]) -> bytes:
    return codec.dumps(reply).encode("utf-8") + b"\n"


def _answer_line(
    session: Session,
    raw: bytes,
    n: int,
    log_fh: IO[str] | None,
    stdout: IO[bytes],
    unsent: list[bytes],
    stderr: IO[str],
) -> dict[str, Any]:
    """Answer line ``n``: queue its reply (a bad line's error reply too) and log it."""
    logged_in: Any = None
    try:
        reply, logged_in = session.answer(raw)
    except BAD_MESSAGE as exc:
        session.bad = True
        reply = error_reply(n, str(exc))
        _flush(stdout, unsent)  # earlier replies go out before the stderr line
        stderr.write(f"briq step: line {n}: {exc}\n")
        stderr.flush()
    unsent.append(_encode(reply))
    if log_fh is not None:
        if logged_in is None:
            logged_in = raw.decode("utf-8", "replace")[:1000]
        log_fh.write(codec.dumps({"line": n, "in": logged_in, "out": reply}) + "\n")
        log_fh.flush()
    return reply


def run(
    *,
    mode: str,
    arena: str,
    rulebase: str,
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
) -> int:
    """The whole `briq step` process; returns the exit code.

    A bad line gets an error reply and changes nothing. An internal error (a bug of
    briq's) still writes every reply already computed, then an error reply for the
    line it happened on and one line on stderr, and exits 1.
    """
    lock: StateLock | None = None
    log_fh: IO[str] | None = None
    session: Session | None = None
    unsent: list[bytes] = []  # replies computed but not yet written
    code = EX_OK
    old_handlers = {}
    try:
        if mode == "ch6":  # chapter 6 (#14): its own session, the same loop
            from briq.cli.step_ch6 import start_ch6_session

            session, lock = start_ch6_session(
                arena=arena, config_file=config_file, seed=seed, state=state,
                save_every=save_every, explain=explain, lock_state=lock_state,
            )  # fmt: skip
        else:
            config = build_config(mode, arena, rulebase, config_file)
            session, lock = start_session(
                ControllerParams(mode, config, seed, explain), state, save_every
            )
        if log is not None:
            log_fh = open_log(log)
        for sig in (signal.SIGTERM, signal.SIGINT):
            old_handlers[sig] = signal.signal(sig, _on_signal)
        n = 0
        stop_now = False
        for batch in iter_line_batches(stdin):
            for raw in batch:
                n += 1
                try:
                    reply = _answer_line(session, raw, n, log_fh, stdout, unsent, stderr)
                except Exception as exc:  # briq's own bug: answer what was answered, then stop
                    unsent.append(_encode(error_reply(n, f"internal error: {type(exc).__name__}")))
                    _flush(stdout, unsent)
                    if debug:
                        traceback.print_exc(file=stderr)
                    stderr.write(
                        f"briq step: line {n}: internal error: {type(exc).__name__}: {exc}"
                        " (run with --debug for details)\n"
                    )
                    code = EX_SOFTWARE
                    stop_now = True
                    break
                if reply["type"] == "error" and on_error == "stop":
                    stop_now = True
                    break
                if len(unsent) >= FLUSH_LINES:
                    _flush(stdout, unsent)
            _flush(stdout, unsent)  # before the next read, which may block
            if stop_now:
                break
        if code == EX_OK:
            code = EX_DATAERR if session.bad else EX_OK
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
        code = EX_DATAERR if session is not None and session.bad else EX_OK
    finally:
        for sig, h in old_handlers.items():
            signal.signal(sig, h)
        try:
            if session is not None:
                session.save(force=True)
        finally:
            if log_fh is not None:
                log_fh.close()
            if lock is not None:
                lock.release()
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
