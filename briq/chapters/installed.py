"""The chapters installed beside briq: the thesis' and every package's entry point in the
group ``briq.chapters`` (docs/architecture.md, "Adding a chapter").

This is the one module of :mod:`briq.chapters` that reads the environment (the
installed packages' metadata, through :mod:`importlib.metadata`), and it is imported by
the shells that serve a mode by name (the CLI, :mod:`briq.envs`), never by ``import
briq``. What it reads is cached for the process: the packages installed do not change
under a running command.

Entry points are read only for a name that is not one of the thesis' (or when every
name is listed), so a thesis mode starts no faster or slower for what else is
installed. A plugin that cannot be loaded, or is no chapter, is named in the message
of an unknown mode and hides no other; a plugin that claims a mode another chapter has
is a :class:`~briq.protocol.chapter.ChapterError` naming both.
"""

from __future__ import annotations

import functools

from briq.chapters import BUILTIN, THESIS, Registry
from briq.protocol.chapter import Chapter, ChapterError

GROUP = "briq.chapters"
NEEDS = ("name", "modes", "configure", "init", "parse_observation", "observe", "end")
"""What an entry point's object must have to be taken for a chapter."""


@functools.cache
def plugins() -> tuple[tuple[Chapter, ...], tuple[str, ...]]:
    """Every installed plugin's chapter, and a message for each that cannot serve (it
    cannot be loaded, or is no chapter): one broken plugin hides no other."""
    from importlib.metadata import entry_points  # 15 ms: only when a plugin is asked for

    found: list[Chapter] = []
    broken: list[str] = []
    for ep in entry_points(group=GROUP):
        try:
            chapter = ep.load()
        except Exception as exc:  # a plugin's import error, whatever it is, is named
            broken.append(
                f"chapter plugin {ep.name} ({ep.value}): cannot be loaded: "
                f"{type(exc).__name__}: {exc}"
            )
            continue
        missing = [a for a in NEEDS if not hasattr(chapter, a)]
        if missing:
            broken.append(
                f"chapter plugin {ep.name} ({ep.value}) is no chapter: it has no "
                f"{', '.join(missing)}"
            )
            continue
        found.append(chapter)
    return tuple(found), tuple(broken)


@functools.cache
def registry() -> Registry:
    """The thesis' chapters and every installed plugin that can serve; a plugin that
    claims a mode another chapter has is a ChapterError naming both."""
    try:
        return Registry.of([*BUILTIN, *plugins()[0]])
    except ChapterError as exc:
        raise ChapterError(f"chapter plugins: {exc}") from None


def unknown(what: str, name: str, known: list[str]) -> ChapterError:
    """An unknown mode or experiment, the known ones named, and why a plugin could not say."""
    broken = "".join(f"; {b}" for b in plugins()[1])
    return ChapterError(f"{what}: expected one of {', '.join(known)}, got {name!r}{broken}")


def chapter_of(mode: str, what: str = "--mode") -> Chapter:
    """The chapter serving ``mode``: the thesis' without reading any plugin, else the
    installed plugins'; an unknown mode is a ChapterError listing the known ones (and
    any plugin that could not be read), the option named ``what``."""
    if mode in THESIS:
        return THESIS[mode]
    reg = registry()
    if mode in reg:
        return reg[mode]
    raise unknown(what, mode, list(reg))
