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
def registry() -> Registry:
    """The thesis' chapters and every installed plugin's."""
    found: list[Chapter] = list(BUILTIN)
    for ep in entry_points(group=GROUP):
        try:
            chapter = ep.load()
        except Exception as exc:  # a plugin's import error, whatever it is, is named
            raise SetupError(
                f"chapter plugin {ep.name} ({ep.value}): cannot be loaded: "
                f"{type(exc).__name__}: {exc}"
            ) from None
        missing = [a for a in _NEEDS if not hasattr(chapter, a)]
        if missing:
            raise SetupError(
                f"chapter plugin {ep.name} ({ep.value}) is no chapter: it has no "
                f"{', '.join(missing)}"
            )
        found.append(chapter)
    try:
        return Registry.of(found)
    except ChapterError as exc:
        raise SetupError(f"chapter plugins: {exc}") from None


def chapter_of(mode: str) -> Chapter:
    """The chapter serving ``mode``; an unknown mode is a SetupError listing the known ones."""
    if mode in THESIS:
        return THESIS[mode]
    try:
        return registry()[mode]
    except ChapterError as exc:
        raise SetupError(str(exc)) from None


def design_of(name: str) -> Any:
    """The experiment ``name`` (``briq experiment NAME``), as a chapter declares it; an
    unknown name is a SetupError listing the known ones."""
    for source in (THESIS.by_mode.values(), registry().by_mode.values()):
        found = {k: d for c in dict.fromkeys(source) for k, d in c.experiments.items()}
        if name in found:
            return found[name]
    raise SetupError(f"expected one of {', '.join(designs())}, got {name!r}")


def designs() -> list[str]:
    """Every experiment this process can run, the thesis' first."""
    return list(
        {k: None for c in dict.fromkeys(registry().by_mode.values()) for k in c.experiments}
    )


def modes() -> list[str]:
    """Every mode this process can serve, the thesis' first."""
    return list(registry())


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
