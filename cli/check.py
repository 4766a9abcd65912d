"""`briq check -- COMMAND`: run briq.testing's protocol checkers on a controller or a shim."""

from __future__ import annotations

import os
import shlex
import sys
import tempfile
from collections.abc import Sequence

import click

EX_DATAERR = 65
"""A promise of the protocol was broken (the command's output, not briq, was at fault)."""


def check_command(
    *, task: str, examples: int, arena: str | None, timeout: float | None, seed: int, shim: bool,
    command: Sequence[str],
) -> int:  # fmt: skip
    """Check ``command``; print one line saying what held, or which promise broke and where."""
    if not command:
        raise click.UsageError("give the command to check after --, e.g. briq check -- briq step")
    # hypothesis keeps a cache in ./.hypothesis: a command line tool leaves no litter behind.
    key = "HYPOTHESIS_STORAGE_DIRECTORY"
    if key in os.environ:
        return _check(task, examples, arena, timeout, seed, shim, command)
    with tempfile.TemporaryDirectory(prefix="briq-check-") as tmp:
        os.environ[key] = tmp
        try:
            return _check(task, examples, arena, timeout, seed, shim, command)
        finally:
            del os.environ[key]


def _check(
    task: str, examples: int, arena: str | None, timeout: float | None, seed: int, shim: bool,
    command: Sequence[str],
) -> int:  # fmt: skip
    try:
        from briq.testing import CheckError, check_controller, check_shim
    except ImportError as exc:
        raise click.UsageError(str(exc)) from None
    shown = shlex.join(command)
    try:
        if shim:
            s = check_shim(list(command), task=task, arena=arena, timeout_s=timeout or 30.0)
            click.echo(
                f"ok: the shim {shown} kept every promise (lines {s.lines[0]} and {s.lines[1]}, "
                f"exit codes {s.exit_codes[0]} and {s.exit_codes[1]})"
            )
        else:
            from briq.chapters import THESIS
            from briq.cli.chapters import chapter_of
            from briq.cli.files import SetupError

            chapter = (
                None  # briq.testing knows the thesis' modes; a plugin's comes with its chapter
            )
            if task not in THESIS:
                try:
                    chapter = chapter_of(task)
                except SetupError:
                    chapter = None  # briq.testing says what it knows
            r = check_controller(
                list(command),
                chapter=chapter,
                task=task,
                examples=examples,
                arena=arena,
                timeout_s=timeout or 10.0,
                seed=seed,
            )
            click.echo(
                f"ok: {shown} kept every promise over {r.lines} lines "
                f"({r.bad_lines} bad), exit code {r.exit_code}"
            )
    except CheckError as exc:
        if exc.promise == "start":
            raise click.UsageError(str(exc)) from None
        click.echo(f"briq check: {shown} broke a promise: {exc}", err=True)
        return EX_DATAERR
    except ValueError as exc:  # an unknown task, an unusable arena
        raise click.UsageError(str(exc)) from None
    sys.stdout.flush()
    return 0
