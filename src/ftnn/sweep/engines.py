"""Where a sweep's jobs run: a local process pool or a dask.distributed cluster, one interface.

:func:`map_jobs` applies a picklable function to each job and returns the results in the jobs'
order, whichever worker ran them and in whatever order they finished. There is no scheduler
here: ``concurrent.futures.ProcessPoolExecutor`` or dask.distributed's futures do the work.

Progress: on the process pool a worker's job calls :func:`report` as its runs advance, through a
queue the pool's workers are started with (also the parent's evidence that a job is alive: a
job that reports nothing for ``stall`` seconds is treated as lost, :func:`run_jobs`); on dask a
job counts when it completes.

Workers die with their parent: on Linux each pool worker (and each worker of a local Dask
cluster) asks the kernel for SIGKILL when the process that started it dies
(``prctl(PR_SET_PDEATHSIG)``), so a parent killed with SIGKILL leaves no worker behind.
"""

from __future__ import annotations

import contextlib
import ctypes
import itertools
import logging
import os
import signal
import threading
import time
import warnings
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Protocol, TypeVar

from ..errors import EngineUnavailableError, FtnnError, ParameterError, WorkerDiedWarning
from ..registry import BuildContext, Registry
from ..validation import integer

J = TypeVar("J")
R = TypeVar("R")


#: In a pool worker: the queue its progress goes to, as ``(pid, units)`` (see :func:`report`).
_QUEUE: Any = None
#: What a pool worker sends when it starts and ends a job (besides its units of work).
_START, _END = -1, -2
#: Seconds without progress after which a job is treated as lost (its worker stopped or hung),
#: unless a sweep says otherwise (``--stall-timeout``); a run reports at least every 256
#: control steps, a job also when it starts.
DEFAULT_STALL = 120.0
#: How often the parent looks for stalled jobs [s] (at most; and each time a job ends).
_POLL = 0.5


def _start_worker(queue: Any) -> None:
    global _QUEUE
    _QUEUE = queue


def reporting() -> bool:
    """Whether this process reports progress (a worker of a sweep's process pool)."""
    return _QUEUE is not None


def report(units: int) -> None:
    """In a worker: ``units`` more units of work done (a no-op where nobody listens)."""
    if _QUEUE is not None and units:
        _QUEUE.put((os.getpid(), units, None))


def _watched(fn: Callable[[J], R], job: J, token: int) -> R:
    """In a pool worker: ``fn(job)``, said to the parent when it starts and when it ends, as
    ``(pid, _START or _END, token)`` (so that the parent knows which worker is busy, with
    which job, and for how long it has been silent).
    """
    if _QUEUE is not None:
        _QUEUE.put((os.getpid(), _START, token))
    try:
        return fn(job)
    finally:
        if _QUEUE is not None:
            _QUEUE.put((os.getpid(), _END, token))


#: ``prctl`` option: the signal this process gets when its parent dies (linux/prctl.h).
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int | None = None) -> bool:
    """Have the kernel SIGKILL this process when its parent dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``), and exit now if the parent (pid ``parent``) already died.
    Returns whether the kernel took the request (False elsewhere than Linux).
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        taken = libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        return False
    if parent is not None and os.getppid() != parent:  # it died before we asked
        os._exit(1)
    return taken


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
             units: Callable[[J], int] | None = None,
             stall: float | None = None) -> None:
    """Compute ``fn(job)`` for each job on ``engine``, calling ``done(job, result)`` in this
    process as each finishes (in the order they finish).

    ``jobs`` is read lazily: about one job per worker is in flight, so a long iterator of jobs
    costs no memory. A job whose worker process dies (SIGKILL, out of memory) is run again
    once, alone on the process pool (which is recreated: the other jobs that were in flight
    are run again too); if it dies again, ``failed(job, reason)`` is called (None: raise
    :class:`WorkerLostError`). On Dask the scheduler reruns it once (``allowed-failures`` 1
    on a local cluster; a running scheduler's own setting otherwise) before ``failed``.
    A job that makes no progress for ``stall`` seconds (its worker stopped, SIGSTOP, or hung:
    on the pool, no :func:`report` since the job started or last reported; on a local Dask
    cluster, a worker that missed its heartbeats that long) is lost the same way: its worker
    is killed, and the job runs again once before ``failed``. None (default): never; a
    ``stall`` needs an ``fn`` that reports more often than that (a sweep's jobs do, at least
    every 256 control steps: :func:`ftnn.sweep.run_sweep` passes :data:`DEFAULT_STALL`).
    An exception raised by ``fn`` itself propagates. On an interrupt (KeyboardInterrupt,
    :class:`Interrupted`) every worker is stopped before it propagates.

    Other arguments as :func:`map_jobs`.
    """
    _check(engine, workers, address)
    if stall is not None and not (stall > 0 and stall < float("inf")):
        raise ParameterError(f"stall must be a finite number of seconds > 0 (or None), got "
                             f"{stall!r}")
    _run(fn, jobs, engine, lambda _, job, result: done(job, result), failed,
         workers or default_workers(), address, progress, units, stall)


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
         units: Callable[[J], int] | None, stall: float | None) -> None:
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
    if "stall" in ENGINES.keys_of(engine):  # an engine registered elsewhere may not take it
        keys["stall"] = stall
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
         min(workers or default_workers(), len(jobs)), address, progress, units, None)
    return [out[i] for i in range(len(jobs))]


def _start_pool_worker(queue: Any, parent: int) -> None:
    """A pool worker: it dies with its parent (pid ``parent``, :func:`die_with_parent`);
    Ctrl-C (sent to the whole foreground group) is the parent's to handle, and SIGTERM (the
    parent stopping it) ends it at once.
    """
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _start_worker(queue)


def _new_pool(workers: int, queue: Any) -> Any:
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, initializer=_start_pool_worker,
                               initargs=(queue, os.getpid()))


def _processes(pool: Any) -> list[Any]:
    """The worker processes of a ``ProcessPoolExecutor`` (none once it is shut down)."""
    return list((getattr(pool, "_processes", None) or {}).values())


def _stop_pool(pool: Any, procs: list[Any] | None = None) -> None:
    """Stop ``pool`` now: terminate its workers (SIGTERM, with SIGCONT so that a stopped one
    gets it; SIGKILL after 5 s), drop queued jobs (``ProcessPoolExecutor`` has no public way
    to stop running workers before 3.14). ``procs``: its workers, if it was shut down already.
    """
    procs = _processes(pool) if procs is None else procs
    for p in procs:
        if p.is_alive():
            p.terminate()
            with contextlib.suppress(OSError):
                os.kill(p.pid, signal.SIGCONT)
    for p in procs:
        p.join(timeout=5)
        if p.is_alive():
            p.kill()
            p.join(timeout=5)
    pool.shutdown(wait=False, cancel_futures=True)


@dataclass
class _Pool:
    """A process pool with the queue its workers report on and the thread reading it: which
    worker is in a job, and when it last reported (``busy``: pid → ``time.monotonic()``), and
    the jobs (tokens) that started.
    """

    workers: int
    progress: Callable[[int], None] | None
    failures: list[BaseException]
    busy: dict[int, float] = field(default_factory=dict)
    started: set[int] = field(default_factory=set)

    def __post_init__(self) -> None:
        import multiprocessing

        # a SimpleQueue writes at once (no feeder thread): a worker stopped right after it
        # said it started a job has said so
        self.queue = multiprocessing.get_context().SimpleQueue()
        self.closed = threading.Event()
        self.listener = threading.Thread(target=self._listen, daemon=True)
        self.listener.start()
        self.pool = _new_pool(self.workers, self.queue)

    def _listen(self) -> None:  # until the pool is done and every report is read
        while True:
            try:
                if self.queue.empty():
                    if self.closed.is_set():
                        return
                    time.sleep(0.02)
                    continue
                pid, units, token = self.queue.get()
            except (EOFError, OSError, ValueError):  # the queue went with the pool
                return
            if units == _END:
                self.busy.pop(pid, None)
                continue
            if units == _START:
                self.started.add(token)
            self.busy[pid] = time.monotonic()
            if units > 0 and self.progress is not None and not self.failures:
                try:
                    self.progress(units)
                except Exception as exc:  # keep reading, or the workers block on a full pipe
                    self.failures.append(exc)

    def stalled(self, stall: float, waiting: Iterable[tuple[int, float]]) -> list[int]:
        """The workers (pids) in a job that have not reported for ``stall`` seconds; and, if
        a job of ``waiting`` (token, when submitted) has not started ``stall`` seconds after
        it was submitted, every worker not in a job (one of them is stopped or hung while
        holding the pool's queue of jobs: an idle worker would have taken it at once).
        """
        now = time.monotonic()
        mine = {p.pid for p in _processes(self.pool)}
        out = [pid for pid, t in list(self.busy.items()) if now - t > stall and pid in mine]
        if any(token not in self.started and now - t > stall for token, t in waiting):
            out += [pid for pid in mine if pid not in self.busy]
        return out

    def close(self, procs: list[Any] | None = None) -> None:
        """Stop the workers (:func:`_stop_pool`), then read what they reported."""
        _stop_pool(self.pool, procs)
        self.closed.set()
        self.listener.join(timeout=10)
        self.queue.close()

    def finish(self, grace: float | None) -> None:
        """Let the workers exit (each reported all it did), waiting at most ``grace`` seconds
        for one that does not (a worker stopped while idle), then :meth:`close`.
        """
        procs = _processes(self.pool)
        self.pool.shutdown(wait=False)
        deadline = None if grace is None else time.monotonic() + grace
        for p in procs:
            p.join(timeout=None if deadline is None else max(0.0, deadline - time.monotonic()))
        self.close(procs)


def _pool_run(fn: Callable[[J], R], jobs: Iterator[tuple[int, J]], workers: int,
              progress: Callable[[int], None] | None, done: Callable[[int, J, R], None],
              lost: Callable[[J, str], None], stall: float | None = None) -> None:
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    failures: list[BaseException] = []
    pool = _Pool(workers, progress, failures)
    in_flight: dict[Any, tuple[int, J, int]] = {}  # future → (position, job, deaths seen)
    suspects: deque[tuple[int, J, int]] = deque()  # jobs in flight when a worker died
    unsent: deque[tuple[int, J, int]] = deque()  # refused by a pool found broken: never ran
    stalled: list[int] = []  # workers killed for making no progress, not yet seen broken
    sent: dict[Any, tuple[int, float]] = {}  # future → (its token, when it was submitted)
    tokens = itertools.count()

    def submit(item: tuple[int, J, int]) -> bool:
        token = next(tokens)
        try:
            future = pool.pool.submit(_watched, fn, item[1], token)
        except BrokenProcessPool:
            unsent.append(item)
            return False
        in_flight[future] = item
        sent[future] = (token, time.monotonic())
        return True

    def renew() -> None:
        nonlocal pool
        pool.close()
        pool = _Pool(workers, progress, failures)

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
                renew()  # broken with nothing in flight: a new pool for the rest
                continue
            ready, _ = wait(in_flight, timeout=None if stall is None else _POLL,
                            return_when=FIRST_COMPLETED)
            if not ready and stall is not None:
                waiting = [sent[f] for f in in_flight]
                for pid in pool.stalled(stall, waiting):  # killed: the pool breaks, and the
                    pool.busy.pop(pid, None)              # job is a dead worker's
                    stalled.append(pid)
                    with contextlib.suppress(OSError):
                        os.kill(pid, signal.SIGKILL)
                continue
            broken = False
            for future in ready:
                try:
                    result = future.result()
                except BrokenProcessPool:
                    broken = True
                    continue
                position, job, _ = in_flight.pop(future)
                sent.pop(future, None)
                done(position, job, result)
            if broken:  # every job in flight is lost with the pool: run each again, alone
                for future in [f for f in in_flight if f.done() and not f.exception()]:
                    position, job, _ = in_flight.pop(future)
                    done(position, job, future.result())
                alone = len(in_flight) == 1
                rerun = sum(not (deaths >= 1 and alone) for _, _, deaths in in_flight.values())
                what = (f"made no progress for {stall:g} s (stopped or hung) and was killed"
                        if stalled else "died (killed, or out of memory)")
                if rerun:
                    warnings.warn(f"a worker process of the sweep {what}: {rerun} job(s) in "
                                  "flight run again, each alone", WorkerDiedWarning,
                                  stacklevel=2)
                for position, job, deaths in in_flight.values():
                    if deaths >= 1 and alone:
                        lost(job, f"its worker process made no progress for {stall:g} s "
                                  "(stopped or hung), twice" if stalled else
                             "its worker process died twice (killed, or out of memory)")
                    else:
                        suspects.append((position, job, deaths + 1))
                in_flight.clear()
                sent.clear()
                stalled.clear()
                renew()
        pool.finish(stall)  # the workers exit, their reports in the queue
    finally:  # or, on an error or an interrupt, they are stopped
        pool.close()
    if failures:
        raise failures[0]


def _ignore_sigint(*_: Any) -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


#: The loggers of dask.distributed and what it runs on: quiet (CRITICAL) in the parent while a
#: local cluster runs and in its workers, so that the terminal gets ftnn's one-line messages,
#: not their multi-line logs (a worker that died, a heartbeat that met a closing scheduler).
_DASK_LOGGERS = ("distributed", "tornado", "bokeh", "asyncio")


def _dask_loggers() -> list[logging.Logger]:
    """:data:`_DASK_LOGGERS` and every logger below them that exists now: dask's configuration
    gives some their own level (``distributed.client``: warning), which a parent's level does
    not override.
    """
    below = [n for n in logging.root.manager.loggerDict if n.split(".")[0] in _DASK_LOGGERS]
    return [logging.getLogger(name) for name in dict.fromkeys((*_DASK_LOGGERS, *below))]


@contextmanager
def _quiet_loggers() -> Iterator[None]:
    """:func:`_dask_loggers` at CRITICAL for the block, their levels restored after."""
    loggers = _dask_loggers()
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


def _quiet_plugin(parent: int) -> Any:
    """A Dask worker plugin: the local cluster's workers (started again after a death too)
    die with the sweep's process (pid ``parent``, :func:`die_with_parent`), leave Ctrl-C, sent
    to the whole terminal group, to the parent, which closes the cluster; and they log nothing
    below CRITICAL on the terminal they share with the command (a job's own failure reaches
    the parent as the task's error).
    """
    from distributed import WorkerPlugin

    class SigintIgnored(WorkerPlugin):  # type: ignore[misc]
        def setup(self, worker: Any) -> None:
            die_with_parent(parent)
            _ignore_sigint()
            for lg in _dask_loggers():
                lg.setLevel(logging.CRITICAL)

    return SigintIgnored()


def _dask_run(fn: Callable[[J], R], jobs: Iterator[tuple[int, J]], workers: int,
              address: str | None, done: Callable[[int, J, R], None],
              lost: Callable[[J, str], None], finish: Callable[[J], None] | None,
              stall: float | None = None) -> None:
    try:
        import dask
        from dask.distributed import Client, LocalCluster, as_completed
        from distributed.scheduler import KilledWorker
    except ImportError as exc:
        raise EngineUnavailableError(
            "engine 'dask' needs the optional extra ftnn[dask] (dask.distributed): "
            f"pip install 'ftnn[dask]' ({exc})") from exc
    with contextlib.ExitStack() as stack:
        cluster: Any = None
        if address is None:
            stack.enter_context(_quiet_loggers())
            # a task is rerun once after its worker died; one task per worker thread at a
            # time, so that a death is counted against the task that ran, not queued ones; a
            # worker silent for ``stall`` seconds (stopped) is dropped and its task rerun
            config: dict[str, Any] = {"distributed.scheduler.allowed-failures": 1,
                                      "distributed.scheduler.worker-saturation": 1.0}
            if stall is not None:
                config["distributed.scheduler.worker-ttl"] = f"{stall:g}s"
            with dask.config.set(config):
                # no dashboard, and its HTTP server on a free port (the default 8787 may be
                # another's: a multi-line warning)
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=":0",
                                       scheduler_kwargs={"dashboard": False})
            stack.callback(cluster.close)
        client = stack.enter_context(Client(cluster if cluster is not None else address))
        if cluster is not None:
            client.register_plugin(_quiet_plugin(os.getpid()), name="ftnn-sigint-ignored")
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
                said = str(exc).split(". ")[0]  # the task and how often its workers died
                lost(job, f"its worker process died twice (or made no progress for {stall:g} "
                          f"s; {said})" if stall is not None else
                     f"its worker process died twice ({said})")
            else:
                done(position, job, result)
                if finish is not None:
                    finish(job)
            future.release()
            submit()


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
def _process_engine(ctx: BuildContext, *, workers: int,
                    stall: float | None = None) -> Engine:
    """A local process pool (the standard library's), one worker per core by default."""
    def run(fn: Callable[[Any], Any], jobs: Iterator[tuple[int, Any]],
            progress: Callable[[int], None] | None, finished: Callable[[int, Any, Any], None],
            lost: Callable[[Any, str], None], units: Callable[[Any], int] | None) -> None:
        _pool_run(fn, jobs, workers, progress, finished, lost, stall)
    return run


@ENGINES.register("dask")
def _dask_engine(ctx: BuildContext, *, workers: int, address: str | None = None,
                 stall: float | None = None) -> Engine:
    """dask.distributed: a running scheduler at ``address``, else a LocalCluster."""
    def run(fn: Callable[[Any], Any], jobs: Iterator[tuple[int, Any]],
            progress: Callable[[int], None] | None, finished: Callable[[int, Any, Any], None],
            lost: Callable[[Any, str], None], units: Callable[[Any], int] | None) -> None:
        finish = None if progress is None else (
            lambda job: progress(1 if units is None else units(job)))
        _dask_run(fn, jobs, workers, address, finished, lost, finish, stall)
    return run
