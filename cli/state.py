"""`briq state show FILE`: what a saved brain holds, as text or JSON."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from briq import codec
from briq.cli.chapters import chapter_of
from briq.cli.files import SetupError
from briq.cli.statefile import StateFileError, load_state
from briq.codec import show
from briq.protocol.state import StateError, resume


def state_summary(path: Path) -> dict[str, Any]:
    """A state file's summary: its file, mode, seed and update count, then what its
    chapter reports of the learner (:meth:`briq.protocol.chapter.Chapter.summary`).

    The file must be a regular file of at most
    :data:`briq.cli.statefile.MAX_STATE_BYTES` (64 MiB)."""
    try:
        saved = load_state(path)
    except StateFileError as exc:
        raise SetupError(str(exc)) from None
    if saved is None:
        raise SetupError(f"state file {path}: no such file")
    mode = saved.get("mode")
    if not isinstance(mode, str):
        raise SetupError(f"state file {path}: mode must be a string, got {show(mode)}")
    try:
        chapter = chapter_of(mode)
    except SetupError as exc:
        raise SetupError(f"state file {path}: {exc}") from None
    try:  # the one rule briq step resumes a file by: envelope and learner both checked
        saved = chapter.migrate(saved)
        config = chapter.saved_config(mode, saved)
        r = resume(
            saved, name=f"state file {path}", mode=mode, seed=None,
            n_robots=chapter.n_robots(config), learner_from=lambda d: chapter.from_saved(config, d),
        )  # fmt: skip
    except StateError as exc:
        raise SetupError(str(exc)) from None
    except ValueError as exc:  # the chapter's own errors name the problem
        raise SetupError(f"state file {path}: {exc}") from None
    head = {"file": str(path), "mode": mode, "seed": saved.get("seed"), "updates": r.updates}
    return {**head, **chapter.summary(config, r.learner)}


def summary_lines(s: dict[str, Any]) -> list[str]:
    """The summary as text, as its chapter writes it."""
    return chapter_of(s["mode"]).summary_lines(s)


def show_command(file: str, as_json: bool) -> int:
    try:
        s = state_summary(Path(file))
    except SetupError as exc:
        click.echo(f"briq state show: {exc}", err=True)
        return exc.code
    if as_json:
        click.echo(codec.dumps(s))
    else:
        for line in summary_lines(s):
            click.echo(line)
    return 0
