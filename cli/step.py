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
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import FrameType
from typing import IO, Any, TypeVar

import numpy as np

from briq import codec
from briq.cli.files import EX_TEMPFAIL, SetupError, build_config, open_log
from briq.cli.lines import iter_line_batches
from briq.cli.options import MAX_SEED
from briq.cli.statefile import (
    StateFileError,
    StateLock,
    StateLocked,
    check_links,
    load_state,
    save_state,
)
from briq.protocol import (
    BAD_MESSAGE,
    ControllerParams,
    ControllerState,
    brain_from_dict,
    brain_to_dict,
    decode_line,
    error_reply,
    handle,
    init_brain,
    parse_message,
)
from briq.protocol.state import StateError, resume, state_dict

EX_OK, EX_SOFTWARE, EX_DATAERR, EX_IOERR = 0, 1, 65, 74


S = TypeVar("S", bound="Session")


class StateNotSaved(Exception):
    """A save failed; the session is back at its last saved state. The message says why."""


@dataclass
class Session:
    """The mutable shell around the pure controller: what one process holds between lines.

    ``saved`` and ``saved_rng`` are what the state file holds (with ``--state``): a
    failed save brings the session back to them, so that the brain never runs ahead
    of its file.
    """

    params: ControllerParams
    state: ControllerState
    rng: np.random.Generator
    state_path: Path | None = None
    save_every: int = 1
    unsaved: int = 0
    bad: bool = False
    io_failed: bool = False
    saved: ControllerState = field(init=False)
    saved_rng: dict[str, Any] = field(init=False)

    def __post_init__(self) -> None:
        self.mark_saved()

    def mark_saved(self) -> None:
        self.saved, self.saved_rng, self.unsaved = self.state, self.rng.bit_generator.state, 0

    def snapshot(self) -> dict[str, Any]:
        """What the state file holds (:func:`briq.protocol.state.state_dict`)."""
        s = self.state
        learner = brain_to_dict(s.learner, self.params.config)
        return state_dict(
            self.params.mode, self.params.seed, s.robot_ids, s.updates, self.rng, learner
        )

    def save(self, force: bool = False) -> None:
        """Write the state if anything changed: always when forced, else every ``save_every`` updates.

        Raises:
            StateNotSaved: the write failed; the session is back at its last saved state.
        """
        if self.state_path is None or self.unsaved == 0:
            return
        if force or self.unsaved >= self.save_every:
            try:
                save_state(self.state_path, self.snapshot())
            except OSError as exc:
                self.io_failed = True
                self.state, self.unsaved = self.saved, 0
                self.rng.bit_generator.state = self.saved_rng
                raise StateNotSaved(
                    f"state not saved: {self.state_path}: {exc.strerror or exc}; the learner is "
                    f"back at its last saved state (update {self.state.updates})"
                ) from None
            self.mark_saved()

    @property
    def saved_updates(self) -> int | None:
        """The update count the state file holds, or None without ``--state``."""
        return None if self.state_path is None else self.saved.updates

    def forced(self: S, forced: bool) -> S:
        """With ``--force-config`` the options overrode the file: it takes them at the next save."""
        if forced:
            self.unsaved = 1
        return self

    def update(self, state: ControllerState) -> None:
        """Take the controller's new state; it is saved when due."""
        if state is not self.state:
            self.state = state
            self.unsaved += 1

    def stamp(self, reply: dict[str, Any]) -> dict[str, Any]:
        """Add what the state file holds (``saved_updates``) to a reply, with ``--state``."""
        if self.state_path is not None:
            reply["saved_updates"] = self.saved_updates
        return reply

    def respond(self, obj: Any) -> tuple[Any, dict[str, Any]]:
        """A decoded line → (the controller's new state, its reply): the mode's pure ``handle``."""
        msg = parse_message(obj, self.params.n_robots)
        return handle(self.params, self.state, msg, self.rng)

    def answer(self, raw: bytes) -> tuple[dict[str, Any], Any]:
        """One input line → (reply, what to log as input); a bad line raises a BAD_MESSAGE
        error, a failed save :class:`StateNotSaved`."""
        obj = decode_line(raw)
        new, reply = self.respond(obj)
        if reply["type"] == "hello":
            reply["seed"] = _seed_out(reply["seed"])
        self.update(new)
        self.save(force=reply["type"] == "episode_end")  # an episode's end is always saved
        return self.stamp(reply), obj


def fresh_seed() -> int:
    """A seed from fresh entropy, below 2^53."""
    return int(np.random.SeedSequence().entropy) % (MAX_SEED + 1)


def _seed_out(seed: int | None) -> int | str | None:
    """A seed as a reply carries it: an int up to :data:`MAX_SEED`, else (a state saved
    by an older briq) its decimal string."""
    return seed if seed is None or seed <= MAX_SEED else str(seed)


def open_session(
    params: ControllerParams, state: Path | None, save_every: int, force_config: bool = False
) -> Session:
    """A fresh session, or the one saved in ``state``, checked by the one state-file rule
    (:func:`briq.protocol.state.resume`; a rule base other than the saved one is this
    mode's own conflict).

    A fresh session without a seed draws one from fresh entropy; it is reported in
    ``hello`` and saved, so that a run can be replayed.
    """
    saved = load_state(state) if state is not None else None
    if saved is None:
        seed = params.seed if params.seed is not None else fresh_seed()
        return Session(
            replace(params, seed=seed),
            ControllerState(init_brain(params.config)),
            np.random.default_rng(seed),
            state_path=state,
            save_every=save_every,
        )
    learned = saved.get("learner")
    their_rb = learned.get("rulebase") if isinstance(learned, dict) else None
    ours = params.config.task.rulebase.name
    conflicts = [] if their_rb == ours else [
        f"rule base: the state learned with {their_rb!r}, the option gives {ours!r}"
    ]  # fmt: skip
    r = resume(
        saved, name=f"state file {state}", mode=params.mode, seed=params.seed,
        n_robots=params.n_robots, learner_from=lambda s: brain_from_dict(s.get("learner"), params.config),
        conflicts=conflicts, force_config=force_config,
    )  # fmt: skip
    session = Session(
        replace(params, seed=r.seed),
        ControllerState(r.learner, r.robot_ids, r.updates),
        r.rng,
        state_path=state,
        save_every=save_every,
    )
    return session.forced(r.forced)


def lock_state(path: Path) -> StateLock:
    """Take the state file's lock: held by another process is exit 75, unusable exit 2
    (a state that is no regular file is refused before a lock file is made beside it)."""
    lock = StateLock(path)
    try:
        check_links(path)
        lock.acquire()
    except StateLocked as exc:
        raise SetupError(str(exc), EX_TEMPFAIL) from None
    except StateFileError as exc:
        raise SetupError(str(exc)) from None
    return lock


def start_session(
    params: ControllerParams, state: str | None, save_every: int, force_config: bool = False
) -> tuple[Session, StateLock | None]:
    """Lock and open the state file (created at once, so a crash keeps the seed), or none.

    ``--state ''`` is refused: an empty name would silently run without persistence.
    """
    return open_locked(lambda path: open_session(params, path, save_every, force_config), state)


def open_locked(
    opener: Callable[[Path | None], S], state: str | None
) -> tuple[S, StateLock | None]:
    """Lock the state file, open the session (``opener``) and save a new state at once."""
    path = state_path(state)
    lock = lock_state(path) if path is not None else None
    with state_setup(lock, path):
        session = opener(path)
        if path is not None and not path.exists():
            save_state(path, session.snapshot())
    return session, lock


def state_path(state: str | None) -> Path | None:
    """``--state`` as a path; ``--state ''`` is refused (it would silently run without one)."""
    if state is not None and not state.strip():
        raise SetupError("--state: expected a file name, got an empty string")
    return Path(state) if state is not None else None


@contextlib.contextmanager
def state_setup(lock: StateLock | None, path: Path | None) -> Iterator[None]:
    """Open a locked state file: its links checked, its problems a SetupError (lock released)."""
    try:
        if path is not None:
            check_links(path)
        yield
    except (StateFileError, StateError) as exc:
        if lock is not None:
            lock.release()
        raise SetupError(str(exc)) from None
    except OSError as exc:
        if lock is not None:
            lock.release()
        raise SetupError(f"state file {path}: cannot write: {exc.strerror or exc}") from None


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
    try:
        if mode == "ch6":  # chapter 6 (#14): its own session, the same loop
            from briq.cli.step_ch6 import start_ch6_session

            session, lock = start_ch6_session(
                arena=arena, config_file=config_file, seed=seed, state=state,
                save_every=save_every, explain=explain, force_config=force_config,
            )  # fmt: skip
        else:
            config = build_config(mode, arena, rulebase, config_file)
            session, lock = start_session(
                ControllerParams(mode, config, seed, explain), state, save_every, force_config
            )
        if log is not None:
            log_file = Log(open_log(log, append), log, stderr)
        for sig in (signal.SIGTERM, signal.SIGINT):
            old_handlers[sig] = signal.signal(sig, _on_signal)
        n = 0
        stop_now = False
        for batch in iter_line_batches(stdin):
            for raw in batch:
                n += 1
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
