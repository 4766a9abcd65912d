"""`briq step`: the JSON-lines controller a hardware shim talks to (docs/protocol.md).

The loop holds the only state of the process (learner, RNG, robot ids) and does
the I/O: read a line → ``protocol`` parses it (pure) → ``briq.step`` (pure) →
``protocol`` formats the reply (pure) → write it and flush at once.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import IO, Any

import numpy as np

import briq
from briq.cli import protocol as proto
from briq.cli.statefile import STATE_SCHEMA, StateFileError, StateLock, load_state, save_state

EX_OK, EX_USAGE, EX_DATAERR = 0, 2, 65  # 1 (internal failure) is main()'s
EX_TEMPFAIL = 75  # the state file is locked by another briq step
MODES = {"ch4": "fuzzy", "ch4-simple": "simple"}
BAD_LINE = (
    proto.ProtocolError,
    briq.LearnerError,
    briq.ArenaError,
    briq.ReactionError,
    briq.AngleError,
)


class SetupError(Exception):
    """A problem with the command's options or files: exit 2 (or 75 for a held lock)."""

    def __init__(self, message: str, code: int = EX_USAGE) -> None:
        super().__init__(message)
        self.code = code


def _no_constants(token: str) -> Any:
    raise ValueError(f"{token} is not allowed")


def _read_mapping(path: str, what: str) -> Any:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SetupError(f"{what} {path}: cannot read: {exc.strerror or exc}") from None
    try:
        if p.suffix.lower() == ".toml":
            return tomllib.loads(text)
        return json.loads(text, parse_constant=_no_constants)
    except (tomllib.TOMLDecodeError, ValueError) as exc:
        raise SetupError(
            f"{what} {path}: not valid {'TOML' if p.suffix.lower() == '.toml' else 'JSON'}: {exc}"
        ) from None


def build_config(
    mode: str, arena: str, rulebase: str, config_file: str | None
) -> briq.LearnerConfig:
    """The learner's config from the command's options (the pure core does the checking)."""
    try:
        base = briq.LearnerConfig(
            arena=briq.load_arena(arena),
            reward_mode=MODES[mode],
            rulebase=briq.load_rulebase(rulebase),
        )
        if config_file is not None:
            base = briq.learner.config_from_dict(_read_mapping(config_file, "config"), base)
        problems = base.problems()
        if problems:
            raise briq.LearnerError("; ".join(problems))
        return base
    except (briq.ArenaError, briq.RuleBaseError, briq.LearnerError) as exc:
        where = (
            f"config {config_file}: " if isinstance(exc, briq.LearnerError) and config_file else ""
        )
        raise SetupError(f"{where}{exc}") from None


@dataclass
class Session:
    """The mutable shell around the pure learner: what one process holds between lines."""

    mode: str
    learner: briq.Learner
    rng: np.random.Generator
    seed: int | None
    robot_ids: tuple[Any, ...] | None = None
    state_path: Path | None = None
    save_every: int = 1
    unsaved: int = 0
    bad: bool = False

    def snapshot(self) -> dict[str, Any]:
        return {
            "schema": STATE_SCHEMA,
            "briq": briq.__version__,
            "mode": self.mode,
            "seed": self.seed,
            "robot_ids": None if self.robot_ids is None else list(self.robot_ids),
            "rng": self.rng.bit_generator.state,
            "learner": briq.learner_to_dict(self.learner),
        }

    def save(self, force: bool = False) -> None:
        """Write the state if anything changed: always when forced, else every ``save_every`` updates."""
        if self.state_path is None or self.unsaved == 0:
            return
        if force or self.unsaved >= self.save_every:
            save_state(self.state_path, self.snapshot())
            self.unsaved = 0

    def changed(self) -> None:
        self.unsaved += 1
        self.save()


def open_session(
    mode: str, config: briq.LearnerConfig, seed: int | None, state: Path | None, save_every: int
) -> Session:
    """A fresh session, or the one saved in ``state`` (which must match mode and arena)."""
    saved = load_state(state) if state is not None else None
    if saved is None:
        if seed is None:
            seed = int(
                np.random.SeedSequence().entropy
            )  # reported in hello and saved, so a run can be replayed
        return Session(
            mode,
            briq.init_learner(config),
            np.random.default_rng(seed),
            seed,
            state_path=state,
            save_every=save_every,
        )
    if saved.get("mode") != mode:
        raise StateFileError(
            f"state file {state} was written by mode {saved.get('mode')!r}, not {mode!r}; "
            "it was left untouched"
        )
    try:
        learner = briq.learner_from_dict(saved.get("learner"), config)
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
        mode,
        learner,
        rng,
        saved.get("seed"),
        None if ids is None else tuple(ids),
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


def open_log(path: str) -> IO[str]:
    """Open a --log file for appending; a failure is a SetupError naming it."""
    try:
        return open(path, "a", encoding="utf-8")
    except OSError as exc:
        raise SetupError(f"log {path}: cannot open: {exc.strerror or exc}") from None


def episode_in_progress(learner: briq.Learner) -> bool:
    return learner.episode_start_t is not None


def handle(
    session: Session, raw: bytes, explain: briq.RuleBase | None
) -> tuple[dict[str, Any], Any]:
    """One input line → (reply, what to log as input). Raises a BAD_LINE error for a bad line."""
    obj = proto.decode_json(raw)
    msg = proto.parse_message(obj, n_robots=1)
    if isinstance(msg, proto.Hello):
        cfg = session.learner.config
        return proto.hello_reply(
            session.mode, cfg.arena, session.learner.episode, session.seed, msg.id
        ), obj
    if isinstance(msg, proto.EpisodeEnd):
        lr = session.learner
        if not episode_in_progress(lr):
            return proto.episode_end_reply(
                None, msg.reason, lr.episode, 0, msg.id, in_progress=False
            ), obj
        reply = proto.episode_end_reply(
            msg.result, msg.reason, lr.episode, lr.iteration, msg.id, in_progress=True
        )
        session.learner = briq.end_episode(lr, msg.result)
        session.changed()
        session.save(force=True)
        return reply, obj
    if session.robot_ids is not None and msg.robot_ids != session.robot_ids:
        unknown = [i for i in msg.robot_ids if i not in session.robot_ids]
        raise proto.ProtocolError(
            f"observation.robots: robot id {json.dumps(unknown[0] if unknown else msg.robot_ids[0])} "
            f"was not there before (known: {', '.join(json.dumps(i) for i in session.robot_ids)})"
        )
    learner, decision = briq.step(session.learner, msg.observation, session.rng)
    if session.robot_ids is None:
        session.robot_ids = msg.robot_ids
    if decision.outcome is not None:
        learner = briq.end_episode(learner, decision.outcome)
    session.learner = learner
    reply = proto.decision_reply(decision, msg.robot_ids[0], msg.id, explain)
    session.changed()
    if decision.outcome is not None:
        session.save(force=True)  # an episode's end is always saved
    return reply, obj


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
) -> int:
    """The whole `briq step` process; returns the exit code."""
    lock: StateLock | None = None
    log_fh: IO[str] | None = None
    session: Session | None = None
    unsent: list[bytes] = []  # replies computed but not yet written
    code = EX_OK
    old_handlers = {}
    try:
        config = build_config(mode, arena, rulebase, config_file)
        state_path = Path(state) if state else None
        if state_path is not None:
            lock = lock_state(state_path)
        try:
            session = open_session(mode, config, seed, state_path, save_every)
            if state_path is not None and not state_path.exists():
                save_state(
                    state_path, session.snapshot()
                )  # created at start, so a crash keeps the seed
        except StateFileError as exc:
            raise SetupError(str(exc)) from None
        except OSError as exc:
            raise SetupError(
                f"state file {state_path}: cannot write: {exc.strerror or exc}"
            ) from None
        if log is not None:
            log_fh = open_log(log)
        for sig in (signal.SIGTERM, signal.SIGINT):
            old_handlers[sig] = signal.signal(sig, _on_signal)
        rb_explain = config.rulebase if explain else None
        n = 0
        stop_now = False
        for batch in proto.iter_line_batches(stdin):
            for raw in batch:
                n += 1
                logged_in: Any = None
                try:
                    reply, logged_in = handle(session, raw, rb_explain)
                except BAD_LINE as exc:
                    session.bad = True
                    reply = proto.error_reply(n, str(exc))
                    _flush(stdout, unsent)  # earlier replies go out before the stderr line
                    stderr.write(f"briq step: line {n}: {exc}\n")
                    stderr.flush()
                unsent.append(proto.dumps(reply).encode("utf-8") + b"\n")
                if log_fh is not None:
                    if logged_in is None:
                        logged_in = raw.decode("utf-8", "replace")[:1000]
                    log_fh.write(proto.dumps({"line": n, "in": logged_in, "out": reply}) + "\n")
                    log_fh.flush()
                if reply["type"] == "error" and on_error == "stop":
                    stop_now = True
                    break
                if len(unsent) >= FLUSH_LINES:
                    _flush(stdout, unsent)
            _flush(stdout, unsent)  # before the next read, which may block
            if stop_now:
                break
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
    """Entry from click: real stdio, exit with the code."""
    code = run(stdin=sys.stdin.buffer, stdout=sys.stdout.buffer, stderr=sys.stderr, **kwargs)
    sys.exit(code)
