"""File output shared by every writer (results, figures, tables, HTML): atomic writes, a check
that an output path can be written, made before a long run rather than after it, and values made
ready for strict JSON; the memory available to this process.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from types import FrameType
from typing import Any, BinaryIO

from ..errors import OutputError


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], object]) -> Path:
    """Call ``write(fileobj)`` on a temporary file beside ``path``, then rename it into place.

    A reader never sees a half-written file; on any error, Ctrl-C or SIGTERM the temporary file
    is removed and ``path`` is left as it was. Missing parent directories are created. Returns
    ``path``.

    Raises:
        OutputError: the folder cannot be created or written (names the path and the reason).

    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from exc
    try:
        with _removed_on_sigterm(tmp), os.fdopen(fd, "wb") as f:
            write(f)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file normal permissions
        os.replace(tmp, path)
    except BaseException as exc:
        os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from exc
        raise
    return path


@contextlib.contextmanager
def _removed_on_sigterm(tmp: str) -> Iterator[None]:
    """While the block runs, a SIGTERM removes ``tmp`` and then ends the process as SIGTERM
    would have (exit by the signal). Only where SIGTERM has its default action and in the main
    thread (Python runs handlers there only); a program's own handler is left alone.
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield
        return

    def terminate(signum: int, frame: FrameType | None) -> None:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)

    signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_write`); returns ``path``."""
    data = text.encode("utf-8")
    return atomic_write(path, lambda f: f.write(data))


def check_writable(path: str | os.PathLike, *, folder: bool = False) -> Path:
    """Check that ``path`` (a file, or a folder with ``folder=True``) could be written now.

    The nearest existing ancestor must be a writable folder (missing folders below it would be
    created), and ``path`` itself must not be a folder (or, for ``folder``, a file).

    Raises:
        OutputError: naming the path and why it cannot be written.

    """
    path = Path(path)
    if path.exists() and path.is_dir() != folder:
        raise OutputError(f"cannot write {path}: it is {'a file' if folder else 'a folder'}")
    ancestor = path if folder and path.is_dir() else path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputError(f"cannot write {path}: {ancestor} is not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write {path}: permission denied in {ancestor}")
    return path


def available_memory() -> int | None:
    """Memory available to this process [bytes] (Linux ``MemAvailable``), or None if unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def json_ready(x: Any) -> Any:
    """``x`` with every non-finite float as None, through dicts, lists and tuples (strict JSON
    has no NaN or Infinity).
    """
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_ready(v) for v in x]
    return x


class _Doctype(Exception):
    pass


def _refuse_doctype(*_: object) -> None:
    raise _Doctype


def has_dtd(data: str | bytes) -> bool | None:
    """Whether an XML text declares a ``<!DOCTYPE>`` or an entity, found by expat before any
    entity is expanded (a billion laughs is megabytes from a few lines); None for a text expat
    cannot parse (the caller's XML parser says where it is malformed).
    """
    from xml.parsers.expat import ExpatError, ParserCreate

    expat = ParserCreate()
    expat.StartDoctypeDeclHandler = _refuse_doctype
    expat.EntityDeclHandler = _refuse_doctype
    try:
        expat.Parse(data, True)
    except _Doctype:
        return True
    except ExpatError:
        return None
    return False
