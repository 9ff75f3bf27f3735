"""Where a study's points run: in this process (`SerialExecutor`), on a local process pool
(`ProcessExecutor`, `concurrent.futures`) or on a Dask cluster (`DaskExecutor`,
``dask.distributed``; the optional extra ``hydrocomp[distributed]``).

Every executor takes a picklable function and a list of tasks and yields
``(task index, result, error)`` as tasks finish, in any order. ``error`` is None unless the
executor itself lost the task (a worker process died), so that the study records it and goes
on. Functions and tasks go to other processes by pickling: give module-level functions
(the Dask executor also takes lambdas and closures, through cloudpickle).
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from typing import Any

#: What to install for the Dask executor.
DISTRIBUTED_EXTRA = "hydrocomp[distributed]"


class Executor(ABC):
    """Runs tasks and yields ``(index, result, error)`` as they finish."""

    name = "executor"
    workers = 1

    @abstractmethod
    def map(self, fn: Callable[[Any], Any], tasks: Sequence[Any]
            ) -> Iterator[tuple[int, Any, str | None]]:
        """Run ``fn(task)`` for every task."""

    def close(self) -> None:  # noqa: B027 (a no-op unless the executor holds resources)
        """Release processes and connections."""

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "workers": self.workers}

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SerialExecutor(Executor):
    """Everything in this process, one task after the other."""

    name = "serial"

    def map(self, fn: Callable[[Any], Any], tasks: Sequence[Any]
            ) -> Iterator[tuple[int, Any, str | None]]:
        for index, task in enumerate(tasks):
            yield index, fn(task), None


class ProcessExecutor(Executor):
    """A pool of `workers` local processes (``concurrent.futures.ProcessPoolExecutor``,
    started with `start_method`, "spawn" by default: a fresh interpreter per worker, safe
    with the native libraries' threads).

    A worker that dies breaks the whole pool; the tasks that were in flight are then run once
    more on a new pool, and recorded as failed if the new pool breaks too.
    """

    name = "process"

    def __init__(self, workers: int | None = None, start_method: str = "spawn") -> None:
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise ValueError(f"ProcessExecutor: workers must be at least 1, got {workers}")
        self.start_method = start_method
        self._pool: cf.ProcessPoolExecutor | None = None

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = cf.ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context(self.start_method))
        return self._pool

    def map(self, fn: Callable[[Any], Any], tasks: Sequence[Any]
            ) -> Iterator[tuple[int, Any, str | None]]:
        pending = list(range(len(tasks)))
        for attempt in range(2):
            pool = self._pool if self._pool is not None and attempt == 0 else self._new_pool()
            futures = {pool.submit(fn, tasks[i]): i for i in pending}
            lost: list[int] = []
            for future in cf.as_completed(futures):
                index = futures[future]
                try:
                    result = future.result()
                except cf.process.BrokenProcessPool as err:
                    if attempt == 0:
                        lost.append(index)
                        continue
                    yield index, None, f"worker process died: {err}"
                    continue
                yield index, result, None
            if not lost:
                return
            pending = sorted(lost)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def require_distributed() -> Any:
    """The ``dask.distributed`` module, or an ImportError naming the extra to install."""
    try:
        import dask.distributed as distributed
    except ImportError as err:
        raise ImportError(
            f"the Dask executor needs dask.distributed, which is not installed "
            f"({err}); install the extra: pip install '{DISTRIBUTED_EXTRA}'") from None
    return distributed


class DaskExecutor(Executor):
    """Tasks on a Dask cluster: the scheduler at `scheduler` (``"tcp://host:port"``), or a
    `LocalCluster` of `workers` processes with one thread each started here (and stopped by
    `close`). `cluster_options` go to `LocalCluster`.

    A worker that dies is restarted by its nanny and its tasks are rescheduled by Dask; a
    task that keeps killing workers ends with ``KilledWorker``, which the study records as
    that point's error.
    """

    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 **cluster_options: Any) -> None:
        distributed = require_distributed()
        self.scheduler = scheduler
        self._cluster = None
        if scheduler is not None:
            self._client = distributed.Client(scheduler)
        else:
            options = {"n_workers": int(workers or os.cpu_count() or 1),
                       "threads_per_worker": 1, "processes": True,
                       "dashboard_address": None, "silence_logs": logging.ERROR}
            options.update(cluster_options)
            self._cluster = distributed.LocalCluster(**options)
            self._client = distributed.Client(self._cluster)
        self.workers = len(self._client.scheduler_info().get("workers", {})) or int(
            workers or 1)

    @property
    def client(self) -> Any:
        return self._client

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "workers": self.workers,
                "scheduler": self.scheduler or "LocalCluster"}

    def map(self, fn: Callable[[Any], Any], tasks: Sequence[Any]
            ) -> Iterator[tuple[int, Any, str | None]]:
        distributed = require_distributed()
        futures = self._client.map(fn, list(tasks), pure=False)
        index = {future.key: k for k, future in enumerate(futures)}
        try:
            for future in distributed.as_completed(futures):
                k = index[future.key]
                try:
                    result = future.result()
                except Exception as err:  # KilledWorker, lost connection, ...
                    yield k, None, f"{type(err).__name__}: {err}"
                    continue
                finally:
                    future.release()
                yield k, result, None
        finally:
            self._client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(kind: str = "serial", workers: int | None = None,
                  scheduler: str | None = None) -> Executor:
    """An executor by name: ``"serial"``, ``"process"`` or ``"dask"``."""
    if kind == "serial":
        return SerialExecutor()
    if kind == "process":
        return ProcessExecutor(workers)
    if kind == "dask":
        return DaskExecutor(workers, scheduler)
    raise ValueError(f"executor must be 'serial', 'process' or 'dask', got {kind!r}")


__all__ = ["DISTRIBUTED_EXTRA", "DaskExecutor", "Executor", "ProcessExecutor",
           "SerialExecutor", "make_executor", "require_distributed"]
