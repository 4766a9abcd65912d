"""The chapters this process knows (:mod:`briq.chapters.installed`: the thesis' and every
installed package's entry point in the group ``briq.chapters``), for the commands: a
plugin that cannot be loaded, is no chapter, or claims a mode another chapter has, is a
:class:`~briq.cli.files.SetupError` naming the entry point.
"""

from __future__ import annotations

from typing import Any

from briq.chapters import THESIS, Registry, installed
from briq.cli.files import SetupError, read_mapping
from briq.protocol import Chapter, ChapterError, ControllerParams, Setup


def registry() -> Registry:
    """:func:`briq.chapters.installed.registry`; a plugin claiming a taken mode is a SetupError."""
    try:
        return installed.registry()
    except ChapterError as exc:
        raise SetupError(str(exc)) from None


def _unknown(what: str, name: str, known: list[str]) -> SetupError:
    return SetupError(str(installed.unknown(what, name, known)))


def chapter_of(mode: str) -> Chapter:
    """The chapter serving ``mode`` (:func:`briq.chapters.installed.chapter_of`); an
    unknown mode is a SetupError listing the known ones (and any plugin that could not
    be read)."""
    try:
        return installed.chapter_of(mode)
    except ChapterError as exc:
        raise SetupError(str(exc)) from None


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
