"""One way to run tasks: in this process, in a local process pool, or on a Dask cluster.

:func:`open_executor` gives a :class:`Workers`: a :class:`concurrent.futures.Executor` (``submit``
returns a :class:`concurrent.futures.Future`) with its name and number of workers, and a context
manager that closes what it opened.  ``smcgen run``, ``smcgen sweep`` and ``smcgen tune`` use it:

* ``"serial"`` -- :class:`SerialExecutor`, each task runs in this process when it is submitted;
* ``"processes"`` -- a :class:`concurrent.futures.ProcessPoolExecutor` of forked processes (they
  inherit the loaded model files and compiled libraries);
* ``"dask"`` -- ``distributed.Client.get_executor()`` on a new ``LocalCluster`` (scheduler
  ``"local"``) or on the scheduler at an address; each task first loads the client's model files on
  its worker (:func:`smcgen.pipeline.registry.call_with_models`).
"""
from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Callable, Iterable, Iterator

from smcgen.core.params import SmcgenError

from .registry import call_with_models, user_model_sources

__all__ = ["SerialExecutor", "Workers", "open_executor"]


class SerialExecutor(Executor):
    """The executor of one worker: a task runs in this process when it is submitted.

    Examples
    --------
    >>> SerialExecutor().submit(pow, 2, 10).result()
    1024
    """

    def submit(self, fn, /, *args, **kwargs) -> Future:
        """Run ``fn(*args, **kwargs)`` now; its result (or exception) in a done future."""
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except Exception as exc:  # noqa: BLE001 - re-raised by result(); an interrupt propagates at once
            fut.set_exception(exc)
        return fut


class Workers:
    """An open executor with its name and number of workers (made by :func:`open_executor`).

    Parameters
    ----------
    name : str
        ``"serial"``, ``"processes"`` or ``"dask"``.
    workers : int
        Tasks that run at once.
    executor : concurrent.futures.Executor
        The executor the tasks are submitted to.
    wrap : callable, optional
        ``wrap(fn, args) -> (callable, *arguments)``: what is submitted instead of ``fn(*args)``
        (for Dask: load the client's model files first).
    """

    def __init__(self, name: str, workers: int, executor: Executor, wrap: Callable | None = None):
        self.name, self.workers, self.executor = name, workers, executor
        self._wrap = wrap

    def submit(self, fn, *args) -> Future:
        """``fn(*args)`` as a future (on a Dask worker after loading the client's model files)."""
        if self._wrap is not None:
            return self.executor.submit(*self._wrap(fn, args))
        return self.executor.submit(fn, *args)

    def map(self, fn, items: Iterable) -> list:
        """``[fn(item) for item in items]``, computed by the workers, in the order of ``items``."""
        futs = [self.submit(fn, it) for it in items]
        return [f.result() for f in futs]


def _fork_context():
    return mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None


@contextmanager
def open_executor(workers: int | None = None, scheduler: str | None = None, what: str = "--scheduler",
                  dask_workers: int | None = None) -> Iterator[Workers]:
    """The executor of ``workers`` local processes, or of a Dask cluster with ``scheduler``.

    Parameters
    ----------
    workers : int, optional
        Local processes (default: one per core); 1 runs every task in this process.  Ignored with
        ``scheduler``.
    scheduler : str, optional
        ``"local"`` starts a ``distributed.LocalCluster`` (closed on exit); any other text is the
        address of a running scheduler (the client is closed on exit, the cluster kept).
    what : str
        How the error names the option when Dask is missing, e.g. ``"sweep --scheduler"``.
    dask_workers : int, optional
        Worker processes of the LocalCluster (default: one per core).

    Yields
    ------
    Workers
        The open executor; on exit it is shut down (pending tasks cancelled).

    Examples
    --------
    >>> with open_executor(workers=1) as ex:
    ...     ex.name, ex.map(abs, [-1, 2, -3])
    ('serial', [1, 2, 3])
    """
    if scheduler:
        try:
            from distributed import Client, LocalCluster  # optional and heavy: only for a Dask run
        except ImportError:
            raise SmcgenError(f"{what} {scheduler!r} needs dask.distributed: pip install 'smcgen[dask]'") from None
        cluster = None
        if scheduler == "local":
            n = int(dask_workers or os.cpu_count() or 1)
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
        else:
            client = Client(scheduler)
        try:
            n = max(1, len(client.scheduler_info().get("workers", {})))
            models = user_model_sources()  # the workers load the client's model files from these
            yield Workers("dask", n, client.get_executor(pure=False),
                          wrap=lambda fn, args: (call_with_models, models, fn, *args))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
        return
    n = max(1, int(workers or os.cpu_count() or 1))
    if n == 1:
        yield Workers("serial", 1, SerialExecutor())
        return
    ex = ProcessPoolExecutor(max_workers=n, mp_context=_fork_context())
    try:
        yield Workers("processes", n, ex)
    finally:
        ex.shutdown(wait=True, cancel_futures=True)
