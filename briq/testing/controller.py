"""``check_controller``: does a command keep the promises of ``briq step``'s protocol?

Like Gymnasium's ``check_env``: it runs the command over real pipes, feeds it
generated lines (valid observations, ``hello``, ``episode_end`` and bad lines
from :func:`briq.testing.strategies.protocol_lines`), one at a time, and raises
:class:`CheckError` naming the first promise broken and the line that broke it.
The promises (docs/protocol.md):

- **one reply per line**: every line gets a reply line, and only one;
- **lock-step**: the reply comes before the next line is written (a controller
  whose replies wait in a buffer for more input deadlocks a lock-step shim);
- **valid reply**: strict JSON (no NaN), valid against the shipped
  ``briq/data/protocol.schema.json``;
- **error reply for a bad line** and **no error for a valid line**;
- **the stream goes on** after a bad line;
- **exit code**: after stdin closes the command exits, with 65 if a line was bad
  and 0 if none was.

Every wait has a timeout, so a silent controller fails the check instead of
hanging it.
"""

from __future__ import annotations

import contextlib
import shlex
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import HealthCheck, Phase, Verbosity, given, settings
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

from briq import codec
from briq.geometry.arena import Arena, load_arena
from briq.protocol import Chapter, ControllerParams, ProtocolError, Setup
from briq.tasks.observation import RESULTS
from briq.testing import _schema
from briq.testing._pipes import Child
from briq.testing.strategies import (
    ARENAS,
    ROBOTS,
    _next_observation,
    bad_lines_of,
    check_task,
    protocol_lines,
)

ONE_REPLY = "one reply per line"
LOCK_STEP = "lock-step"
VALID_REPLY = "valid reply"
ERROR_FOR_BAD = "error reply for a bad line"
NO_ERROR_FOR_VALID = "no error for a valid line"
GOES_ON = "the stream goes on"
EXIT_CODE = "exit code"
START = "start"
PROMISES = (
    START,
    ONE_REPLY,
    LOCK_STEP,
    VALID_REPLY,
    ERROR_FOR_BAD,
    NO_ERROR_FOR_VALID,
    GOES_ON,
    EXIT_CODE,
)
"""The promises checked, by the names :class:`CheckError` gives them."""

EX_DATAERR = 65


def show_line(raw: bytes, limit: int = 120) -> str:
    """A line for a message: its text (bad bytes escaped), cut at ``limit`` characters."""
    text = raw.decode("utf-8", "backslashreplace")
    if len(text) > limit:
        return repr(text[:limit]) + f"... ({len(raw)} bytes)"
    return repr(text)


class CheckError(AssertionError):
    """A broken promise: ``promise`` (one of :data:`PROMISES`), the line that broke it
    (``line_number`` from 1, ``line`` its bytes) and the command's stderr so far."""

    def __init__(
        self,
        promise: str,
        detail: str,
        line_number: int | None = None,
        line: bytes | None = None,
        stderr: str = "",
    ) -> None:
        self.promise, self.detail = promise, detail
        self.line_number, self.line, self.stderr = line_number, line, stderr
        where = ""
        if line_number is not None:
            where = (
                f"line {line_number}" + (f" {show_line(line)}" if line is not None else "") + ": "
            )
        tail = f"\n  its stderr ended with: {stderr}" if stderr else ""
        super().__init__(f"{promise}: {where}{detail}{tail}")


@dataclass(frozen=True, slots=True)
class ControllerReport:
    """What a passed check did: lines sent, how many were bad, the exit code seen."""

    lines: int
    bad_lines: int
    exit_code: int


def as_argv(command: str | Sequence[str]) -> list[str]:
    """A command as an argument list (a string is split like a shell would)."""
    argv = shlex.split(command) if isinstance(command, str) else list(command)
    if not argv:
        raise ValueError("command: expected a command to run, got nothing")
    return argv


def start(argv: list[str]) -> Child:
    """The command started, or a :class:`CheckError` ("start") saying why it cannot be."""
    try:
        return Child(argv)
    except OSError as exc:
        raise CheckError(START, f"cannot run {shlex.join(argv)}: {exc.strerror or exc}") from None


@dataclass
class _Session:
    child: Child
    timeout_s: float
    problem: Callable[[Any], str | None] = _schema.reply_problem  # what makes a reply invalid
    n: int = 0
    bad: int = 0
    last_bad: bool = False
    last_raw: bytes | None = None
    last_t: float | None = None
    failure: CheckError | None = field(default=None)

    def fail(self, promise: str, detail: str, raw: bytes | None = None) -> CheckError:
        return CheckError(promise, detail, self.n, raw, self.child.stderr_tail())

    def ended(self) -> str:
        code = self.child.wait(1.0)
        return "closed its output" + ("" if code is None else f" and exited with code {code}")

    def gone(self) -> tuple[str, str]:
        """The promise broken by a command that went away before line n, and since when."""
        if self.last_bad:
            return GOES_ON, f", after the error reply to line {self.n - 1}"
        return ONE_REPLY, ""

    def exchange(self, raw: bytes, bad: bool) -> Any:
        """Write one line, read its one reply, judge it; raise CheckError on a broken promise."""
        c = self.child
        if self.n and c.pending(0.002):
            extra = c.read_line(0.0)
            raise CheckError(
                ONE_REPLY,
                "got a second reply before the next line was written: "
                + show_line(extra if extra is not None else c.partial()),
                self.n,
                self.last_raw,
                c.stderr_tail(),
            )
        if not self.n and c.pending():
            raise CheckError(
                ONE_REPLY,
                f"wrote {show_line(c.partial())} before any line was sent",
                stderr=c.stderr_tail(),
            )
        self.n += 1
        if not c.write(raw + b"\n", self.timeout_s):
            if c.proc.poll() is not None:
                promise, after = self.gone()
                raise self.fail(
                    promise, f"could not be written: the command {self.ended()}{after}", raw
                )
            raise self.fail(ONE_REPLY, f"was not read within {self.timeout_s} s", raw)
        reply = c.read_line(self.timeout_s)
        if reply is None:
            if c.eof:
                promise, after = self.gone()
                raise self.fail(promise, f"got no reply: the command {self.ended()}{after}", raw)
            c.close_stdin()
            late = c.read_line(self.timeout_s)
            if late is not None:
                raise self.fail(
                    LOCK_STEP,
                    f"got no reply within {self.timeout_s} s; it came only when stdin was closed "
                    "(the reply waited in a buffer for more input: flush stdout after each reply)",
                    raw,
                )
            part = c.partial()
            wrote = f" (it wrote {show_line(part)} without a newline)" if part else ""
            raise self.fail(
                ONE_REPLY,
                f"got no reply within {self.timeout_s} s, nor when stdin was closed{wrote}",
                raw,
            )
        value, err = _schema.decode(reply)
        if err is None:
            err = self.problem(value)
        if err is not None:
            raise self.fail(VALID_REPLY, f"got the reply {show_line(reply)}, {err}", raw)
        is_error = value["type"] == "error"
        if bad and not is_error:
            raise self.fail(ERROR_FOR_BAD, f"is bad but got {show_line(reply)}", raw)
        if not bad and is_error:
            raise self.fail(NO_ERROR_FOR_VALID, f"is valid but got {show_line(reply)}", raw)
        if is_error and isinstance(value.get("line"), int) and value["line"] != self.n:
            raise self.fail(
                VALID_REPLY, f"got an error reply for line {value['line']}: {show_line(reply)}", raw
            )
        self.bad += bad
        self.last_bad, self.last_raw = bad, raw
        return value

    def finish(self) -> int:
        """Close stdin: no more replies may come, and the command must exit with the right code."""
        c = self.child
        c.close_stdin()
        extra = c.drain(self.timeout_s)
        if extra:
            raise CheckError(
                ONE_REPLY,
                f"{len(extra)} more line(s) came after the reply to the last line: {show_line(extra[0])}",
                self.n,
                self.last_raw,
                c.stderr_tail(),
            )
        code = c.wait(self.timeout_s)
        if code is None:
            raise CheckError(
                EXIT_CODE, f"still running {self.timeout_s} s after its stdin was closed"
            )
        want = EX_DATAERR if self.bad else 0
        if code != want:
            why = f"{self.bad} of {self.n} lines were bad" if self.bad else "every line was fine"
            raise CheckError(
                EXIT_CODE, f"exited with {code}, expected {want} ({why})", stderr=c.stderr_tail()
            )
        return code


def _shift(msg: dict[str, Any], t0: float | None) -> dict[str, Any]:
    """An observation drawn from time 0, moved to start at ``t0``."""
    if t0 is None:
        return msg
    out = {**msg, "t": t0 + msg["t"]}
    if "spray_start" in msg:
        out["spray_start"] = {**msg["spray_start"], "t": t0 + msg["spray_start"]["t"]}
    return out


def _arena(arena: Arena | str | Path | None, task: str = "ch4") -> Arena:
    if isinstance(arena, Arena):
        return arena
    return load_arena(ARENAS[task] if arena is None else arena)


def check_controller(
    command: str | Sequence[str],
    *,
    task: str = "ch4",
    examples: int = 200,
    arena: Arena | str | Path | None = None,
    timeout_s: float = 10.0,
    seed: int = 0,
    chapter: Chapter | None = None,
) -> ControllerReport:
    """Run ``command`` as a controller and check the protocol's promises over ``examples`` lines.

    Args:
        command: the controller's command line (a list, or a string split like a shell).
        task: the task whose observations to send (``"ch4"``: one robot; ``"ch5"``:
            two, for ``briq step --mode ch5``: drawn by :mod:`briq.testing.strategies`),
            or any other mode (``"ch6"``, a plugin's with its ``chapter``): its
            observations are those its chapter's stage of the simulator sends to the
            chapter's own controller, in order, and its bad lines
            :func:`~briq.testing.strategies.bad_lines_of` those; its replies are
            checked by the chapter (``check_reply``), and by the shipped schema too
            for the thesis' modes.
        examples: how many lines to send (some bad: 14 to 58 of 200 over seeds 0 to 3).
        arena: the arena the controller runs on (a name, a file or an
            :class:`~briq.Arena`; default the task's: ``maze_ch4``, ``arena_ch5``):
            observations stay on its platform.
        timeout_s: the longest wait for any one reply, write or exit.
        seed: the seed of the lines generated (the same seed, the same lines).

    Returns:
        what was checked, when every promise held.

    Raises:
        CheckError: the first promise broken, with the line that broke it.
        ValueError: an unknown task, an empty command, ``examples`` < 1.
    """
    if chapter is None and task not in ROBOTS:
        from briq.chapters import THESIS

        if task not in THESIS:
            raise ValueError(
                f"task: unknown task {task!r} (briq.testing knows: {', '.join(ROBOTS)} and "
                f"the modes {', '.join(THESIS)}; a plugin's mode with its chapter)"
            )
        chapter = THESIS[task]
    if chapter is not None and task not in ROBOTS:
        return _check_mode(command, chapter, task, examples, arena, timeout_s, seed)
    check_task(task)
    if not (isinstance(examples, int) and examples >= 1):
        raise ValueError(f"examples: expected a positive integer, got {examples!r}")
    if not timeout_s > 0:
        raise ValueError(f"timeout_s: expected a positive number of seconds, got {timeout_s!r}")
    where = _arena(arena, task)
    ids = ("r1", "r2")[: ROBOTS[task]]
    argv = as_argv(command)
    bad_lines = protocol_lines(valid=False, arena=where, task=task)
    kinds = st.sampled_from(["observation"] * 6 + ["bad"] * 3 + ["hello", "episode_end"])
    others = {
        "hello": st.builds(lambda i: {"type": "hello", "id": i}, st.integers(0, 10**6)),
        "episode_end": st.builds(
            lambda r: {"type": "episode_end", "result": r, "reason": "check_controller"},
            st.sampled_from(RESULTS),
        ),
    }
    session = _Session(start(argv), timeout_s)

    def line(data: st.DataObject) -> tuple[bytes, bool, Callable[[], None] | None]:
        # What is drawn must not depend on the session (hypothesis checks that): times
        # are drawn from 0 and shifted, and after a failure the draws go on without I/O.
        kind = data.draw(kinds)
        if kind == "bad":
            return data.draw(bad_lines), True, None
        if kind == "observation":
            msg = _shift(data.draw(_next_observation(where, 0.0, ids)), session.last_t)
            return codec.dumps(msg).encode("utf-8"), False, lambda: _took(session, msg["t"])
        return codec.dumps(data.draw(others[kind])).encode("utf-8"), False, None

    return _drive(session, examples, seed, line)


def _took(session: _Session, t: float) -> None:
    session.last_t = t


def _drive(
    session: _Session,
    examples: int,
    seed: int,
    line: Callable[[st.DataObject], tuple[bytes, bool, Callable[[], None] | None]],
) -> ControllerReport:
    """Send ``examples`` lines, each drawn by ``line`` (its bytes, whether it is bad, what
    to do once it was answered), one at a time, then close: the report, or the first
    broken promise as a CheckError."""

    @settings(
        max_examples=examples,
        deadline=None,
        database=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
        verbosity=Verbosity.quiet,
        print_blob=False,
        derandomize=False,  # the seed decides, whatever profile the caller loaded
        report_multiple_bugs=False,
    )
    @hypothesis_seed(seed)
    @given(st.data())
    def one_line(data: st.DataObject) -> None:
        raw, bad, then = line(data)
        if session.failure is not None:
            return
        try:
            session.exchange(raw, bad)
        except CheckError as exc:
            session.failure = exc
            return
        if then is not None:
            then()

    try:
        one_line()
        if session.failure is not None:
            raise session.failure.with_traceback(None)
        code = session.finish()
    finally:
        session.child.kill()
    return ControllerReport(session.n, session.bad, code)


def _recorded(params: ControllerParams, n: int, seed: int) -> list[dict[str, Any]]:
    """The first ``n`` messages (observations and ``episode_end``s) that the mode's stage
    sends to the mode's own controller, as JSON objects: valid lines, in order."""
    from briq.protocol import Controller, ControllerState
    from briq.sim import run_episodes

    out: list[dict[str, Any]] = []

    class Enough(Exception):
        pass

    class Recorder:
        def __init__(self) -> None:
            self.inner = Controller(params, np.random.default_rng(seed))

        def respond(self, state: Any, message: Any) -> Any:
            if len(out) >= n:
                raise Enough
            out.append(params.chapter.encode(params.config, message))
            return self.inner.respond(state, message)

    stage = params.chapter.stage(params.config, None)
    start_state = ControllerState(params.chapter.init(params.config))
    with contextlib.suppress(Enough):
        run_episodes(Recorder(), start_state, stage, None, np.random.default_rng(seed + 1),
                     iterations=10 * n + 10)  # fmt: skip
    return out


def _check_mode(
    command: str | Sequence[str], chapter: Chapter, mode: str, examples: int,
    arena: Arena | str | Path | None, timeout_s: float, seed: int,
) -> ControllerReport:  # fmt: skip
    """:func:`check_controller` for a mode whose observations its chapter's stage makes."""
    if not (isinstance(examples, int) and examples >= 1):
        raise ValueError(f"examples: expected a positive integer, got {examples!r}")
    if not timeout_s > 0:
        raise ValueError(f"timeout_s: expected a positive number of seconds, got {timeout_s!r}")
    if isinstance(arena, Arena):
        raise ValueError(f"arena: mode {mode} takes a name or a file, got an Arena")
    config = chapter.configure(mode, Setup(arena=None if arena is None else str(arena)))
    params = ControllerParams(chapter, mode, config, seed)
    stream = _recorded(params, examples, seed)
    observations = [m for m in stream if m.get("type") == "observation"]
    if not observations:
        raise ValueError(f"mode {mode}: its stage sent no observation")
    bad_lines = bad_lines_of(st.sampled_from(observations))
    from briq.chapters import THESIS

    schema = mode in THESIS  # the shipped schema describes the thesis' modes' replies

    def problem(value: Any) -> str | None:
        err = _schema.reply_problem(value) if schema else None
        if err is None:
            try:
                chapter.check_reply(config, value)
            except ProtocolError as exc:
                err = str(exc)
        return err

    kinds = st.sampled_from(["next"] * 6 + ["bad"] * 3 + ["hello"])
    session = _Session(start(as_argv(command)), timeout_s, problem)
    sent = [0]  # how many of the stream's lines were sent

    def line(data: st.DataObject) -> tuple[bytes, bool, Callable[[], None] | None]:
        # the stream's next line is no draw: a nonce keeps each example new to hypothesis,
        # which would otherwise stop after the few distinct kinds
        kind, _ = data.draw(kinds), data.draw(st.integers(0, 2**32))
        if kind == "bad":
            return data.draw(bad_lines), True, None
        if kind == "hello" or sent[0] >= len(stream):
            return codec.dumps({"type": "hello"}).encode("utf-8"), False, None
        sent[0] += 1
        return codec.dumps(stream[sent[0] - 1]).encode("utf-8"), False, None

    return _drive(session, examples, seed, line)
