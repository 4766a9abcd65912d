"""Where a sweep's tasks run: here, a local process pool, or a Dask cluster.

``--executor process`` (the default) runs ``--jobs`` worker processes on this machine
(one job: no pool, the tasks run in this process). ``--executor dask --scheduler
ADDRESS`` runs them on dask.distributed (the ``dask`` extra): ``local:N`` starts a
``LocalCluster`` of N single-threaded worker processes here and stops it at the end;
any other value is a running scheduler's address, such as ``tcp://host:8786``, whose
workers must have the same briq and numpy installed (checked before anything runs:
another numpy may round differently, and the records would not be a local run's).

Either way the core sees a :class:`concurrent.futures.Executor`
(:func:`briq.sweeps.run_sweep`), and the results do not depend on which. On Dask a
task whose worker is lost is run again on another worker by the scheduler (up to
its ``allowed-failures``, 3 by default), and a task that raises is retried
:data:`RETRIES` times.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

import click

import briq
from briq.cli.files import SetupError

EXECUTORS = ("process", "dask")
RETRIES = 2
"""Times Dask runs a task again after it raised (a lost worker is the scheduler's to handle)."""
CONNECT_S = 10
"""How long to wait for a remote scheduler before giving up."""


def _local_workers(scheduler: str) -> int:
    text = scheduler.removeprefix("local:")
    if not text.isdigit() or int(text) < 1:
        raise SetupError(f"--scheduler {scheduler}: local:N needs a whole number N >= 1 of workers")
    return int(text)


def _versions() -> tuple[str, str]:
    """briq's and numpy's versions where this runs (on each worker, through ``client.run``)."""
    import numpy

    return briq.__version__, numpy.__version__


@contextlib.contextmanager
def open_executor(kind: str, jobs: int | None, scheduler: str | None) -> Iterator[Executor | None]:
    """The executor of ``--executor``/``--jobs``/``--scheduler``, closed when the block ends.

    Yields ``None`` for one local job (the tasks then run in this process).
    """
    if kind == "process":
        if scheduler is not None:
            raise SetupError("--scheduler is for --executor dask")
        n = jobs or os.cpu_count() or 1
        if n == 1:
            yield None
            return
        with ProcessPoolExecutor(max_workers=n) as pool:
            yield pool
        return
    if jobs is not None:
        raise SetupError("--jobs is for --executor process; Dask's workers are --scheduler's")
    if scheduler is None:
        raise SetupError(
            "--executor dask needs --scheduler: local:N for N workers here, or a scheduler's "
            "address such as tcp://host:8786"
        )
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise SetupError(
            '--executor dask needs dask.distributed: pip install "briq[dask]"'
        ) from None
    with contextlib.ExitStack() as stack:
        client: Any
        if scheduler.startswith("local:"):
            n = _local_workers(scheduler)
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
                )
            )
            client = stack.enter_context(Client(cluster))
        else:
            try:
                client = stack.enter_context(Client(scheduler, timeout=f"{CONNECT_S}s"))
            except (OSError, TimeoutError, ValueError) as exc:
                raise SetupError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        here = _versions()
        versions = client.run(_versions)
        other = {w: tuple(v) for w, v in versions.items() if tuple(v) != here}
        if other:
            w, (b, n) = next(iter(other.items()))
            raise SetupError(
                f"--scheduler {scheduler}: worker {w} has briq {b} and numpy {n}, this is briq "
                f"{here[0]} and numpy {here[1]}: the same on every worker, or the records "
                "could differ from a local run's"
            )
        if not versions:
            click.echo(
                f"briq sweep: the scheduler at {scheduler} has no workers yet; the tasks wait for them",
                err=True,
            )
        yield client.get_executor(pure=False, retries=RETRIES)
