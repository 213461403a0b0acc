"""Reading a saved run (``.npz`` written by :meth:`ftnn.simulation.SimulationResult.save`) without
trusting it.

A result file is a zip archive of ``.npy`` members. Before anything is decompressed, the
archive's directory is read and the members' declared sizes (the zip's uncompressed size and the
shape × item size of each ``.npy`` header) are checked against :data:`MAX_BYTES` and the memory
available, so that a file declaring a terabyte array is refused in microseconds. Every member is
then read (CRC-checked by :mod:`zipfile`) with pickles refused, and the arrays are checked against
each other and the metadata: real floats where floats belong, ``N+1`` rows everywhere, ``t``
finite and increasing at the control period, ``nq``/``nv`` consistent with ``joint_names``,
positive finite periods, a status ftnn writes, provenance a JSON object.

Every fault is one :class:`ftnn.errors.ResultFileError` whose one-line message starts with the
file's path and says what is wrong; no other exception leaves :func:`read_result`.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
import zlib
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ResultFileError
from ..validation import path_kind, shown
from .files import available_memory, has_dtd
from .stream_file import read_stream, stream_dir

#: Largest total of declared (uncompressed) member sizes read from one file [bytes].
MAX_BYTES = 4 * 2**30

#: Relative tolerance on the sample spacing of ``t`` against ``control_dt``.
_DT_RTOL = 1e-6

#: Scalar metadata that must be strings, and those that must be floats.
_TEXT_META = ("robot", "controller", "status", "message", "sensors", "diverged_joint",
              "diverged_quantity")
_FLOAT_META = ("control_dt", "physics_dt", "wall_time", "diverged_at", "diverged_value")


def _fail(path: Path, what: str) -> ResultFileError:
    return ResultFileError(f"{path}: {' '.join(what.split())}")  # one line, whatever it quotes


def _member_header(zf: zipfile.ZipFile,
                   info: zipfile.ZipInfo) -> tuple[tuple[int, ...], np.dtype, int]:
    """The shape, dtype and header length [bytes] an ``.npy`` member declares (only its header
    is decompressed).
    """
    with zf.open(info) as f:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(f)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise ValueError(f"unsupported .npy version {version}")
        return tuple(int(n) for n in shape), np.dtype(dtype), f.tell()


def _declared_sizes(path: Path, zf: zipfile.ZipFile, limit: int) -> None:
    """Refuse members that are not ``.npy`` or whose declared sizes pass ``limit`` in total."""
    infos = zf.infolist()
    bad = [i.filename for i in infos if not i.filename.endswith(".npy")]
    if bad:
        raise _fail(path, f"not a saved result: members {bad} are not .npy arrays")
    total = sum(i.file_size for i in infos)
    declared = 0
    for info in infos:
        shape, dtype, header = _member_header(zf, info)
        if dtype.hasobject:
            raise _fail(path, f"array {info.filename[:-4]!r} holds Python objects (dtype "
                              f"{dtype}); pickled data is never read")
        if any(n < 0 for n in shape):
            raise _fail(path, f"array {info.filename[:-4]!r} declares a negative shape {shape}")
        size = math.prod(shape) * dtype.itemsize
        if size <= limit and header + size != info.file_size:
            raise _fail(path, f"member {info.filename!r} declares {info.file_size} bytes but "
                              f"holds a {dtype} array of shape {shape} ({header + size} bytes)")
        declared += size
    need = max(total, declared)
    if need > limit:
        raise _fail(path, f"declares {need / 2**30:.3g} GiB of arrays, more than the "
                          f"{limit / 2**30:.3g} GiB that may be read (the cap or the memory "
                          "available)")


def read_arrays(path: Path, *, limit: int | None = None) -> dict[str, np.ndarray]:
    """Every array of the archive at ``path``, by name, after the size check (``limit`` [bytes]:
    default the smaller of :data:`MAX_BYTES` and the memory available).

    Raises:
        ResultFileError: not a readable zip of ``.npy`` members, too large, or corrupt.

    """
    if limit is None:
        free = available_memory()
        limit = MAX_BYTES if free is None else min(MAX_BYTES, free)
    try:
        with zipfile.ZipFile(path) as zf:
            _declared_sizes(path, zf, limit)
            data: dict[str, np.ndarray] = {}
            member = "the archive's directory"
            for info in zf.infolist():
                member = repr(info.filename)
                with zf.open(info) as f:
                    data[info.filename[:-4]] = np.lib.format.read_array(f, allow_pickle=False)
            return data
    except ResultFileError:
        raise
    except MemoryError as exc:
        raise _fail(path, "does not fit in memory") from exc
    except (zipfile.BadZipFile, zipfile.LargeZipFile) as exc:
        raise _fail(path, f"not a saved result (.npz): the archive is corrupt ({exc})") from exc
    except (OSError, EOFError, ValueError, zlib.error, NotImplementedError, KeyError,
            TypeError, OverflowError, RuntimeError, UnicodeDecodeError, SyntaxError) as exc:
        # np.lib.format and zipfile raise any of these on damaged members
        where = locals().get("member", "the archive")
        raise _fail(path, f"not a saved result (.npz): {where} is damaged "
                          f"({type(exc).__name__}: {exc})") from exc


def _real(path: Path, name: str, arr: np.ndarray, shape: tuple[int, ...], *,
          finite: bool = True) -> np.ndarray:
    """``arr`` checked to be a real float array of ``shape`` (finite unless said otherwise)."""
    if arr.dtype.kind != "f":
        raise _fail(path, f"array {name!r} must be real floats, got dtype {arr.dtype}")
    if arr.shape != shape:
        raise _fail(path, f"array {name!r} has shape {arr.shape}, expected {shape}")
    if finite and not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise _fail(path, f"array {name!r} holds a non-finite value "
                          f"({arr[tuple(bad)]!r} at index {tuple(int(i) for i in bad)})")
    return arr


def _scalar(path: Path, data: Mapping[str, np.ndarray], key: str) -> Any:
    arr = data[f"meta_{key}"]
    if arr.shape != ():
        raise _fail(path, f"metadata {key!r} must be a single value, got shape {arr.shape}")
    if key == "log_every":  # control periods per logged row
        if arr.dtype.kind not in "iu" or int(arr.item()) < 1:
            raise _fail(path, f"metadata 'log_every' must be an integer ≥ 1, got "
                              f"{arr.item()!r} (dtype {arr.dtype})")
        return int(arr.item())
    if key in _TEXT_META:
        if arr.dtype.kind != "U":
            raise _fail(path, f"metadata {key!r} must be text, got dtype {arr.dtype}")
        return str(arr.item())
    if arr.dtype.kind != "f":
        raise _fail(path, f"metadata {key!r} must be a real float, got {arr.item()!r} "
                          f"(dtype {arr.dtype})")
    value = float(arr.item())
    if key == "diverged_value":  # the offending value itself: NaN, inf or out of bounds
        return value
    may_be_zero = key in ("wall_time", "diverged_at")
    if not math.isfinite(value) or value < 0 or (value == 0 and not may_be_zero):
        raise _fail(path, f"metadata {key!r} must be finite and "
                          f"{'≥' if may_be_zero else '>'} 0, got {value!r}")
    return value


def _joint_names(path: Path, arr: np.ndarray) -> tuple[str, ...]:
    if arr.dtype.kind != "U" or arr.ndim != 1 or arr.size == 0:
        raise _fail(path, f"'joint_names' must be a non-empty list of text, got dtype {arr.dtype} "
                          f"shape {arr.shape}")
    names = tuple(str(n) for n in arr)
    if any(not n for n in names) or len(set(names)) != len(names):
        raise _fail(path, f"'joint_names' must be distinct and non-empty, got {list(names)}")
    return names


def _time(path: Path, t: np.ndarray, control_dt: float) -> int:
    """Check ``t`` (1-D, finite, increasing by ``control_dt``); returns its length N+1."""
    if t.ndim != 1 or t.size == 0:
        raise _fail(path, f"array 't' must be 1-D and non-empty, got shape {t.shape}")
    _real(path, "t", t, t.shape)
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0))
        raise _fail(path, f"'t' must increase, but t[{k + 1}] = {t[k + 1]!r} after "
                          f"t[{k}] = {t[k]!r}")
    off = np.abs(steps - control_dt) > _DT_RTOL * max(control_dt, float(np.abs(t).max()))
    if off.any():
        k = int(np.argmax(off))
        raise _fail(path, f"'t' must advance by control_dt = {control_dt!r} s, but "
                          f"t[{k + 1}] - t[{k}] = {steps[k]!r}")
    return int(t.size)


def check_result(path: Path, data: Mapping[str, np.ndarray], *, arrays: Collection[str],
                 optional: Collection[str], meta: Collection[str],
                 optional_meta: Collection[str], status: Collection[str]) -> dict[str, Any]:
    """The keyword arguments of a :class:`~ftnn.simulation.SimulationResult` built from
    ``data`` (member name → array), after every consistency check.

    ``arrays``/``optional`` name the logged arrays that must/may be present, ``meta`` and
    ``optional_meta`` the scalar metadata (``meta_<name>``), ``status`` the valid statuses.

    Raises:
        ResultFileError: naming the file and the first fault found.

    """
    needed = [*arrays, "joint_names", *(f"meta_{k}" for k in meta)]
    missing = [k for k in needed if k not in data]
    if missing:
        raise _fail(path, f"not a saved result: missing {missing}")
    known = {*arrays, *optional, "joint_names", "meta_provenance",
             *(f"meta_{k}" for k in (*meta, *optional_meta))}
    unknown = [k for k in data if k not in known and not k.startswith(("diag_", "index_"))]
    if unknown:
        raise _fail(path, f"not a saved result: unknown arrays {unknown}")
    out: dict[str, Any] = {k: _scalar(path, data, k) for k in (*meta, *optional_meta)
                           if f"meta_{k}" in data}
    if out["status"] not in status:
        raise _fail(path, f"status must be one of {sorted(status)}, got {out['status']!r}")
    if out["physics_dt"] > out["control_dt"] * (1 + _DT_RTOL):
        raise _fail(path, f"physics_dt = {out['physics_dt']!r} s is longer than control_dt = "
                          f"{out['control_dt']!r} s")
    names = out["joint_names"] = _joint_names(path, data["joint_names"])
    nv = len(names)
    # t advances by the logging period: log_every control periods (1 in files before it)
    rows = _time(path, data["t"], out["control_dt"] * out.get("log_every", 1))
    q = data["q"]
    nq = q.shape[1] if q.ndim == 2 else -1
    if not nv <= nq <= 2 * nv:
        raise _fail(path, f"array 'q' has shape {q.shape}: expected ({rows}, nq) with "
                          f"{nv} ≤ nq ≤ {2 * nv} for the {nv} joints {list(names)}")
    for name in (*arrays, *optional):
        if name in data and name not in ("t", "effort_limit"):
            width = nq if name.startswith("q") else nv
            out[name] = _real(path, name, data[name], (rows, width))
    if "effort_limit" in data:
        limit = out["effort_limit"] = _real(path, "effort_limit", data["effort_limit"], (nv,),
                                            finite=False)
        if np.isnan(limit).any() or (limit < 0).any():
            raise _fail(path, f"'effort_limit' must be ≥ 0 for each joint, got {limit.tolist()}")
    out["t"] = data["t"]
    diagnostics = {}
    for key, arr in data.items():
        if key.startswith("diag_"):
            if arr.dtype.kind not in "fiub" or arr.ndim == 0 or arr.shape[0] != rows:
                raise _fail(path, f"diagnostic {key[5:]!r} must be a real array with {rows} rows, "
                                  f"got dtype {arr.dtype} shape {arr.shape}")
            diagnostics[key[5:]] = arr
    out["diagnostics"] = diagnostics
    indices = {}
    for key, arr in data.items():
        if key.startswith("index_"):  # the running indices of a decimated run: (rows, nv)
            indices[key[6:]] = _real(path, key, arr, (rows, nv))
    out["indices"] = indices
    out["provenance"] = _provenance(path, data.get("meta_provenance"))
    for key in SAVED_URDF_KEYS:
        if key in out["provenance"]:
            check_saved_urdf(path, key, out["provenance"][key], names)
    return out


#: The provenance keys that hold a URDF's text (written by :func:`ftnn.scenario.build.saved_urdfs`).
SAVED_URDF_KEYS = ("urdf_text", "nominal_urdf_text")


def check_saved_urdf(path: Path, key: str, text: object, joint_names: Collection[str]) -> None:
    """Check that provenance ``key`` of the file at ``path`` is a URDF's text (XML whose root is
    ``<robot>``; or an MJCF file's, ``<mujoco>``) that has a moving joint named as each of
    ``joint_names``.

    Raises:
        ResultFileError: naming the file, the key and what is wrong.

    """
    import xml.etree.ElementTree as ET

    where = f"provenance {key!r}"
    if not isinstance(text, str):
        raise _fail(path, f"{where} must be a URDF's text, got {type(text).__name__}")
    _no_dtd(path, where, text)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise _fail(path, f"{where} is not a URDF: not XML ({exc})") from exc
    if root.tag not in ("robot", "mujoco"):
        raise _fail(path, f"{where} is not a URDF: its root element is <{root.tag[:60]}>, "
                          "not <robot>")
    if root.tag == "mujoco":  # MJCF: a joint is a hinge unless it says otherwise
        moving = {str(j.get("name")) for j in root.iter("joint")
                  if j.get("type", "hinge") in ("hinge", "slide")}
    else:
        moving = {str(j.get("name")) for j in root.iter("joint")
                  if j.get("type") not in ("fixed", None)}
    absent = [n for n in joint_names if n not in moving]
    if absent:
        raise _fail(path, f"{where} (robot {shown(root.get('name'))}) has no moving joint "
                          f"{shown(absent)}, which the run has; its moving joints: "
                          f"{shown(sorted(moving), 200)}")


def _no_dtd(path: Path, where: str, text: str) -> None:
    """Refuse a saved URDF text with a ``<!DOCTYPE>``: ftnn never saves one, and its entities
    would be expanded (a billion laughs: megabytes from a few lines) before anything is checked.
    """
    if has_dtd(text):
        raise _fail(path, f"{where} has a <!DOCTYPE> (DTD): a URDF ftnn saved never has one, "
                          "and its entities are not expanded")


def _provenance(path: Path, arr: np.ndarray | None) -> dict[str, Any]:
    if arr is None:
        return {}
    if arr.dtype.kind != "U" or arr.shape != ():
        raise _fail(path, f"metadata 'provenance' must be JSON text, got dtype {arr.dtype}")
    try:
        value = json.loads(str(arr.item()))
    except (ValueError, RecursionError) as exc:
        raise _fail(path, f"metadata 'provenance' is not valid JSON ({exc})") from exc
    if not isinstance(value, dict):
        raise _fail(path, f"metadata 'provenance' must be a JSON object, got "
                          f"{type(value).__name__}")
    return value


def read_result(path: str | os.PathLike, *, arrays: Collection[str], optional: Collection[str],
                meta: Collection[str], optional_meta: Collection[str],
                status: Collection[str]) -> dict[str, Any]:
    """:func:`read_arrays` then :func:`check_result` (the names as there); the arrays returned
    are read-only.

    Raises:
        ResultFileError: the file is missing, unreadable or inconsistent (one line, its path first).

    """
    path = Path(path)
    kind = path_kind(path)
    if kind == "missing" and stream_dir(path).is_dir():  # a streamed run that did not end
        data = streamed_arrays(path)
    elif kind == "missing":
        raise ResultFileError(f"result file not found: {path}")
    elif kind != "a file":  # never opened: a FIFO would block
        raise ResultFileError(f"{path}: is {kind}, not a saved run (.npz)")
    else:
        data = read_arrays(path)
    for arr in data.values():
        arr.setflags(write=False)
    return check_result(path, data, arrays=arrays, optional=optional, meta=meta,
                        optional_meta=optional_meta, status=status)


def streamed_arrays(path: Path) -> dict[str, np.ndarray]:
    """The members a saved run would have, from what a streamed run left in its side folder
    (:func:`ftnn.io.stream_file.read_stream`): its rows so far, ``status`` ``"interrupted"``.
    """
    meta, arrays = read_stream(path)
    data: dict[str, np.ndarray] = dict(arrays)
    t = data.get("t")
    until = f"t = {float(t[-1]):.4f} s" if t is not None and len(t) else "its first sample"
    meta = {**meta, "status": "interrupted", "wall_time": 0.0,
            "message": f"interrupted: the samples streamed up to {until} were kept"}
    for key, value in meta.items():
        if key == "joint_names":
            data["joint_names"] = np.array(value, dtype=str)
        elif key == "provenance":
            data["meta_provenance"] = np.array(json.dumps(value))
        elif key == "effort_limit":
            if value is not None:
                data["effort_limit"] = np.array(value, dtype=float)
        elif isinstance(value, (bool, int, float, str)):
            data[f"meta_{key}"] = np.array(value)
        else:
            raise _fail(path, f"the streamed run's metadata {key!r} is not a single value")
    return data
