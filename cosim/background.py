"""Work done in worker processes while the master goes on: a run's CSV, figures and viewer are
written while the next run simulates, and the paper's figures beside the last run's drawing.

:class:`Background` is a :class:`concurrent.futures.ProcessPoolExecutor` of two workers (one on
a single core), started at once so that they import the drawing libraries (matplotlib, plotly:
about half a second) while the master plans and simulates. Workers are forked where the platform
can (Linux), else spawned; they run at a lower priority (``nice`` 10: the simulation keeps its
core) and ignore SIGINT, which the master handles. A task is a picklable
function of no arguments (a :func:`functools.partial` of a module-level function); its
exception reaches :meth:`Background.wait` as it was raised (an ``OSError`` keeps its errno: a
full disk in a worker reads as one). A worker that dies (killed, out of memory) breaks the
pool: the tasks it had not finished, and every later one, are then done in place. With
``COSIM_BACKGROUND=0`` every task runs in place at :meth:`Background.submit`: the same work in
the same order, one process; ``COSIM_BACKGROUND=spawn`` (or ``fork``) chooses how the workers
start.
"""

from __future__ import annotations

import importlib
import logging
import multiprocessing as mp
import os
import signal
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

__all__ = ["ENV", "Background"]

log = logging.getLogger(__name__)

#: Set to 0 to do the background work in place (the same results, one process), or to a start
#: method of :data:`START_METHODS` to use it where the platform has it (default: fork if it can).
ENV = "COSIM_BACKGROUND"
START_METHODS = ("fork", "spawn")


#: Niceness of the workers: the master's simulation keeps its core while they share the rest.
NICENESS = 10


def _start_worker(modules: tuple[str, ...]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(os, "nice"):
        os.nice(NICENESS)
    for m in modules:
        importlib.import_module(m)


def _nothing() -> None:
    return None


class Background:
    """Tasks in worker processes (module doc); a context manager that ends the workers when its
    block ends, cancelling what has not finished if it ends with an exception."""

    def __init__(self, warm: tuple[str, ...] = (), workers: int | None = None) -> None:
        self._tasks: list[tuple[Callable[[], Any], Future[Any]]] = []
        self._pool: ProcessPoolExecutor | None = None
        self._broken: ProcessPoolExecutor | None = None  # a pool that lost a worker
        choice = os.environ.get(ENV, "").strip().lower()
        if choice == "0":
            return
        if choice and choice not in START_METHODS:
            raise ValueError(f"{ENV}={choice!r}: give 0 (write in place), fork or spawn")
        n = workers or min(2, os.cpu_count() or 1)
        method = choice or ("fork" if "fork" in mp.get_all_start_methods() else "spawn")
        self._pool = ProcessPoolExecutor(n, mp_context=mp.get_context(method),
                                         initializer=_start_worker, initargs=(warm,))
        for _ in range(n):  # start every worker now: their imports overlap the simulation
            self._pool.submit(_nothing)

    @property
    def in_place(self) -> bool:
        return self._pool is None

    @property
    def lost_worker(self) -> bool:
        """Whether a worker died (killed, out of memory): the tasks were then done in place."""
        return self._broken is not None

    def _lose_pool(self) -> None:
        log.warning("a background worker died; the results are written in this process")
        self._broken, self._pool = self._pool, None

    def submit(self, task: Callable[[], Any], here: bool = False) -> None:
        """Queue ``task`` for a worker; run it now in this process if the pool is off or
        ``here`` (e.g. its data are too big to be sent: a table on disk)."""
        if self._pool is not None and not here:
            try:
                self._tasks.append((task, self._pool.submit(task)))
                return
            except BrokenProcessPool:
                self._lose_pool()
        task()

    def wait(self) -> None:
        """Wait for every task; the first that failed raises its exception (after all have
        ended). A task a dead worker did not finish is done again, in this process."""
        tasks, self._tasks = self._tasks, []
        failure: BaseException | None = None
        for task, f in tasks:
            e = f.exception()
            if isinstance(e, BrokenProcessPool):
                if self._pool is not None:
                    self._lose_pool()
                try:
                    task()
                except Exception as again:  # noqa: BLE001 - raised after the others
                    e = again
                else:
                    e = None
            failure = failure or e
        if failure is not None:
            raise failure

    def __enter__(self) -> Background:
        return self

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None:
        if self._broken is not None:
            self._broken.shutdown(wait=False, cancel_futures=True)
        if self._pool is None:
            return
        if kind is None:
            self._pool.shutdown(wait=True)
            return
        running = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for p in running:  # abandon the tasks still running
            p.terminate()
            p.join()
