"""`briq sweep`: a parameter sweep (:mod:`briq.sweeps`), its journal, progress and table.

With ``--json FILE`` each finished task's records are appended to FILE at once (one
write, flushed and synced), so a sweep cut short keeps every finished (cell, seed);
at the end FILE is rewritten atomically in the canonical order (cell, seed, mode,
episode), so the finished file is the same bytes whatever ran the tasks.
``--resume FILE`` reads FILE (a last line cut short is dropped), keeps the complete
(cell, seed) pairs of this very sweep (:func:`briq.sweeps.finished`; anything else
is refused, nothing is dropped silently), rewrites FILE with just those, and runs
the rest, journalling into FILE as before.
"""

from __future__ import annotations

import contextlib
import errno
import os
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import IO, Any

import click

from briq import codec, sweeps
from briq.cli.chapters import design_of, registry
from briq.cli.executors import Terminated, check_executor, open_executor, stop_on_signals
from briq.cli.files import SetupError, hold_output, read_mapping, require_folder
from briq.cli.progress import bar as progress_bar
from briq.cli.run import reported
from briq.cli.statefile import write_atomic
from briq.experiments import ExperimentSetup, Sweepable, json_lines_bytes, table_lines

EX_IOERR, EX_TEMPFAIL, EX_INTERRUPTED, EX_TERMINATED = 74, 75, 130, 143


def _lost_worker(exc: BaseException) -> bool:
    """A worker died under the task (a process pool broken, Dask out of retries): not briq's
    bug and not the input's; the finished tasks are kept, and ``--resume`` goes on."""
    return isinstance(exc, BrokenProcessPool) or type(exc).__name__ == "KilledWorker"


def read_journal(path: str) -> list[Any] | None:
    """The records of an earlier run's FILE, or None if it does not exist.

    A last line without its newline that is not JSON, after at least one record, is a
    write cut short and is dropped; any other line that is not JSON is refused, naming
    it (so a file that never was a journal is never taken for one and replaced). FILE is
    read as :func:`briq.cli.files.bounded_lines` reads a log: a regular file (a FIFO or a
    device is refused, not waited on) of at most 1 GiB (``MAX_RECORDS_BYTES``), each
    line at most 1 MiB (``briq.codec.MAX_LINE_BYTES``).
    """
    from briq.cli.files import MAX_RECORDS_BYTES, bounded_lines
    from briq.data import DataFileError

    if not os.path.exists(path):  # a link to no file too, as before
        return None
    out = []
    try:
        for n, raw, last in bounded_lines(path, MAX_RECORDS_BYTES, "a sweep's records"):
            if not raw.strip():
                continue
            try:
                out.append(codec.loads(raw))
            except codec.JsonError as exc:
                if last and out:  # the last line, no newline after it: cut short
                    break
                raise SetupError(
                    f"resume {path}: line {n} is not JSON ({exc}): not the records of a sweep"
                ) from None
    except DataFileError as exc:
        raise SetupError(f"resume {exc}") from None
    return out


def _write(path: str, data: bytes, what: str) -> None:
    try:
        write_atomic(Path(path), data)
    except OSError as exc:
        raise SetupError(f"{what} {path}: cannot write: {exc.strerror or exc}") from None


def _journal(stack: contextlib.ExitStack[Any], path: str, what: str) -> IO[bytes]:
    """The journal, unbuffered: a task's records go to the file in :func:`_append`'s
    writes, and closing it never writes again (on a full disk the close would fail
    too, and hide the message that says what was kept, #25)."""
    try:
        return stack.enter_context(open(path, "ab", buffering=0))
    except OSError as exc:
        raise SetupError(f"{what} {path}: cannot open: {exc.strerror or exc}") from None


def _append(journal: IO[bytes], data: bytes) -> None:
    """Write all of ``data`` to the unbuffered journal, then sync it."""
    view = memoryview(data)
    while view:
        n = journal.write(view)
        if not n:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        view = view[n:]
    os.fsync(journal.fileno())


def _plan(name: str, kw: dict[str, Any]) -> sweeps.SweepPlan:
    """The sweep the options ask for, every cell checked (a SetupError otherwise)."""
    experiment = design_of(name)
    if not isinstance(experiment, Sweepable):
        known = ", ".join(sweeps.sweepable(registry().by_mode.values()))
        raise SetupError(f"sweep {name}: experiment {name} has no sweep (these do: {known})")
    axes = [sweeps.parse_axis(s) for s in kw["sets"]]
    modes = kw["modes"] or None
    wrong = [m for m in modes or () if m not in experiment.arms]
    if wrong:
        raise SetupError(f"--mode {wrong[0]}: not a mode of {name} ({', '.join(experiment.arms)})")
    given = {"arena": kw["arena"], "rulebase": kw["rulebase"], "config": kw["config_file"],
             "sim-config": kw["sim_config"]}  # fmt: skip
    refused = [f"--{k}" for k, v in given.items()
               if v is not None and k.replace("sim-config", "sim") not in experiment.takes]  # fmt: skip
    if refused:
        takes = ", ".join(
            f"--{k}" for k in given if k.replace("sim-config", "sim") in experiment.takes
        )
        raise SetupError(
            f"{', '.join(refused)}: not an option of sweep {name} (it takes {takes or 'none'})"
        )
    config, sim_config = kw["config_file"], kw["sim_config"]
    setup = ExperimentSetup(
        kw["seeds"], kw["seed"], kw["episodes"], arena=kw["arena"], rulebase=kw["rulebase"],
        config=None if config is None else read_mapping(config, "config"),
        config_source=f"config {config}",
        sim=None if sim_config is None else read_mapping(sim_config, "sim-config"),
        sim_source=f"sim-config {sim_config}",
    )  # fmt: skip
    return sweeps.plan_sweep(
        name, axes, design=kw["design"], modes=modes, seeds=kw["seeds"],
        episodes=kw["episodes"], seed=kw["seed"], setup=setup, experiment=experiment,
    )  # fmt: skip


def sweep_command(name: str, **kw: Any) -> int:
    """`briq sweep NAME --set NAME=V1,V2 …`: run, journal, print the summary."""

    def body(stack: contextlib.ExitStack[Any]) -> int:
        path, resume = kw["json_path"], kw["resume"]
        if (
            resume is not None
            and path is not None
            and Path(path).resolve() != Path(resume).resolve()
        ):
            raise SetupError("--resume FILE writes FILE: give --json the same file or leave it out")
        path = resume or path
        require_folder(path, "resume" if resume is not None else "json")
        if resume is None and path is not None and os.path.lexists(path):
            raise SetupError(
                f"json {path}: the file exists; give --resume {path} to go on with it (a "
                "finished sweep runs nothing again), or another name"
            )
        check_executor(kw["executor"], kw["jobs"], kw["scheduler"])
        try:
            plan = _plan(name, kw)
        except sweeps.SweepError as exc:
            raise SetupError(str(exc)) from None
        what = "resume" if resume is not None else "json"
        if path is not None:
            hold_output(stack, path, f"{what} file", "briq sweep",
                        "two sweeps on one file would mix or lose each other's records")  # fmt: skip
        done: dict[tuple[int, int], tuple[dict[str, Any], ...]] = {}
        earlier = None
        if resume is not None:
            earlier = read_journal(resume)
            try:
                done = sweeps.finished(plan, earlier or [])
            except sweeps.SweepError as exc:
                raise SetupError(f"resume {resume}: {exc}") from None
        executor = stack.enter_context(open_executor(kw["executor"], kw["jobs"], kw["scheduler"]))
        if path is not None:  # the journal starts as the finished pairs (or empty)
            _write(path, json_lines_bytes([r for k in sorted(done) for r in done[k]]), what)
        journal = _journal(stack, path, what) if path is not None else None
        todo = plan.n_tasks - len(done)
        before = (
            f", {len(done)} finished before" if done
            else f" ({resume} does not exist yet)" if resume is not None and earlier is None
            else ""
        )  # fmt: skip
        click.echo(
            f"briq sweep {name}: {len(plan.cells)} cells ({plan.design}) x {plan.seeds} seeds "
            f"x {plan.episodes} episodes, modes {', '.join(plan.modes)}, root seed {plan.root_seed}; "
            f"{todo} tasks to run{before}"
        )
        bar = stack.enter_context(progress_bar(todo, "tasks", kw["quiet"]))
        wins = [0, 0]

        def on_task(d: sweeps.TaskDone) -> None:
            if journal is not None:
                try:
                    _append(journal, json_lines_bytes(list(d.records)))
                except OSError as exc:
                    raise SetupError(
                        f"{what} {path}: cannot append a finished task: {exc.strerror or exc}; "
                        f"the {len(done) + bar.pos} tasks before it are there: free some space, then "
                        f"--resume {path} goes on",
                        EX_IOERR,
                    ) from None
            wins[0] += sum(r["outcome"] == "success" for r in d.records)
            wins[1] += len(d.records)
            bar.label = f"cell {d.cell} seed {d.seed} done, success {wins[0]}/{wins[1]}"
            bar.update(1)

        try:
            with stop_on_signals(executor):
                result = sweeps.run_sweep(plan, executor=executor, done=done, on_task=on_task)
        except (KeyboardInterrupt, Terminated) as exc:
            where = f"; the finished tasks are in {path}: --resume {path} goes on" if path else ""
            how = "terminated" if isinstance(exc, Terminated) else "interrupted"
            click.echo(f"\nbriq sweep: {how} after {bar.pos} of {todo} tasks{where}", err=True)
            return EX_TERMINATED if isinstance(exc, Terminated) else EX_INTERRUPTED
        except Exception as exc:
            if not _lost_worker(exc):
                raise
            where = f"; the finished tasks are in {path}: --resume {path} goes on" if path else ""
            click.echo(f"briq sweep: a worker was lost ({type(exc).__name__}: {exc}) after "
                       f"{bar.pos} of {todo} tasks{where}", err=True)  # fmt: skip
            return EX_TEMPFAIL
        for line in table_lines(result.rows()):
            click.echo(line)
        if path is not None:
            if journal is not None:
                journal.close()
            try:
                write_atomic(Path(path), json_lines_bytes(result.records))
            except OSError as exc:
                raise SetupError(
                    f"{what} {path}: cannot write the records in order: {exc.strerror or exc}; "
                    f"the file holds every record, in the order the tasks finished",
                    EX_IOERR,
                ) from None
            click.echo(f"records: {path}")
        return 0

    return reported("sweep", body)
