"""Compiled kernels of the hot path (numba): the control law and the plant step arithmetic.

One NumPy call on a 7-vector costs about a microsecond of dispatch, whatever it computes; a step
of NNFTC and of the RK4 plant made some 140 of them. These kernels do the same arithmetic in one
compiled call each, between the Pinocchio calls (CRBA, RNEA, ABA, ``computeMinverse``), which stay
Pinocchio's. Each kernel is a plain function of arrays and floats, compiled once per process
(cached on disk by numba), with NumPy's floating-point rules (``error_model="numpy"``: a division
by zero gives inf/NaN, never an exception) and no fast-math, so results agree with the NumPy
formulas they replace to round-off.

The first process after an install does not compile: a kernel whose cache index is missing
runs its NumPy reference (:mod:`ftnn.kernels.reference`) in that process, and one detached
background process (:mod:`ftnn.scenario.warm`, started under an O_EXCL lock file next to the
cache, so processes starting together start one) compiles every kernel into the cache. Numba
writes cache files under a temporary name and renames them (atomic), so concurrent readers see
a whole entry or none. ``FTNN_KERNELS=compile`` compiles on first use instead.

May import: errors only (every stage above may call a kernel).
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba

from .cache import enable_checked_cache

F = TypeVar("F", bound=Callable[..., Any])


#: Set once a kernel could not be cached (then the others are compiled without trying).
_NO_CACHE: list[str] = []


#: ``FTNN_KERNELS``: ``"auto"`` (default: a kernel not in numba's cache yet runs its NumPy
#: reference in this process while a background process compiles it into the cache) or
#: ``"compile"`` (compile on first use, as numba does: the tests, the background process).
MODE_VARIABLE = "FTNN_KERNELS"

#: The kernels that run their NumPy reference in this process (cold cache), by name.
COLD: list[str] = []

#: Set by :func:`compile_now`: every kernel of this process runs compiled from then on.
_COMPILE_NOW: list[bool] = []


def compile_now() -> None:
    """From now on, in this process and the processes it starts, every kernel runs compiled
    (compiled on first use where the cache is cold), never its NumPy reference.

    For computations whose numbers must not depend on the state of the cache (a sweep, whose
    workers may start before or after the background compiler is done; the paper's
    reproduction; the test suite): a cold first run computes with the references, which agree
    with the kernels to round-off, not bit for bit.
    """
    os.environ[MODE_VARIABLE] = "compile"
    _COMPILE_NOW.append(True)
    # a kernel calling another resolves it in its module's globals when numba compiles it:
    # there the compiled dispatcher must stand, not the wrapper (names imported elsewhere keep
    # the wrapper, whose calls now forward to the dispatcher)
    for name, module in list(sys.modules.items()):
        if name.startswith(f"{__name__}.") and module is not None:
            for attr, value in list(vars(module).items()):
                if isinstance(value, _Cold):
                    setattr(module, attr, value.dispatcher)


class _Cold:
    """A kernel whose compiled code is not cached yet: calls go to its NumPy reference
    (:mod:`ftnn.kernels.reference`, the same arithmetic to round-off); the first call starts
    the background compilation (:func:`warm_in_background`). ``dispatcher`` is the kernel.
    """

    def __init__(self, dispatcher: Any) -> None:
        self.dispatcher = dispatcher
        self.__name__ = dispatcher.__name__
        self.__doc__ = dispatcher.__doc__
        self._reference: Callable[..., Any] | None = None

    def __call__(self, *args: Any) -> Any:
        if _COMPILE_NOW:
            return self.dispatcher(*args)
        fn = self._reference
        if fn is None:
            reference = importlib.import_module(f"{__name__}.reference")
            fn = self._reference = getattr(reference, self.__name__)
            warm_in_background(self.dispatcher)
        return fn(*args)


def _cached(dispatcher: Any) -> bool:
    """Whether numba's cache holds an index for this kernel (any signature)."""
    try:
        return Path(dispatcher._cache._cache_file._index_path).exists()
    except AttributeError:  # another numba layout: compile as usual
        return True


_WARMING: list[int] = []  # the background process started by this process, if any


def warm_in_background(dispatcher: Any) -> None:
    """Start, once per cache directory and at most once every 10 minutes (a lock file next to
    the cache index, made with O_EXCL, so processes starting together start one), a detached
    ``python -m ftnn.scenario.warm`` that compiles every kernel into numba's cache.
    """
    if _WARMING:
        return
    _WARMING.append(0)
    try:
        folder = Path(dispatcher._cache._cache_file._index_path).parent
        folder.mkdir(parents=True, exist_ok=True)
        lock = folder / "ftnn-warming.lock"
        if lock.exists() and time.time() - lock.stat().st_mtime < 600:
            return
        lock.unlink(missing_ok=True)
        os.close(os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except OSError:  # another process made the lock first, or nowhere to put it
        return
    env = {**os.environ, MODE_VARIABLE: "compile"}
    proc = subprocess.Popen([sys.executable, "-m", "ftnn.scenario.warm", str(lock)], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    _WARMING[0] = proc.pid


def kernel(fn: F) -> F:
    """``numba.njit`` with the settings every kernel shares (cached, no GIL, NumPy's errors).

    Where numba finds no writable place for its cache (a read-only install and no writable
    home, e.g. some containers), the kernels are compiled in every process instead, with one
    warning that says how to keep them (``NUMBA_CACHE_DIR``). A damaged cache file is rebuilt
    with a warning, and a cache that cannot be written is skipped with one (:mod:`.cache`).

    A kernel not in the cache yet (the first run after an install) is not compiled in the
    process that needs it: calls run its NumPy reference while one background process compiles
    every kernel into the cache for the next runs (``FTNN_KERNELS=compile`` or
    :func:`compile_now` restore numba's compile-on-first-use).
    """
    compiled = numba.njit(cache=False, nogil=True, error_model="numpy")(fn)
    if not _NO_CACHE:
        try:  # numba's cache=True, with files checked before they are trusted (.cache)
            enable_checked_cache(compiled)
            if os.environ.get(MODE_VARIABLE, "auto") != "compile" and not _cached(compiled):
                COLD.append(fn.__name__)
                return _Cold(compiled)  # type: ignore[return-value]
        except RuntimeError as exc:  # numba: "cannot cache function …: no locator available"
            _NO_CACHE.append(str(exc))
            warnings.warn(f"ftnn: numba cannot cache the compiled kernels ({exc}); they are "
                          "compiled again in every process (a few seconds): set NUMBA_CACHE_DIR "
                          "to a writable directory to keep them", RuntimeWarning, stacklevel=2)
    return compiled  # type: ignore[return-value]
