"""A run streamed to disk as it goes: the side folder ``<FILE.npz>.partial/`` of a long run.

While a streamed run goes (:func:`ftnn.simulation.simulate` with ``stream``), its kept rows
are appended, a chunk at a time, to one raw file per array in the folder ``FILE.npz.partial``:

- ``header.json``: ``{"format": "ftnn-stream", "version": 1, "meta": {...}, "arrays":
  {name: row shape}}`` (``meta``: the run's scalar metadata, as ``meta_<name>`` of a saved
  run; rewritten atomically when an array first appears);
- ``<name>.f64``: the array's rows, little-endian float64, C order, appended and flushed to
  the operating system after every chunk.

When the run ends, the result is saved to ``FILE.npz`` (its arrays read from these files
through memory maps) and the folder removed. If the run is interrupted (killed, Ctrl-C, a
crash), the folder stays: :func:`read_stream` reads every complete row of it (the rows that
every array has), which :meth:`ftnn.simulation.SimulationResult.load` of ``FILE.npz`` returns
marked ``"interrupted"``.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from ..errors import ResultFileError, UnknownKeywordError
from .files import atomic_write

#: The header's format name and version.
FORMAT, VERSION = "ftnn-stream", 1
#: Bytes of one value.
_ITEM = 8
_DTYPE = np.dtype("<f8")


def stream_dir(path: str | os.PathLike) -> Path:
    """The side folder of the ``.npz`` at ``path`` while it is streamed."""
    p = Path(path)
    return p.with_name(p.name + ".partial")


class StreamWriter:
    """Append a run's rows to :func:`stream_dir` of ``path`` (a :class:`ftnn.simulation.recorder.Sink`).

    Args:
        path: The ``.npz`` the run will be saved to.
        meta: Scalar metadata (JSON values) saved in the header.

    A folder left by an earlier run to the same path is replaced.

    """

    def __new__(cls, *args: Any, **kwargs: Any) -> StreamWriter:  # noqa: D102
        unknown = sorted(set(kwargs) - {"path", "meta"})
        if unknown:  # io sits beside ftnn.validation: strict_keywords' message, by hand
            raise UnknownKeywordError(f"StreamWriter: unknown keyword argument(s) {unknown}; "
                                      f"valid: ['path', 'meta']")
        return super().__new__(cls)

    def __init__(self, path: str | os.PathLike, meta: Mapping[str, Any]) -> None:
        self.folder = stream_dir(path)
        if self.folder.exists():
            shutil.rmtree(self.folder)
        self.folder.mkdir(parents=True)
        self._meta = dict(meta)
        self._shapes: dict[str, tuple[int, ...]] = {}
        self._files: dict[str, BinaryIO] = {}
        self._rows = 0
        self._header()

    def _header(self) -> None:
        header = {"format": FORMAT, "version": VERSION, "meta": self._meta,
                  "arrays": {k: list(s) for k, s in self._shapes.items()}}
        text = json.dumps(header)
        atomic_write(self.folder / "header.json", lambda f: f.write(text.encode()))

    def append(self, rows: Mapping[str, np.ndarray]) -> None:
        """Append each array's rows (first axis = row) and flush them to the operating system."""
        new = [k for k in rows if k not in self._shapes]
        for name in new:
            self._shapes[name] = tuple(int(x) for x in np.shape(rows[name])[1:])
            self._files[name] = open(self.folder / f"{name}.f64", "ab")  # noqa: SIM115
        if new:
            self._header()
        m = 0
        for name, block in rows.items():
            arr = np.ascontiguousarray(block, dtype=_DTYPE)
            f = self._files[name]
            f.write(arr.tobytes())
            m = len(arr)
        for f in self._files.values():
            f.flush()
        self._rows += m

    def add(self, name: str, array: np.ndarray) -> None:
        """Write a whole array at once (one known only when the run ends)."""
        self.append({name: array})

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array written so far, as read-only memory maps of its file."""
        return _maps(self.folder, self._shapes)

    def close(self) -> None:
        """Close the files (the folder stays)."""
        for f in self._files.values():
            f.close()

    def remove(self) -> None:
        """Close and delete the folder (after the run has been saved)."""
        self.close()
        shutil.rmtree(self.folder, ignore_errors=True)


def _maps(folder: Path, shapes: Mapping[str, tuple[int, ...]],
          rows: int | None = None) -> dict[str, np.ndarray]:
    """Each array of ``folder`` as a read-only memory map of ``rows`` rows (default: all)."""
    out: dict[str, np.ndarray] = {}
    for name, shape in shapes.items():
        file = folder / f"{name}.f64"
        width = int(np.prod(shape, dtype=np.int64))
        have = file.stat().st_size // (_ITEM * max(width, 1)) if file.exists() else 0
        k = have if rows is None else min(rows, have)
        if k == 0 or width == 0:
            out[name] = np.zeros((k, *shape))
        else:
            out[name] = np.memmap(file, dtype=_DTYPE, mode="r", shape=(k, *shape))
    return out


def read_stream(path: str | os.PathLike) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(metadata, arrays) of what an interrupted run streamed to ``path``'s side folder: every
    row that each array (but those written once, of one row per joint) holds in full.

    Raises:
        ResultFileError: the folder's header is missing, not JSON, or not this format.

    """
    folder = stream_dir(path)
    try:
        header = json.loads((folder / "header.json").read_text())
    except (OSError, ValueError) as exc:
        raise ResultFileError(f"{path}: the streamed run's header {folder / 'header.json'} "
                              f"cannot be read ({exc})") from exc
    if (not isinstance(header, dict) or header.get("format") != FORMAT
            or not isinstance(header.get("meta"), dict)
            or not isinstance(header.get("arrays"), dict)):
        raise ResultFileError(f"{path}: {folder / 'header.json'} is not the header of a "
                              f"streamed ftnn run")
    try:
        shapes = {str(k): tuple(int(x) for x in s) for k, s in header["arrays"].items()}
    except (TypeError, ValueError) as exc:
        raise ResultFileError(f"{path}: {folder / 'header.json'} has a bad array shape "
                              f"({exc})") from exc
    if any(x < 0 for s in shapes.values() for x in s) or "t" not in shapes:
        raise ResultFileError(f"{path}: {folder / 'header.json'} has no time array or a "
                              f"negative shape")
    rows = min(_maps(folder, {k: s}).get(k, np.zeros(0)).shape[0] for k, s in shapes.items())
    return header["meta"], _maps(folder, shapes, rows)
