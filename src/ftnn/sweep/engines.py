"""Where a sweep's jobs run: a local process pool or a dask.distributed cluster, one interface.

:func:`map_jobs` applies a picklable function to each job and returns the results in the jobs'
order, whichever worker ran them and in whatever order they finished. There is no scheduler
here: ``concurrent.futures.ProcessPoolExecutor`` or dask.distributed's futures do the work.

Progress: on the process pool a worker's job calls :func:`report` as its runs advance, through a
queue the pool's workers are started with; on dask a job counts when it completes.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from queue import Empty
from typing import Any, Literal, TypeVar, get_args

from ..errors import EngineUnavailableError, ParameterError
from ..validation import integer

#: The engines of :func:`map_jobs`.
Engine = Literal["process", "dask"]
ENGINES: tuple[str, ...] = get_args(Engine)

J = TypeVar("J")
R = TypeVar("R")


#: In a pool worker started with a progress queue: that queue (see :func:`report`).
_QUEUE: Any = None


def _start_worker(queue: Any) -> None:
    global _QUEUE
    _QUEUE = queue


def reporting() -> bool:
    """Whether this process reports progress (a pool worker of a sweep with a progress bar)."""
    return _QUEUE is not None


def report(units: int) -> None:
    """In a worker: ``units`` more units of work done (a no-op where nobody listens)."""
    if _QUEUE is not None and units:
        _QUEUE.put(units)


def default_workers() -> int:
    """The number of cores this process may use (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def map_jobs(fn: Callable[[J], R], jobs: Sequence[J], engine: str = "process", *,
             workers: int | None = None, address: str | None = None,
             progress: Callable[[int], None] | None = None,
             units: Callable[[J], int] | None = None) -> list[R]:
    """``[fn(job) for job in jobs]``, computed on ``engine``.

    Args:
        fn: A module-level (picklable) function.
        jobs: Picklable arguments, one per call.
        engine: ``"process"`` (a local process pool) or ``"dask"`` (dask.distributed: the
            scheduler at ``address``, or a LocalCluster of ``workers`` processes).
        workers: Worker processes (default: every core); ignored with an ``address``.
        address: A running dask scheduler, e.g. ``tcp://10.0.0.5:8786`` (dask only).
        progress: Called in this process with each increment of work done: what the workers
            :func:`report` (process pool), or ``units(job)`` when a job completes (dask).
        units: The work in a job (dask's progress); None: 1 per job.

    Raises:
        ParameterError: an unknown engine, a bad worker count, or an address without dask.
        EngineUnavailableError: dask.distributed is not installed (install ``ftnn[dask]``).

    """
    if engine not in ENGINES:
        raise ParameterError(f"engine must be one of {list(ENGINES)}, got {engine!r}")
    if workers is not None:
        integer("workers", workers)
    if address is not None and engine != "dask":
        raise ParameterError(f"a scheduler address ({address!r}) needs engine 'dask', "
                             f"got {engine!r}")
    if not jobs:
        return []
    n = min(workers or default_workers(), len(jobs))
    if engine == "process":
        return _pool_map(fn, jobs, n, progress)
    done = None if progress is None else (lambda job: progress(1 if units is None else units(job)))
    return _dask_map(fn, jobs, n, address, done)


def _pool_map(fn: Callable[[J], R], jobs: Sequence[J], workers: int,
              progress: Callable[[int], None] | None) -> list[R]:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    if progress is None:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            return list(pool.map(fn, jobs))
    queue = multiprocessing.get_context().Queue()
    finished = threading.Event()
    failures: list[BaseException] = []

    def drain() -> None:  # until the pool is done and every report is read
        while not (finished.is_set() and queue.empty()):
            try:
                units = queue.get(timeout=0.1)
            except Empty:
                continue
            try:
                if not failures:
                    progress(units)
            except Exception as exc:  # keep reading, or the workers block on a full pipe
                failures.append(exc)

    listener = threading.Thread(target=drain, daemon=True)
    listener.start()
    try:
        with ProcessPoolExecutor(max_workers=workers, initializer=_start_worker,
                                 initargs=(queue,)) as pool:
            out = list(pool.map(fn, jobs))
    finally:  # the workers have exited (their reports are in the queue) or the pool broke
        finished.set()
        listener.join(timeout=10)
    if failures:
        raise failures[0]
    return out


def _dask_map(fn: Callable[[J], R], jobs: Sequence[J], workers: int, address: str | None,
              done: Callable[[J], None] | None = None) -> list[R]:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise EngineUnavailableError(
            "engine 'dask' needs the optional extra ftnn[dask] (dask.distributed): "
            f"pip install 'ftnn[dask]' ({exc})") from exc
    cluster: Any = None
    if address is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
    try:
        with Client(cluster if cluster is not None else address) as client:
            futures = client.map(fn, list(jobs), pure=False)
            if done is not None:
                from dask.distributed import as_completed

                job_of = {f.key: job for f, job in zip(futures, jobs)}
                for future in as_completed(futures):
                    done(job_of[future.key])
            return list(client.gather(futures))
    finally:
        if cluster is not None:
            cluster.close()
