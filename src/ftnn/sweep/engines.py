"""Where a sweep's jobs run: a local process pool or a dask.distributed cluster, one interface.

:func:`map_jobs` applies a picklable function to each job and returns the results in the jobs'
order, whichever worker ran them and in whatever order they finished. There is no scheduler
here: ``concurrent.futures.ProcessPoolExecutor`` or dask.distributed's futures do the work.

Progress: on the process pool a worker's job calls :func:`report` as its runs advance, through a
queue the pool's workers are started with; on dask a job counts when it completes.
"""

from __future__ import annotations

import os
import signal
import threading
import warnings
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from queue import Empty
from typing import Any, Protocol, TypeVar

from ..errors import EngineUnavailableError, FtnnError, ParameterError, WorkerDiedWarning
from ..registry import BuildContext, Registry
from ..validation import integer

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


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM reached the parent of a sweep (``signum``): stop, keep what finished."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum


@contextmanager
def stop_on_signals(ignore_after: bool = False) -> Iterator[None]:
    """In the main thread: SIGINT and SIGTERM raise :class:`Interrupted` once; any further one
    is ignored until the block ends (the cleanup is not interrupted, and a second Ctrl-C prints
    no traceback), and after it if ``ignore_after`` and one came (a command that is about to
    exit). Elsewhere: does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    came: list[int] = []

    def stop(signum: int, frame: Any) -> None:
        for s in previous:
            signal.signal(s, signal.SIG_IGN)
        came.append(signum)
        if getattr(_HOLDING, "on", False):  # a row being kept: raise when it is
            _HELD.append(signum)
            return
        raise Interrupted(signum)

    for s in previous:
        signal.signal(s, stop)
    try:
        yield
    finally:
        if not (came and ignore_after):
            for s, handler in previous.items():
                signal.signal(s, handler)


#: Signals that came while :func:`_signals_held` held them (raised when the hold ends).
_HELD: list[int] = []
_HOLDING = threading.local()


@contextmanager
def _signals_held() -> Iterator[None]:
    """An interrupt of :func:`stop_on_signals` that comes in this block is raised at its end."""
    if getattr(_HOLDING, "on", False):
        yield
        return
    _HOLDING.on = True
    try:
        yield
    finally:
        _HOLDING.on = False
    if _HELD:
        raise Interrupted(_HELD.pop())


def run_jobs(fn: Callable[[J], R], jobs: Iterable[J], engine: str = "process", *,
             done: Callable[[J, R], None], failed: Callable[[J, str], None] | None = None,
             workers: int | None = None, address: str | None = None,
             progress: Callable[[int], None] | None = None,
             units: Callable[[J], int] | None = None) -> None:
    """Compute ``fn(job)`` for each job on ``engine``, calling ``done(job, result)`` in this
    process as each finishes (in the order they finish).

    ``jobs`` is read lazily: about one job per worker is in flight, so a long iterator of jobs
    costs no memory. A job whose worker process dies (SIGKILL, out of memory) is run again
    once, alone on the process pool (which is recreated: the other jobs that were in flight
    are run again too); if it dies again, ``failed(job, reason)`` is called (None: raise
    :class:`WorkerLostError`). On Dask the scheduler reruns it once (``allowed-failures`` 1
    on a local cluster; a running scheduler's own setting otherwise) before ``failed``.
    An exception raised by ``fn`` itself propagates. On an interrupt (KeyboardInterrupt,
    :class:`Interrupted`) every worker is stopped before it propagates.

    Other arguments as :func:`map_jobs`.
    """
    _check(engine, workers, address)
    _run(fn, jobs, engine, lambda _, job, result: done(job, result), failed,
         workers or default_workers(), address, progress, units)


class WorkerLostError(FtnnError, RuntimeError):
    """A job's worker process died twice (the message says how)."""


def _check(engine: str, workers: int | None, address: str | None) -> None:
    ENGINES.check(engine)
    if workers is not None:
        integer("workers", workers)
    if address is not None and "address" not in ENGINES.keys_of(engine):
        raise ParameterError(f"a scheduler address ({address!r}) needs engine 'dask', "
                             f"got {engine!r}")


def _run(fn: Callable[[J], R], jobs: Iterable[J], engine: str,
         done: Callable[[int, J, R], None], failed: Callable[[J, str], None] | None, n: int,
         address: str | None, progress: Callable[[int], None] | None,
         units: Callable[[J], int] | None) -> None:
    def lost(job: J, reason: str) -> None:
        if failed is None:
            raise WorkerLostError(reason)
        with _signals_held():
            failed(job, reason)

    def finished(position: int, job: J, result: R) -> None:
        with _signals_held():  # a row is kept whole: on disk and in the tables, or in neither
            done(position, job, result)

    keys: dict[str, Any] = {"workers": n}
    if address is not None:
        keys["address"] = address
    run = ENGINES.make(engine, BuildContext(), **keys)
    run(fn, enumerate(jobs), progress, finished, lost, units)


def map_jobs(fn: Callable[[J], R], jobs: Sequence[J], engine: str = "process", *,
             workers: int | None = None, address: str | None = None,
             progress: Callable[[int], None] | None = None,
             units: Callable[[J], int] | None = None) -> list[R]:
    """``[fn(job) for job in jobs]``, computed on ``engine`` (see :func:`run_jobs`).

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
        WorkerLostError: a job's worker died twice.

    """
    _check(engine, workers, address)
    if not jobs:
        return []
    out: dict[int, R] = {}
    _run(fn, jobs, engine, lambda i, _, result: out.__setitem__(i, result), None,
         min(workers or default_workers(), len(jobs)), address, progress, units)
    return [out[i] for i in range(len(jobs))]


def _start_pool_worker(queue: Any) -> None:
    """A pool worker: Ctrl-C (sent to the whole foreground group) is the parent's to handle,
    and SIGTERM (the parent stopping it) ends it at once.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _start_worker(queue)


def _new_pool(workers: int, queue: Any) -> Any:
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, initializer=_start_pool_worker,
                               initargs=(queue,))


def _stop_pool(pool: Any) -> None:
    """Stop ``pool`` now: terminate its workers (SIGTERM, then SIGKILL after 5 s), drop queued
    jobs (``ProcessPoolExecutor`` has no public way to stop running workers before 3.14).
    """
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)
        if p.is_alive():
            p.kill()
            p.join(timeout=5)
    pool.shutdown(wait=False, cancel_futures=True)


def _pool_run(fn: Callable[[J], R], jobs: Iterator[tuple[int, J]], workers: int,
              progress: Callable[[int], None] | None, done: Callable[[int, J, R], None],
              lost: Callable[[J, str], None]) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    queue = multiprocessing.get_context().Queue() if progress is not None else None
    finished = threading.Event()
    failures: list[BaseException] = []

    def drain() -> None:  # until the pool is done and every report is read
        assert queue is not None and progress is not None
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
    if queue is not None:
        listener.start()
    pool = _new_pool(workers, queue)
    in_flight: dict[Any, tuple[int, J, int]] = {}  # future → (position, job, deaths seen)
    suspects: deque[tuple[int, J, int]] = deque()  # jobs in flight when a worker died
    unsent: deque[tuple[int, J, int]] = deque()  # refused by a pool found broken: never ran

    def submit(item: tuple[int, J, int]) -> bool:
        try:
            in_flight[pool.submit(fn, item[1])] = item
        except BrokenProcessPool:
            unsent.append(item)
            return False
        return True

    try:
        while True:
            if suspects:  # alone, so that a second death is the job's own
                if not in_flight:
                    submit(suspects.popleft())
            else:
                while len(in_flight) < workers:
                    if unsent:
                        item = unsent.popleft()
                    else:
                        fresh = next(jobs, None)
                        if fresh is None:
                            break
                        item = (*fresh, 0)
                    if not submit(item):
                        break
            if not in_flight:
                if not unsent:
                    break
                _stop_pool(pool)  # broken with nothing in flight: a new pool for the rest
                pool = _new_pool(workers, queue)
                continue
            ready, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            broken = False
            for future in ready:
                try:
                    result = future.result()
                except BrokenProcessPool:
                    broken = True
                    continue
                position, job, _ = in_flight.pop(future)
                done(position, job, result)
            if broken:  # every job in flight is lost with the pool: run each again, alone
                for future in [f for f in in_flight if f.done() and not f.exception()]:
                    position, job, _ = in_flight.pop(future)
                    done(position, job, future.result())
                alone = len(in_flight) == 1
                rerun = sum(not (deaths >= 1 and alone) for _, _, deaths in in_flight.values())
                if rerun:
                    warnings.warn(f"a worker process of the sweep died (killed, or out of "
                                  f"memory): {rerun} job(s) in flight run again, each alone",
                                  WorkerDiedWarning, stacklevel=2)
                for position, job, deaths in in_flight.values():
                    if deaths >= 1 and alone:
                        lost(job, "its worker process died twice (killed, or out of memory)")
                    else:
                        suspects.append((position, job, deaths + 1))
                in_flight.clear()
                _stop_pool(pool)
                pool = _new_pool(workers, queue)
        pool.shutdown(wait=True)  # the workers exit, their reports in the queue
    finally:  # or, on an error or an interrupt, they are stopped
        _stop_pool(pool)
        finished.set()
        if queue is not None:
            listener.join(timeout=10)
    if failures:
        raise failures[0]


def _ignore_sigint(*_: Any) -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _quiet_plugin() -> Any:
    """A Dask worker plugin: the local cluster's workers (started again after a death too)
    leave Ctrl-C, sent to the whole terminal group, to the parent, which closes the cluster;
    and they log nothing below CRITICAL on the terminal they share with the command (a worker
    whose heartbeat meets the closing scheduler logs a traceback; a job's own failure reaches
    the parent as the task's error).
    """
    import logging

    from distributed import WorkerPlugin

    class SigintIgnored(WorkerPlugin):  # type: ignore[misc]
        def setup(self, worker: Any) -> None:
            _ignore_sigint()
            for name in ("distributed", "tornado"):
                logging.getLogger(name).setLevel(logging.CRITICAL)

    return SigintIgnored()


def _dask_run(fn: Callable[[J], R], jobs: Iterator[tuple[int, J]], workers: int,
              address: str | None, done: Callable[[int, J, R], None],
              lost: Callable[[J, str], None], finish: Callable[[J], None] | None) -> None:
    try:
        import dask
        from dask.distributed import Client, LocalCluster, as_completed
        from distributed.scheduler import KilledWorker
    except ImportError as exc:
        raise EngineUnavailableError(
            "engine 'dask' needs the optional extra ftnn[dask] (dask.distributed): "
            f"pip install 'ftnn[dask]' ({exc})") from exc
    cluster: Any = None
    if address is None:
        # a task is rerun once after its worker died; one task per worker thread at a time,
        # so that a death is counted against the task that ran, not against queued ones
        with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                              "distributed.scheduler.worker-saturation": 1.0}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
    try:
        with Client(cluster if cluster is not None else address) as client:
            if cluster is not None:
                client.register_plugin(_quiet_plugin(), name="ftnn-sigint-ignored")
            window = 2 * max(workers, len(client.scheduler_info().get("workers", ())))
            of: dict[str, tuple[int, J]] = {}
            pending = as_completed()

            def submit() -> None:
                nxt = next(jobs, None)
                if nxt is not None:
                    future = client.submit(fn, nxt[1], pure=False)
                    of[future.key] = nxt
                    pending.add(future)

            for _ in range(window):
                submit()
            for future in pending:
                position, job = of.pop(future.key)
                try:
                    result = future.result()
                except KilledWorker as exc:
                    lost(job, f"its worker process died twice ({exc})")
                else:
                    done(position, job, result)
                    if finish is not None:
                        finish(job)
                future.release()
                submit()
    finally:
        if cluster is not None:
            cluster.close()


class Engine(Protocol):
    """How a sweep engine runs jobs: ``run(fn, numbered jobs, progress, finished, lost,
    units)``, calling ``finished(position, job, result)`` as each job ends and ``lost(job,
    reason)`` for a job whose worker died twice (see :func:`run_jobs`).
    """

    def __call__(self, fn: Callable[[Any], Any], jobs: Iterator[tuple[int, Any]],
                 progress: Callable[[int], None] | None,
                 finished: Callable[[int, Any, Any], None], lost: Callable[[Any, str], None],
                 units: Callable[[Any], int] | None) -> None:
        """Run every job."""


#: Registry: sweep engine name → factory ``(ctx, *, workers, ...)`` of an :class:`Engine`.
ENGINES: Registry[Engine] = Registry("sweep engine")


@ENGINES.register("process")
def _process_engine(ctx: BuildContext, *, workers: int) -> Engine:
    """A local process pool (the standard library's), one worker per core by default."""
    def run(fn: Callable[[Any], Any], jobs: Iterator[tuple[int, Any]],
            progress: Callable[[int], None] | None, finished: Callable[[int, Any, Any], None],
            lost: Callable[[Any, str], None], units: Callable[[Any], int] | None) -> None:
        _pool_run(fn, jobs, workers, progress, finished, lost)
    return run


@ENGINES.register("dask")
def _dask_engine(ctx: BuildContext, *, workers: int, address: str | None = None) -> Engine:
    """dask.distributed: a running scheduler at ``address``, else a LocalCluster."""
    def run(fn: Callable[[Any], Any], jobs: Iterator[tuple[int, Any]],
            progress: Callable[[int], None] | None, finished: Callable[[int, Any, Any], None],
            lost: Callable[[Any, str], None], units: Callable[[Any], int] | None) -> None:
        finish = None if progress is None else (
            lambda job: progress(1 if units is None else units(job)))
        _dask_run(fn, jobs, workers, address, finished, lost, finish)
    return run
