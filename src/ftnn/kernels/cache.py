"""numba's on-disk cache of the compiled kernels, made safe against damaged files.

numba keeps, per kernel, an index (``<name>-<line>.py311.nbi``) and one data file per signature
(``….1.nbc``), both pickles, in ``NUMBA_CACHE_DIR`` or ``__pycache__``. Read as numba writes them,
a truncated or bit-flipped file raises an ``UnpicklingError`` (or worse, loads damaged machine
code) in every later process, and a full disk raises ``OSError`` at the first compile.

Here each file's payload is prefixed with :data:`MAGIC` and its SHA-256, checked before
unpickling. A file that fails the check (or cannot be read or rebuilt) is dropped with one
:class:`CacheWarning` per process, and the kernel is compiled again and re-saved; a file written
by plain numba (an index without the prefix) is treated as stale, silently, as numba treats
another version's; a data file is only read through an index of ours, so there it is damage.
A cache that cannot be written (full disk, read-only folder) costs a compile per process, with a
warning, never an exception. Written against numba 0.68's ``numba.core.caching`` (pinned).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import warnings
from typing import Any

from numba.core.caching import FunctionCache, IndexDataCacheFile

from ..errors import FtnnWarning

#: Start of every cache payload ftnn writes (then a 32-byte SHA-256 of the pickle).
MAGIC = b"ftnn-kernel-cache-1:"
_DIGEST = 32


class CacheWarning(FtnnWarning, RuntimeWarning):
    """A compiled-kernel cache file was damaged (rebuilt) or could not be written."""


class _CorruptEntry(Exception):
    """A cache payload whose checksum does not match (the file is damaged)."""


#: Set once a warning was given in this process (one is enough to say what happened).
_WARNED: list[str] = []


def _warn(message: str) -> None:
    if not _WARNED:
        _WARNED.append(message)
        warnings.warn(f"ftnn: {message}", CacheWarning, stacklevel=4)


def _verified(path: str, payload: bytes, *, foreign_ok: bool) -> bytes | None:
    """The pickle inside ``payload`` (None: not written by ftnn, i.e. stale, if ``foreign_ok``).

    Raises:
        _CorruptEntry: the checksum does not match (truncated or altered file).

    """
    if not payload.startswith(MAGIC):
        if foreign_ok and not MAGIC.startswith(payload):  # not ours (a cut-off prefix is)
            return None
        raise _CorruptEntry(f"{path}: not a checksummed cache file ({len(payload)} bytes)")
    body = payload[len(MAGIC):]
    digest, data = body[:_DIGEST], body[_DIGEST:]
    if len(digest) != _DIGEST or hashlib.sha256(data).digest() != digest:
        raise _CorruptEntry(f"{path}: checksum mismatch ({len(payload)} bytes)")
    return data


class _CheckedFile(IndexDataCacheFile):  # type: ignore[misc]  # numba is untyped
    """numba's index and data files, each payload checksummed."""

    def _dump(self, obj: Any) -> bytes:
        data = super()._dump(obj)
        return MAGIC + hashlib.sha256(data).digest() + data

    def _load_index(self) -> dict[Any, str]:
        try:
            with open(self._index_path, "rb") as f:
                version = pickle.load(f)
                payload = f.read()
        except FileNotFoundError:
            return {}
        except (EOFError, pickle.UnpicklingError, ValueError) as exc:
            raise _CorruptEntry(f"{self._index_path}: {exc}") from exc
        if version != self._version:
            return {}
        data = _verified(self._index_path, payload, foreign_ok=True)
        if data is None:
            return {}
        stamp, overloads = pickle.loads(data)
        return overloads if stamp == self._source_stamp else {}  # type: ignore[no-any-return]

    def _load_data(self, name: str) -> Any:
        path = self._data_path(name)
        with open(path, "rb") as f:
            payload = f.read()
        data = _verified(path, payload, foreign_ok=False)  # ours: listed by an index of ours
        return None if data is None else pickle.loads(data)

    def drop_index(self) -> None:
        """Remove the index (its data files are then overwritten by the next save)."""
        try:
            os.unlink(self._index_path)
        except OSError:
            pass


class _CheckedCache(FunctionCache):  # type: ignore[misc]
    """numba's per-function cache with checksummed files; damage is rebuilt, never raised."""

    def __init__(self, py_func: Any) -> None:
        super().__init__(py_func)
        self._checked = _CheckedFile(cache_path=self._cache_path,
                                     filename_base=self._impl.filename_base,
                                     source_stamp=self._impl.locator.get_source_stamp())
        self._cache_file = self._checked

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        """The cached compile result of ``sig``, or None (absent, stale, or damaged: dropped)."""
        try:
            return super().load_overload(sig, target_context)
        except Exception as exc:  # any damage: a checksum, a pickle, a rebuild of the code
            self._checked.drop_index()
            _warn(f"the compiled-kernel cache of {self._py_func.__qualname__} was damaged "
                  f"({type(exc).__name__}: {exc}); it is compiled again and re-saved "
                  f"(cache folder {self._cache_path})")
            return None

    def save_overload(self, sig: Any, data: Any) -> None:
        """Save the compile result ``data`` of ``sig``; a failure is warned about, not raised."""
        try:
            super().save_overload(sig, data)
        except Exception as exc:  # a full disk, a folder made read-only, a damaged index
            self._checked.drop_index()
            _warn(f"the compiled kernels could not be cached in {self._cache_path} "
                  f"({type(exc).__name__}: {exc}); they are compiled again in each process")


def enable_checked_cache(dispatcher: Any) -> None:
    """Give a numba dispatcher (``njit(cache=False)``) the checked on-disk cache.

    Raises:
        RuntimeError: numba finds no writable place for the cache ("no locator available").

    """
    dispatcher._cache = _CheckedCache(dispatcher.py_func)
