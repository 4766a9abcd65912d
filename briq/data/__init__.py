"""briq's shipped data, and the one loader of shipped-or-file data.

The files live in this package (``arenas/``: arenas and tracks, ``rulebases/``,
``ch6.toml``, ``thesis.toml``, ``protocol.schema.json``). Each room that builds
objects from such files declares a :class:`Kind` beside its ``from_dict`` builder
(``briq.geometry.arena.ARENAS``, ``briq.geometry.track.TRACKS``,
``briq.fuzzy.loading.RULEBASES``, ``briq.tasks.ch6.CH6_PARAMS``,
``briq.experiments.THESIS_FIGURES``) and reads through :func:`load`:

- a shipped name reads ``<package>/<name><first suffix>`` (parsed once, cached: the
  same object every time, which the rule bases' compile cache relies on);
- any other name is a path, read by its suffix: ``.toml`` through
  :func:`briq.codec.loads_toml`, ``.json`` through :func:`briq.codec.loads` (no
  NaN/±inf, no number a float cannot hold, no duplicate key), or a kind's own
  text reader (``.fcl``, ``.fll`` for rule bases);
- every error is the kind's own error type, naming the file and what is wrong:
  not a shipped name nor a file of the kind's suffixes, not found (listing the
  shipped names), not a regular file, larger than :data:`MAX_FILE_BYTES`, not
  UTF-8, not valid TOML/JSON, or the builder's complaint about the content.

:func:`read_data` is the same reading and parsing for files that override a base
rather than build from nothing (the CLI's ``--config`` and ``--sim-config``).

This is the only module of ``briq`` that reads files; it knows nothing of what it
loads (the kinds do), so every room may use it.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any, BinaryIO, Generic, TypeVar

from briq.codec import JsonError, loads, loads_toml

T = TypeVar("T")

MAX_FILE_BYTES = 1 << 20
"""Largest file :func:`load` and :func:`read_data` read: 1 MiB (briq's own are under 25 kB)."""


class DataFileError(ValueError):
    """A data file that cannot be read or parsed: ``source`` and the ``problem``."""

    def __init__(self, source: str, problem: str) -> None:
        super().__init__(f"{source}: {problem}")
        self.source = source
        self.problem = problem


@dataclass(frozen=True, slots=True)
class Kind(Generic[T]):
    """One kind of shipped-or-file data, declared by the room that builds it.

    Attributes:
        what: its name in messages ("arena", "rule base").
        package: the package its shipped files are in ("briq.data.arenas").
        shipped: the names that ship, each a file ``<name><suffixes[0]>`` there.
        suffixes: the file suffixes a path may have, lower case, the shipped one first.
        build: ``(parsed data, source) -> object``; raises the kind's error on bad content.
        error: ``(source, problem) -> exception`` of the kind's error type.
        texts: ``(suffix, (text, source) -> object)`` for suffixes read by a parser of
            their own rather than as TOML/JSON (rule bases' ``.fcl``, ``.fll``).
    """

    what: str
    package: str
    shipped: tuple[str, ...]
    suffixes: tuple[str, ...]
    build: Callable[[Any, str], T]
    error: Callable[[str, str], Exception]
    texts: tuple[tuple[str, Callable[[str, str], T]], ...] = ()


def _alternatives(items: tuple[str, ...]) -> str:
    """``a``, ``a or b``, ``a, b or c``."""
    return items[0] if len(items) == 1 else f"{', '.join(items[:-1])} or {items[-1]}"


class NotRegularFile(DataFileError):
    """A path that names no regular file: a folder (``folder``), a FIFO, a device or a
    socket (a FIFO or ``/dev/zero`` may never end)."""

    def __init__(self, source: str, folder: bool) -> None:
        super().__init__(
            source,
            "cannot read: a folder, not a file" if folder else "cannot read: not a regular file",
        )
        self.folder = folder


def open_regular(path: str | Path) -> BinaryIO:
    """``path`` opened for binary reading, if it is a regular file: the one way briq opens
    a user's file to read (this loader, and the CLI's logs, records and state files).

    Opened without blocking, so a FIFO with no writer is refused, not waited on.

    Raises:
        FileNotFoundError: there is none (the caller says what that means).
        NotRegularFile: a folder, a FIFO, a device, a socket.
        DataFileError: naming ``path``, when it cannot be opened otherwise.
    """
    source = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise DataFileError(source, f"cannot read: {exc.strerror or exc}") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise NotRegularFile(source, folder=stat.S_ISDIR(mode))
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_text(path: str | Path) -> str:
    """The UTF-8 text of a regular file of at most :data:`MAX_FILE_BYTES`
    (:func:`open_regular`).

    Raises:
        DataFileError: naming ``path``: not found, not a regular file, unreadable,
            too large, or not UTF-8.
    """
    source = str(path)
    try:
        with open_regular(path) as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise DataFileError(source, f"cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise DataFileError(
            source, f"too large: more than {MAX_FILE_BYTES} bytes (1 MiB), the most briq reads"
        )
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataFileError(source, f"not UTF-8 text: {exc}") from None


def parse_text(text: str, fmt: str, source: str) -> Any:
    """TOML (``fmt == "toml"``) or JSON text, strictly (:mod:`briq.codec`).

    Raises:
        DataFileError: the codec's complaint, naming ``source``.
    """
    try:
        return loads_toml(text) if fmt == "toml" else loads(text)
    except JsonError as exc:  # strict: no NaN/±inf, no int beyond a float, no duplicate key
        raise DataFileError(source, str(exc)) from None


def read_data(path: str | Path) -> Any:
    """A ``.toml`` file's content (by its suffix), or any other file's as JSON, strictly."""
    fmt = "toml" if Path(path).suffix.lower() == ".toml" else "json"
    return parse_text(read_text(path), fmt, str(path))


@cache  # read-only package data: parsed once, the same object every time
def _shipped(kind: Kind[Any], name: str) -> Any:
    source = f"{name}{kind.suffixes[0]}"
    text = resources.files(kind.package).joinpath(source).read_text("utf-8")
    return from_text(kind, text, kind.suffixes[0], source)


def from_text(kind: Kind[T], text: str, suffix: str, source: str) -> T:
    """The object ``text`` in the format of ``suffix`` (one of ``kind.suffixes``) gives.

    Raises:
        the kind's error naming ``source``: not valid TOML/JSON, or bad content.
    """
    for own, parse in kind.texts:
        if suffix == own:
            return parse(text, source)
    try:
        data = parse_text(text, suffix.lstrip("."), source)
    except DataFileError as exc:
        raise kind.error(source, exc.problem) from None
    return kind.build(data, source)


def load(kind: Kind[T], name_or_path: str | Path) -> T:
    """The object a shipped name (``kind.shipped``) or a file of ``kind.suffixes`` gives.

    Raises:
        the kind's error (``kind.error``) naming the name or file and what is wrong.
    """
    key = str(name_or_path)
    if key in kind.shipped:
        built: T = _shipped(kind, key)
        return built
    suffix = Path(key).suffix.lower()
    names = ", ".join(kind.shipped)
    if suffix not in kind.suffixes:
        raise kind.error(
            key,
            f"not a shipped {kind.what} ({names}) and not a {_alternatives(kind.suffixes)} file",
        )
    try:
        text = read_text(key)
    except DataFileError as exc:
        problem = exc.problem
        if not os.path.lexists(key):
            problem += f" (nor a shipped {kind.what}: {names})"
        raise kind.error(key, problem) from None
    return from_text(kind, text, suffix, key)


__all__ = [
    "MAX_FILE_BYTES",
    "DataFileError",
    "Kind",
    "NotRegularFile",
    "from_text",
    "load",
    "open_regular",
    "parse_text",
    "read_data",
    "read_text",
]
