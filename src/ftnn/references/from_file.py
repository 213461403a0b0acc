"""Joint-space references read from a file: CSV (a header row) or NPZ, reproduced at its samples.

CSV: a header row ``t`` and every controlled joint's name, in any order; optional columns
``v:<joint>`` [rad/s] and ``a:<joint>`` [rad/s²] give velocities and accelerations (all of a kind
or none of it). NPZ: ``t`` (T,), ``q`` (T, nv) in the robot's joint order (or in the order of an
optional ``joints`` array of names), optional ``v`` and ``a`` of the same shape. Between the
samples, and for the velocities and accelerations a file leaves out, the path is the C² quintic
spline of :mod:`.spline`.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import ParameterError, ResultFileError
from ..io.result_file import read_arrays
from ..validation import did_you_mean
from .spline import PiecewiseQuintic, check_times, knot_derivatives

__all__ = ["from_file"]


class ReferenceFileError(ParameterError):
    """A reference file that cannot be used (names the file and the defect)."""


def _columns(path: Path, header: Sequence[str], joints: Sequence[str]) -> dict[str, int]:
    """Column index of ``t`` and of each ``joint``, ``v:joint``, ``a:joint`` present."""
    names = [h.strip() for h in header]
    if "t" not in names:
        raise ReferenceFileError(f"{path}: no 't' column in the header {names}")
    known = {"t", *joints, *(f"v:{j}" for j in joints), *(f"a:{j}" for j in joints)}
    for n in names:
        if n not in known:
            raise ReferenceFileError(f"{path}: unknown joint column {n!r}{did_you_mean(n, known)}; "
                                     f"joints: {list(joints)}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ReferenceFileError(f"{path}: column(s) {dup} appear more than once")
    missing = [j for j in joints if j not in names]
    if missing:
        raise ReferenceFileError(f"{path}: missing joint column(s) {missing}")
    for kind in ("v", "a"):
        have = [j for j in joints if f"{kind}:{j}" in names]
        if have and len(have) != len(joints):
            lack = [f"{kind}:{j}" for j in joints if j not in have]
            raise ReferenceFileError(f"{path}: {kind}: columns for some joints only; missing {lack}")
    return {n: i for i, n in enumerate(names)}


def _read_csv(path: Path, joints: Sequence[str]) -> dict[str, np.ndarray]:
    with path.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    if len(rows) < 3:
        raise ReferenceFileError(f"{path}: needs a header row and at least 2 samples")
    col = _columns(path, rows[0], joints)
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:]])
    except ValueError as exc:
        raise ReferenceFileError(f"{path}: not a number: {exc}") from None
    if data.ndim != 2 or data.shape[1] != len(col):
        raise ReferenceFileError(f"{path}: every row must have {len(col)} values")
    out = {"t": data[:, col["t"]], "q": data[:, [col[j] for j in joints]]}
    for kind in ("v", "a"):
        if f"{kind}:{joints[0]}" in col:
            out[kind] = data[:, [col[f"{kind}:{j}"] for j in joints]]
    return out


def _read_npz(path: Path, joints: Sequence[str]) -> dict[str, np.ndarray]:
    try:  # the declared sizes checked before anything is decompressed (10¹² rows: refused)
        arrays = read_arrays(path)
    except ResultFileError as exc:
        raise ReferenceFileError(str(exc).replace("a saved result", "a reference (.npz)")
                                 ) from None
    for key in ("t", "q"):
        if key not in arrays:
            raise ReferenceFileError(f"{path}: no {key!r} array (has {sorted(arrays)})")
    order = list(range(len(joints)))
    if "joints" in arrays:
        names = [str(n) for n in arrays["joints"]]
        _columns(path, ["t", *names], joints)
        order = [names.index(j) for j in joints]
    out = {"t": arrays["t"].astype(float).ravel()}
    for key in ("q", "v", "a"):
        if key not in arrays:
            continue
        arr = np.asarray(arrays[key], dtype=float)
        if arr.ndim == 1 and len(joints) == 1:
            arr = arr[:, None]
        if arr.shape != (out["t"].size, len(joints)):
            raise ReferenceFileError(f"{path}: {key!r} must have shape ({out['t'].size}, "
                                     f"{len(joints)}) for joints {list(joints)}, got {arr.shape}")
        out[key] = arr[:, order]
    return out


def from_file(path: str | os.PathLike, joints: Sequence[str]) -> PiecewiseQuintic:
    """The reference in ``path`` (CSV or NPZ, see the module docstring) for ``joints`` (names)."""
    p = Path(path)
    if not p.is_file():
        raise ReferenceFileError(f"reference file not found: {p}")
    data = _read_npz(p, joints) if p.suffix.lower() == ".npz" else _read_csv(p, joints)
    try:
        t = check_times(str(p), data["t"])
    except ParameterError as exc:
        raise ReferenceFileError(str(exc)) from None
    for key in ("q", "v", "a"):
        if key in data and not np.all(np.isfinite(data[key])):
            row, col = np.argwhere(~np.isfinite(data[key]))[0]
            prefix = "" if key == "q" else f"{key}:"
            raise ReferenceFileError(f"{p}: {prefix}{joints[col]} is {data[key][row, col]} at "
                                     f"t = {t[row]:g} s (row {row + 1})")
    v, a = knot_derivatives(t, data["q"])
    return PiecewiseQuintic(times=t, positions=data["q"], velocities=data.get("v", v),
                            accelerations=data.get("a", a))
