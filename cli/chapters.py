"""The chapters this process knows: the thesis' (:data:`briq.chapters.BUILTIN`) and every
installed package's, through the entry-point group ``briq.chapters`` (docs/architecture.md,
"Adding a chapter").

Entry points are read only when a mode is not one of the thesis' (or when every mode is
listed), so a thesis mode starts no faster or slower for what else is installed. A
plugin that cannot be loaded, is no chapter, or claims a mode another chapter has, is a
:class:`~briq.cli.files.SetupError` naming the entry point.
"""

from __future__ import annotations

import functools
from importlib.metadata import entry_points
from typing import Any

from briq.chapters import BUILTIN, THESIS, Registry
from briq.cli.files import SetupError, read_mapping
from briq.protocol import Chapter, ChapterError, ControllerParams, Setup

GROUP = "briq.chapters"
_NEEDS = ("name", "modes", "configure", "init", "parse_observation", "observe", "end")


@functools.cache
def _plugins() -> tuple[tuple[Chapter, ...], tuple[str, ...]]:
    """Every installed plugin's chapter, and a message for each that cannot serve (it
    cannot be loaded, or is no chapter): one broken plugin hides no other."""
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
        missing = [a for a in _NEEDS if not hasattr(chapter, a)]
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
    claims a mode another chapter has is a SetupError naming both."""
    try:
        return Registry.of([*BUILTIN, *_plugins()[0]])
    except ChapterError as exc:
        raise SetupError(f"chapter plugins: {exc}") from None


def _unknown(what: str, name: str, known: list[str]) -> SetupError:
    """An unknown mode or experiment, the known ones named, and why a plugin could not say."""
    broken = "".join(f"; {b}" for b in _plugins()[1])
    return SetupError(f"{what}: expected one of {', '.join(known)}, got {name!r}{broken}")


def chapter_of(mode: str) -> Chapter:
    """The chapter serving ``mode``: the thesis' without reading any plugin, else the
    installed plugins'; an unknown mode is a SetupError listing the known ones (and any
    plugin that could not be read)."""
    if mode in THESIS:
        return THESIS[mode]
    reg = registry()
    if mode in reg:
        return reg[mode]
    raise _unknown("--mode", mode, list(reg))


def modes() -> list[str]:
    """Every mode this process can serve, the thesis' first."""
    return list(registry())


def design_of(name: str) -> Any:
    """The experiment ``name`` (``briq experiment NAME``), as a chapter declares it: the
    thesis' without reading any plugin; an unknown name is a SetupError listing the
    known ones."""
    for chapters in (lambda: THESIS, registry):
        found = {
            k: d
            for c in dict.fromkeys(chapters().by_mode.values())
            for k, d in c.experiments.items()
        }
        if name in found:
            return found[name]
    raise _unknown("experiment", name, designs())


def designs() -> list[str]:
    """Every experiment this process can run, the thesis' first."""
    return list(
        {k: None for c in dict.fromkeys(registry().by_mode.values()) for k in c.experiments}
    )


def configure(
    mode: str,
    *,
    arena: str | None = None,
    rulebase: str | None = None,
    config_file: str | None = None,
    explain: bool = False,
    seed: int | None = None,
) -> ControllerParams:
    """The controller of ``mode`` from the command's options, configured by its chapter
    (which refuses an option it does not take); every problem is a SetupError."""
    chapter = chapter_of(mode)
    raw = None if config_file is None else read_mapping(config_file, "config")
    setup = Setup(arena, rulebase, raw, f"config {config_file}", explain)
    try:
        return ControllerParams(chapter, mode, chapter.configure(mode, setup), seed, explain)
    except ChapterError as exc:
        raise SetupError(str(exc)) from None
