"""The chapters, and the registry that maps ``--mode`` names to them (#22).

A chapter is one object that implements :class:`briq.protocol.chapter.Chapter` and
declares its modes; everything that serves a mode (``briq step``, ``briq state
show``, :func:`briq.protocol.handle`, the state file) asks the chapter and never
names a mode itself. The thesis' chapters are :data:`BUILTIN`; a package outside
briq adds one through the entry-point group ``briq.chapters`` (the shell reads it:
``cli/chapters.py``), whose entry point names an object implementing the interface::

    [project.entry-points."briq.chapters"]
    toy = "toy_chapter:CHAPTER"

A :class:`Registry` is an immutable mapping built from chapters, so the core keeps no
global state: the shell builds one and passes chapters on.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass

from briq.chapters.ch4 import CH4
from briq.chapters.ch5 import CH5
from briq.chapters.ch6 import CH6
from briq.protocol.chapter import Chapter, ChapterError, Setup
from briq.protocol.controller import ControllerParams

BUILTIN: tuple[Chapter, ...] = (CH4, CH5, CH6)
"""The thesis' chapters: 4 (``ch4``, ``ch4-simple``), 5 (``ch5``, ``ch5-noshare``), 6 (``ch6``)."""


@dataclass(frozen=True, slots=True)
class Registry(Mapping[str, Chapter]):
    """``--mode`` name → chapter. Two chapters may not claim one mode."""

    by_mode: Mapping[str, Chapter]

    @classmethod
    def of(cls, chapters: Iterable[Chapter]) -> Registry:
        """The registry of ``chapters``; a ChapterError names a mode claimed twice."""
        by_mode: dict[str, Chapter] = {}
        for chapter in chapters:
            for mode in chapter.modes:
                if mode in by_mode:
                    raise ChapterError(
                        f"mode {mode!r} is claimed by chapter {by_mode[mode].name!r} "
                        f"and by chapter {chapter.name!r}"
                    )
                by_mode[mode] = chapter
        return cls(by_mode)

    def __getitem__(self, mode: str) -> Chapter:
        try:
            return self.by_mode[mode]
        except KeyError:
            raise ChapterError(
                f"--mode: expected one of {', '.join(self.by_mode)}, got {mode!r}"
            ) from None

    def __contains__(self, mode: object) -> bool:
        return mode in self.by_mode

    def __iter__(self) -> Iterator[str]:
        return iter(self.by_mode)

    def __len__(self) -> int:
        return len(self.by_mode)


THESIS = Registry.of(BUILTIN)
"""The registry of the thesis' chapters."""
DEFAULT_MODE = "ch4"
"""The mode of a command given none, and of a controller whose ``hello`` names no mode briq knows."""


def controller_params(
    mode: str,
    setup: Setup | None = None,
    seed: int | None = None,
    registry: Registry = THESIS,
) -> ControllerParams:
    """A controller for ``mode``, configured by its chapter from ``setup`` (default: the
    mode's own arena, rule base and numbers).

    >>> controller_params("ch4-simple").config.task.reward_mode
    'simple'
    """
    setup = Setup() if setup is None else setup
    chapter = registry[mode]
    return ControllerParams(chapter, mode, chapter.configure(mode, setup), seed, setup.explain)


__all__ = [
    "BUILTIN",
    "CH4",
    "CH5",
    "CH6",
    "DEFAULT_MODE",
    "THESIS",
    "Chapter",
    "ChapterError",
    "Registry",
    "Setup",
    "controller_params",
]
