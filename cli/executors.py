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
its ``allowed-failures``, 3 by default); a task that raises is not retried
(:data:`RETRIES`): it is deterministic, and its error is reported.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

import click

import briq
from briq.cli.files import SetupError

EXECUTORS = ("process", "dask")
RETRIES = 0
"""Times Dask runs a task again after it raised: none, since a task is deterministic (it
would raise again); a lost worker is the scheduler's to handle, which runs its tasks
again elsewhere."""
CONNECT_S = 10
"""How long to wait for a remote scheduler before giving up."""


MAX_LOCAL_WORKERS = 256
"""``local:N`` starts N processes on this machine: more than this is refused, not tried."""


def _local_workers(scheduler: str) -> int:
    text = scheduler.removeprefix("local:")
    if not (text.isascii() and text.isdigit()) or not 1 <= int(text) <= MAX_LOCAL_WORKERS:
        raise SetupError(
            f"--scheduler {scheduler}: local:N needs a whole number N of workers in "
            f"[1, {MAX_LOCAL_WORKERS}]"
        )
    return int(text)


def _worker_init(parent: int) -> None:
    """A pool worker's start (#25 item 9): Ctrl-C is the parent's to handle (a terminal
    sends it to the whole group: the workers would each print a traceback), and the
    worker dies with its parent, even one killed with ``kill -9`` (Linux: the parent's
    death signal; elsewhere, and as a backstop, a thread that watches the parent)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's handler, which a fork copies
    with contextlib.suppress(Exception):  # Linux's prctl(PR_SET_PDEATHSIG, SIGKILL)
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)

    def watch() -> None:
        while os.getppid() == parent:
            threading.Event().wait(0.5)
        os._exit(1)  # the parent is gone: nobody waits for this worker's results

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, name="briq-parent-watch", daemon=True).start()


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while child processes start: they inherit the ignoring (a Python
    started with SIGINT ignored keeps it so), and a terminal's Ctrl-C, which reaches the
    whole process group, no longer prints a traceback from each of them (#25 item 9)."""
    import signal

    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


class WorkerPool(ProcessPoolExecutor):
    """A process pool whose workers ignore Ctrl-C and die with the parent
    (:func:`_worker_init`), and which :meth:`stop` ends at once."""

    def __init__(self, max_workers: int) -> None:
        super().__init__(max_workers=max_workers, initializer=_worker_init,
                         initargs=(os.getpid(),))  # fmt: skip

    def stop(self) -> None:
        """Cancel what has not started and end the workers now, the running tasks too
        (Python 3.14's ``terminate_workers``; 3.11's pool has only a joining shutdown,
        which would wait for every running task)."""
        procs = list((getattr(self, "_processes", None) or {}).values())
        manager = getattr(self, "_executor_manager_thread", None)
        for proc in procs:
            with contextlib.suppress(Exception):
                proc.terminate()
        if manager is not None:  # it marks every future broken: none is cancelled under it
            manager.join(timeout=2.0)
        self.shutdown(wait=False)


def check_executor(kind: str, jobs: int | None, scheduler: str | None) -> None:
    """Refuse options that do not go together, before anything is opened or run."""
    if kind == "process":
        if scheduler is not None:
            raise SetupError("--scheduler is for --executor dask")
        return
    if jobs is not None:
        raise SetupError("--jobs is for --executor process; Dask's workers are --scheduler's")
    if scheduler is None:
        raise SetupError(
            "--executor dask needs --scheduler: local:N for N workers here, or a scheduler's "
            "address such as tcp://host:8786"
        )
    if scheduler.startswith("local:"):
        _local_workers(scheduler)


def _connect(scheduler: str) -> Any:
    """A Client of the scheduler at ``scheduler``, or a SetupError within about
    :data:`CONNECT_S` seconds: Dask's own timeout covers the connection, not a peer that
    accepts and then says nothing, or something that is no Dask scheduler at all."""
    from distributed import Client

    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = Client(scheduler, timeout=f"{CONNECT_S}s")
        except BaseException as exc:
            box["error"] = exc

    thread = threading.Thread(target=connect, name="briq-dask-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_S + 5)
    if thread.is_alive():
        raise SetupError(
            f"--scheduler {scheduler}: no Dask scheduler answered within {CONNECT_S + 5} s"
        )
    if "error" in box:
        exc = box["error"]
        raise SetupError(
            f"--scheduler {scheduler}: cannot connect to a Dask scheduler: "
            f"{type(exc).__name__}: {exc}"
        )
    return box["client"]


def _versions() -> tuple[str, str]:
    """briq's and numpy's versions where this runs (on each worker, through ``client.run``)."""
    import numpy

    return briq.__version__, numpy.__version__


@contextlib.contextmanager
def open_executor(kind: str, jobs: int | None, scheduler: str | None) -> Iterator[Executor | None]:
    """The executor of ``--executor``/``--jobs``/``--scheduler``, closed when the block ends.

    Yields ``None`` for one local job (the tasks then run in this process).
    """
    check_executor(kind, jobs, scheduler)
    if kind == "process":
        n = jobs or os.cpu_count() or 1
        if n == 1:
            yield None
            return
        with WorkerPool(n) as pool:
            yield pool
        return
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
            with _sigint_ignored():  # the workers start with Ctrl-C ignored: it is ours to handle
                cluster = stack.enter_context(
                    LocalCluster(
                        n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
                    )
                )
            client = stack.enter_context(Client(cluster))
        else:
            client = stack.enter_context(_connect(scheduler))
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


class Terminated(Exception):
    """SIGTERM arrived: stop as for Ctrl-C, keeping the finished tasks."""


@contextlib.contextmanager
def stop_on_signals(executor: Any) -> Iterator[None]:
    """While a sweep or a calibration runs, SIGINT raises KeyboardInterrupt and SIGTERM
    :class:`Terminated` in the main thread, after a process pool's workers were stopped
    (:meth:`~briq.cli.executors.WorkerPool.stop`: the running tasks too, so the exit
    does not wait for them, #25 item 9)."""

    def handler(signum: int, frame: Any) -> None:
        if isinstance(executor, WorkerPool):
            executor.stop()
        raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
