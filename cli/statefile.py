"""Durable learner state: an OS lock and atomic, fsynced writes (the shell's only disk I/O).

A save writes a temporary file in the state file's folder, fsyncs it, renames it
over the state file and fsyncs the folder: a ``kill -9`` at any moment leaves the
previous or the new state, never a torn file (a temporary file it leaves behind
is removed by the next process that takes the lock). ``FILE.lock`` beside the
state file holds an exclusive ``flock`` for the life of the process, so a second
``briq step`` on the same state refuses at once instead of overwriting the first.

The lock and the saves follow the file, not the name: a symlinked state is
resolved to its real file (the lock sits beside it, a save replaces it and the
link keeps pointing where it did), and a state file with more than one hard link
is refused, since an atomic save would split the names onto two files. A save
keeps the file's permission bits.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import stat
import tempfile
from pathlib import Path
from typing import IO, Any

from briq import codec
from briq.protocol.state import STATE_SCHEMA


class StateFileError(Exception):
    """A state file that cannot be used; it is never overwritten."""


class StateLocked(StateFileError):
    """Another process holds the state file's lock (exit 75, not a usage error)."""


def real_path(path: Path) -> Path:
    """The file a state path names, symlinks resolved (the file need not exist yet)."""
    return Path(os.path.realpath(path))


class StateLock:
    """An exclusive, non-blocking lock on ``<real state file>.lock``; released when the process ends.

    ``what``, ``who`` and ``why`` name the file, the holder and the harm in the messages
    (a state file of ``briq step`` by default; ``briq sweep``'s records file too).
    """

    def __init__(
        self,
        state_path: Path,
        what: str = "state file",
        who: str = "briq step",
        why: str = "two briq step processes on one state would overwrite each other's learning",
    ) -> None:
        real = real_path(state_path)
        self.path = real.with_name(real.name + ".lock")
        self.what, self.who, self.why = what, who, why
        self._fh: IO[str] | None = None

    def acquire(self) -> None:
        try:
            fh = open(self.path, "a+", encoding="utf-8", errors="replace")  # noqa: SIM115 - held
        except OSError as exc:
            raise StateFileError(
                f"{self.what} {self.path.with_suffix('')}: cannot open its lock {self.path}: "
                f"{exc.strerror or exc}"
            ) from None
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            fh.close()
            raise StateLocked(
                f"{self.what} {self.path.with_suffix('')} is in use by {holder}; {self.why}"
            ) from None
        except OSError as exc:
            fh.close()
            raise StateFileError(f"lock {self.path}: cannot lock: {exc.strerror or exc}") from None
        with contextlib.suppress(OSError):  # the holder's pid is a courtesy, not the lock
            os.ftruncate(fh.fileno(), 0)  # unbuffered: a full disk leaves nothing to flush
            os.write(fh.fileno(), f"{self.who} pid {os.getpid()}\n".encode())
        self._fh = fh
        _remove_stale_temporaries(real_path(self.path.with_suffix("")))

    def holder(self) -> str | None:
        """Who holds the lock now (its ``who pid N``), without taking it; None if nobody
        does (or there is no lock file: nobody ever took it)."""
        try:
            fh = open(self.path, encoding="utf-8", errors="replace")  # noqa: SIM115 - probed
        except OSError:
            return None
        with fh:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return fh.read().strip() or "another process"
            except OSError:
                return None
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
            return None

    def release(self) -> None:
        if self._fh is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._fh.fileno(), fcntl.LOCK_UN)
            with contextlib.suppress(OSError):  # nothing of ours is buffered in it
                self._fh.close()
            self._fh = None


def _temp_prefix(real: Path) -> str:
    return f".{real.name}."


def _remove_stale_temporaries(real: Path) -> None:
    """Remove what a save killed half-way left (only ever called under the lock)."""
    with contextlib.suppress(OSError):
        for p in real.parent.glob(f"{glob_escape(_temp_prefix(real))}*.tmp"):
            with contextlib.suppress(OSError):
                p.unlink()


def glob_escape(s: str) -> str:
    """``s`` with glob's special characters taken literally."""
    return "".join(f"[{c}]" if c in "*?[" else c for c in s)


def check_links(path: Path) -> None:
    """Refuse a state file that is no regular file, or has more than one hard link (a save
    would replace the device, or split the names)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise StateFileError(f"state file {path}: cannot read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise StateFileError(
            f"state file {path} is not a regular file (a device, a FIFO, a folder): a save "
            "replaces the file, which would destroy it"
        )
    if st.st_nlink > 1:
        raise StateFileError(
            f"state file {path} has {st.st_nlink} hard links: a save replaces the file, which "
            "would leave the other names on the old state (and their own lock); use one name, "
            "or a symlink"
        )


MAX_STATE_BYTES = 64 << 20
"""Largest state file briq reads: 64 MiB (briq's own are under 50 kB; a chapter plugin's
table of a million values fits)."""


def _read_state(path: Path) -> bytes | None:
    """The file's bytes, or None if it does not exist. Opened as every user's file is
    (:func:`briq.data.open_regular`: without blocking, a regular file only, so a FIFO or a
    device, which may never end, is refused) and read bounded: a file over
    :data:`MAX_STATE_BYTES` is refused (#25)."""
    from briq.cli.lines import too_large
    from briq.data import DataFileError, NotRegularFile, open_regular

    try:
        with open_regular(path) as fh:
            raw = fh.read(MAX_STATE_BYTES + 1)
    except FileNotFoundError:
        return None
    except NotRegularFile:
        raise StateFileError(
            f"state file {path} is not a regular file (a FIFO or a device may never end)"
        ) from None
    except DataFileError as exc:
        raise StateFileError(f"state file {path}: {exc.problem}") from None
    except OSError as exc:
        raise StateFileError(f"state file {path}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_STATE_BYTES:
        raise StateFileError(f"state file {path}: {too_large(MAX_STATE_BYTES, 'a state file')}")
    return raw


def load_state(path: Path) -> dict[str, Any] | None:
    """The saved object, or None if the file does not exist; anything else unusable raises."""
    raw = _read_state(path)
    if raw is None:
        return None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise StateFileError(
            f"state file {path} is corrupt (not UTF-8: {exc}); it was left untouched"
        ) from None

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

    ``path`` may be a symlink: the real file is replaced and the link left as it
    was. The file keeps its permission bits (a new one gets 0666 less the umask).
    Any failure before the rename raises ``OSError`` and leaves the old file as it
    was (a kill leaves the old file or the new one, never half of one); once
    renamed, the new file is in place, and a failing fsync of the folder is not
    reported (the data itself was synced).
    """
    real = real_path(path)
    folder = real.parent
    try:
        st = os.stat(real)
    except FileNotFoundError:
        mode: int | None = None
    else:
        if not stat.S_ISREG(st.st_mode):  # a device or a FIFO would be replaced by a file
            raise (
                IsADirectoryError(errno.EISDIR, "not a regular file", str(path))
                if stat.S_ISDIR(st.st_mode)
                else OSError(errno.EINVAL, "not a regular file", str(path))
            )
        mode = stat.S_IMODE(st.st_mode)
    fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(real), suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), mode if mode is not None else 0o666 & ~_umask())
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, real)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    with contextlib.suppress(OSError):
        dfd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


def _umask() -> int:
    """The process's umask (read from /proc where there is one, else set and restored)."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
