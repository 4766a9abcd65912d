"""Durable learner state: an OS lock and atomic, fsynced writes (the shell's only disk I/O).

A save writes a temporary file in the state file's folder, fsyncs it, renames it
over the state file and fsyncs the folder: a ``kill -9`` at any moment leaves the
previous or the new state, never a torn file. ``FILE.lock`` beside the state file
holds an exclusive ``flock`` for the life of the process, so a second ``briq
step`` on the same state refuses at once instead of overwriting the first.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO, Any

from briq import codec

STATE_SCHEMA = "briq.step-state/1"


class StateFileError(Exception):
    """A state file that cannot be used; it is never overwritten."""


class StateLock:
    """An exclusive, non-blocking lock on ``<state>.lock``; released when the process ends."""

    def __init__(self, state_path: Path) -> None:
        self.path = state_path.with_name(state_path.name + ".lock")
        self._fh: IO[str] | None = None

    def acquire(self) -> None:
        fh = open(self.path, "a+", encoding="utf-8")  # noqa: SIM115 - held for the process's life
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            fh.close()
            raise StateFileError(
                f"state file {self.path.with_suffix('')} is in use by {holder}; "
                "two briq step processes on one state would overwrite each other's learning"
            ) from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"briq step pid {os.getpid()}\n")
        fh.flush()
        self._fh = fh

    def release(self) -> None:
        if self._fh is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._fh.fileno(), fcntl.LOCK_UN)
            self._fh.close()
            self._fh = None


def load_state(path: Path) -> dict[str, Any] | None:
    """The saved object, or None if the file does not exist; anything else unusable raises."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        raise StateFileError(f"state file {path}: cannot read: {exc}") from None

    try:
        obj = codec.loads(text)
    except codec.JsonError as exc:
        raise StateFileError(
            f"state file {path} is corrupt ({exc}); it was left untouched"
        ) from None
    if not isinstance(obj, dict):
        raise StateFileError(f"state file {path}: expected an object, got {type(obj).__name__}")
    if obj.get("schema") != STATE_SCHEMA:
        raise StateFileError(
            f"state file {path} has schema {obj.get('schema')!r}, this briq reads {STATE_SCHEMA!r}; "
            "it was left untouched"
        )
    return obj


def save_state(path: Path, obj: dict[str, Any]) -> None:
    """Write ``obj`` as JSON atomically (:func:`write_atomic`)."""
    write_atomic(path, codec.dumps(obj).encode("utf-8"))


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: temp file, fsync, rename, fsync the folder.

    A failure or a kill at any moment leaves either the old file or the new one,
    never half of one.
    """
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    dfd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(dfd)
    finally:
        os.close(dfd)
