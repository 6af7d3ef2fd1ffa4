"""Where sweep runs execute: a local process pool, or a Dask distributed cluster.

Both expose ``map(fn, items)``: an iterator of ``(item, fn(item))`` in completion order, where
the result is the exception instead when ``fn`` raised, and a :class:`WorkerLost` when the
process running it died more than :data:`MAX_ATTEMPTS` times. Each worker runs one run at a time
with BLAS single-threaded (the runner wraps every run in :func:`wbc.single_threaded_blas`), so
the numbers do not depend on the executor.
"""

from __future__ import annotations

import os
import signal
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

MAX_ATTEMPTS = 3            # a run is retried on a fresh worker this often before it is lost


class WorkerLost(RuntimeError):
    """The worker process running an item died (killed, out of memory, crashed in C code)."""


def _die_with_parent() -> None:
    """Pool initializer (Linux): a worker is killed when its parent dies, so a killed client
    leaves no orphan simulating on."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class LocalPool:
    """``jobs`` worker processes (default one per CPU); ``jobs=1`` runs in this process.

    At most ``2 × jobs`` items are in flight, so a worker that dies costs a retry of those only;
    the pool is then restarted and the sweep goes on.
    """

    def __init__(self, jobs: int | None = None):
        self.jobs = self.slots = jobs or os.cpu_count() or 1
        self.label = f"local pool, {self.jobs} worker{'s' if self.jobs > 1 else ''}"

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        items = list(items)
        if self.jobs == 1 or len(items) <= 1:
            for it in items:
                try:
                    yield it, fn(it)
                except Exception as exc:  # noqa: BLE001 - reported as the item's result
                    yield it, exc
            return
        pending, attempts = deque(items), {}
        while pending:
            pool = ProcessPoolExecutor(max_workers=min(self.jobs, len(pending)), initializer=_die_with_parent)
            inflight: dict = {}
            broken = False
            try:
                while pending or inflight:
                    while pending and not broken and len(inflight) < 2 * self.jobs:
                        it = pending.popleft()
                        inflight[pool.submit(fn, it)] = it
                    if not inflight:
                        break
                    finished, _ = wait(inflight, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        it = inflight.pop(fut)
                        try:
                            result = fut.result()
                        except BrokenProcessPool:
                            broken = True
                            attempts[id(it)] = attempts.get(id(it), 0) + 1
                            if attempts[id(it)] >= MAX_ATTEMPTS:
                                result = WorkerLost(f"worker process died {MAX_ATTEMPTS} times")
                            else:
                                pending.appendleft(it)
                                continue
                        except Exception as exc:  # noqa: BLE001
                            result = exc
                        yield it, result
            finally:
                pool.shutdown(wait=not broken, cancel_futures=True)


def _import(path: str):
    """``"package.module.Name"`` or ``"package.module:Name"`` -> the object."""
    import importlib

    from wbc.errors import ConfigError

    module, _, name = path.replace(":", ".").rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ConfigError("--cluster", path, "an importable cluster class, e.g. dask_jobqueue.SLURMCluster",
                          f"{type(exc).__name__}: {exc}") from None


class DaskExecutor:
    """Runs items as Dask tasks: on the scheduler at ``address`` (``tcp://host:port``); on a
    cluster of class ``cluster`` (e.g. ``dask_jobqueue.SLURMCluster``, built with no arguments so
    its settings come from the Dask configuration, scaled to ``workers``); or on a
    ``distributed.LocalCluster`` of ``workers`` processes (default one per CPU, one thread each).
    A cluster started here is stopped on exit. Use as a context manager."""

    def __init__(self, address: str | None = None, workers: int | None = None, cluster: str | None = None):
        self.address, self.workers, self.cluster_class = address, workers, cluster
        self.client = self.cluster = None
        self.slots = 1                      # runs at once (worker threads), known once connected
        self.label = f"dask scheduler {address}" if address else "dask LocalCluster"

    def __enter__(self) -> DaskExecutor:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            from wbc.errors import WbcError

            raise WbcError("--executor dask needs dask.distributed: pip install 'wbc[dask]'") from None
        if self.address:
            self.client = Client(self.address)
        elif self.cluster_class:
            self.cluster = _import(self.cluster_class)()      # settings from the Dask config files
            self.cluster.scale(self.workers or 1)
            self.client = Client(self.cluster)
            self.client.wait_for_workers(1)
            self.label = f"{self.cluster_class} ({self.cluster.scheduler_address})"
        else:
            n = self.workers or os.cpu_count() or 1
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=None)
            self.client = Client(self.cluster)
            self.label = f"dask LocalCluster, {n} worker{'s' if n > 1 else ''} ({self.cluster.scheduler_address})"
        self.slots = sum(self.client.nthreads().values()) or 1
        return self

    def __exit__(self, *exc) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        futures = {}
        for it in items:
            key = f"wbc-run-{getattr(it, 'run_id', id(it))}"
            futures[self.client.submit(fn, it, key=key, pure=False, retries=0)] = it
        try:
            for fut in as_completed(futures):
                it = futures[fut]
                try:
                    result = fut.result()
                except KilledWorker as exc:
                    result = WorkerLost(f"dask worker died running it ({exc})")
                except Exception as exc:  # noqa: BLE001
                    result = exc
                fut.release()
                yield it, result
        finally:
            for fut in futures:
                fut.cancel()
