"""A sweep's rows on disk as they finish, so that an interrupted sweep keeps them and can resume.

``OUT/plan.json`` holds what defines the sweep (:meth:`ftnn.sweep.plan.Plan.key`: the runs, the
scenarios, the digest of every file they read and ftnn's version; whether runs are batched);
``OUT/rows.jsonl`` one JSON object per finished run, one line each, appended by the parent
process only (the workers send rows back) with one ``write`` per job's rows followed by
``fsync``; ``OUT/sweep.lock`` is held (``flock``) by the one process writing the folder.

A folder is its sweep's own: a store file that is a symbolic link or a folder is refused, not
followed; a second sweep on a folder being written is refused; a ``plan.json`` that is not a
sweep's is refused in one line. On reading, every line of ``rows.jsonl`` is checked against the
plan (:func:`scan_rows`: a JSON object with the keys and types of a row, the index of a run of
the plan with that run's controller, level, amplitude and seed, not a second row of a finished
run); a line that is not is ignored with one :class:`~ftnn.errors.SweepRowWarning` naming it
(its run runs again), and ``--resume`` rewrites the file without it before appending. A torn
last line (a line without its newline: the process was killed mid-write) is such a line.
Appending, rather than a file per run, keeps a million-run sweep to one file of about 0.5 kB a
run.

:func:`check_sweep_fits` refuses, before anything runs, a sweep whose rows would not fit on the
disk or in memory, or whose time (at least the bare loop's) exceeds a stated bound.
"""

from __future__ import annotations

import errno
import fcntl
import json
import math
import os
import re
import shutil
import stat
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import OutputError, ParameterError, SweepRowWarning, SweepStoreError, SweepTooLargeError
from ..io.files import json_ready, write_text
from ..validation import strict_keywords
from .plan import Plan
from .runs import METRICS, is_metric

#: Files of a sweep folder kept between sessions, and the lock of the process writing it.
PLAN_FILE, ROWS_FILE, LOCK_FILE = "plan.json", "rows.jsonl", "sweep.lock"
#: The key of plan.json that is not compared on resume but reused: how the runs were split into
#: jobs (``workers``, ``max_batch``), so that a resumed sweep's jobs are the same as an
#: uninterrupted one's (a run left alone in a job would run unbatched).
LAYOUT = "layout"
#: Statuses of a finished run (a ``failed`` run, whose worker died twice, is run again on resume).
FINISHED = ("ok", "diverged")
#: Every status a row may have.
STATUSES = (*FINISHED, "failed")
#: The keys every row has, each with the test its value passes and what that test asks.
_NUMBER = (lambda v: isinstance(v, int | float) and not isinstance(v, bool), "a number")
_OPTIONAL = (lambda v: v is None or _NUMBER[0](v), "a number or null")
_INT = (lambda v: isinstance(v, int) and not isinstance(v, bool), "an integer")
ROW_KEYS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "index": _INT, "controller": (lambda v: isinstance(v, str), "a string"),
    "perturb": _NUMBER, "amplitude": _OPTIONAL, "seed": _INT,
    "status": (lambda v: v in STATUSES, "one of " + ", ".join(STATUSES)),
}
#: Keys a row may have, with their test (any other key holds a JSON scalar).
_TYPED: dict[str, tuple[Callable[[Any], bool], str]] = {
    **ROW_KEYS, "diverged_at": _OPTIONAL, "wall_s": _OPTIONAL, "cpu_s": _OPTIONAL,
    "message": (lambda v: isinstance(v, str), "a string"),
    "mode": (lambda v: isinstance(v, str), "a string"),
}
#: Problems named in a warning line before "and N more".
_SHOWN = 3


def encode(rows: Iterable[Mapping[str, Any]]) -> bytes:
    """One strict-JSON line per row (NaN and infinities as null)."""
    return b"".join(json.dumps(json_ready(dict(r)), allow_nan=False).encode() + b"\n"
                    for r in rows)


def _kind(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
            type(None): "null"}.get(type(value), "a number")


def check_row(value: Any, plan: Plan | None = None, runs: int | None = None) -> str | None:
    """Why ``value`` (a decoded line of ``rows.jsonl``) is not a row of this sweep, or None.

    A row is a JSON object with :data:`ROW_KEYS` of their types (metrics, times: numbers or
    null; any other key a JSON scalar), the index of a run of the plan (``runs`` of them), and
    that run's controller, level, amplitude and seed (when ``plan`` is given).
    """
    if not isinstance(value, dict):
        return f"{_kind(value)}, not a row object"
    for key in ROW_KEYS:
        if key not in value:
            return f"no {key!r}"
    for key, v in value.items():
        ok, what = _TYPED.get(key, _OPTIONAL if is_metric(key) else (
            lambda x: x is None or isinstance(x, str | int | float), "a JSON scalar"))
        if not ok(v):
            return f"{key!r} is {json.dumps(v)[:40]}, not {what}"
    n = len(plan) if plan is not None else runs
    index = value["index"]
    if n is not None and not 0 <= index < n:
        return f"run {index} is not in this sweep of {n} runs"
    if plan is not None:
        spec = plan[index]
        for key, want in (("controller", spec.label), ("perturb", spec.perturb),
                          ("amplitude", spec.amplitude), ("seed", spec.seed)):
            if value[key] != want:
                return (f"run {index} has {key} {json.dumps(value[key])}, this sweep's "
                        f"{json.dumps(want)}")
    return None


@strict_keywords
@dataclass
class RowScan:
    """What :func:`scan_rows` found in a rows file: the rows by index, the bytes of the lines
    kept (``kept``, in the file's order), the byte length of its whole lines (``good``: a torn
    last line left out) and each line ignored (``problems``: ``line N: why``).
    """

    rows: dict[int, dict[str, Any]] = field(default_factory=dict)
    kept: list[bytes] = field(default_factory=list)
    good: int = 0
    problems: list[str] = field(default_factory=list)

    def warn(self, path: str | os.PathLike) -> None:
        """One :class:`SweepRowWarning` naming the ignored lines (nothing if none were)."""
        if not self.problems:
            return
        shown = "; ".join(self.problems[:_SHOWN]) + (
            f"; and {len(self.problems) - _SHOWN} more" if len(self.problems) > _SHOWN else "")
        warnings.warn(f"{path}: {len(self.problems)} line{'s' * (len(self.problems) > 1)} "
                      f"ignored, not rows of this sweep (their runs run again): {shown}",
                      SweepRowWarning, stacklevel=3)


def scan_rows(data: bytes, plan: Plan | None = None, runs: int | None = None) -> RowScan:
    """Check each line of a rows file's ``data`` (:func:`check_row`): the rows by run index,
    a later row replacing only a ``failed`` one (a run failed, then run again on resume); a
    second row of a finished run, a torn last line (no newline) and a line that is not a row
    of this plan are ignored, each named in ``problems``.
    """
    scan = RowScan()
    lines = data.split(b"\n")
    for n, line in enumerate(lines, start=1):
        last = n == len(lines)
        if last and not line:
            break
        if last:
            scan.problems.append(f"line {n}: torn (no newline: the sweep was killed while "
                                 "writing it)")
            break
        scan.good += len(line) + 1
        try:
            value = json.loads(line)
        except ValueError:
            why: str | None = "not JSON"
        else:
            why = check_row(value, plan, runs)
        if why is None and value["index"] in scan.rows:
            if scan.rows[value["index"]]["status"] != "failed":
                why = f"a second row of run {value['index']}"
        if why is not None:
            scan.problems.append(f"line {n}: {why}")
            continue
        for m in [k for k in value if is_metric(k)] or METRICS:  # a diverged or failed run's
            if value.get(m) is None:                                # were NaN
                value[m] = math.nan
        scan.rows[value["index"]] = value
        scan.kept.append(line + b"\n")
    return scan


def _own_file(path: Path, what: str) -> bool:
    """Whether ``path`` exists as a regular file; a symbolic link or anything but a file is
    refused (a sweep's folder is its own: nothing there is followed elsewhere).
    """
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False
    except OSError as exc:
        raise SweepStoreError(f"cannot read {path}: {exc.strerror or exc}") from exc
    if stat.S_ISLNK(st.st_mode):
        raise SweepStoreError(
            f"{path} is a symbolic link (to {os.readlink(path)}), not the sweep's own {what}: "
            "a sweep does not follow links out of its folder; replace it by the file or choose "
            "another --out")
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise SweepStoreError(f"{path} is {kind}, not a sweep's {what}: remove it or choose "
                              "another --out")
    return True


def _read(path: Path) -> bytes:
    """The bytes of a store file, opened without following a link."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise SweepStoreError(f"{path} is a symbolic link: a sweep does not follow links "
                                  "out of its folder") from exc
        raise SweepStoreError(f"cannot read {path}: {exc.strerror or exc}") from exc
    with os.fdopen(fd, "rb") as f:
        return f.read()


def read_rows(path: str | os.PathLike, plan: Plan | None = None,
              ) -> tuple[dict[int, dict[str, Any]], int]:
    """The rows of ``rows.jsonl`` by run index (:func:`scan_rows`; lines that are not rows of
    ``plan`` ignored with one :class:`SweepRowWarning`) and the byte length of its whole lines.

    Raises:
        SweepStoreError: the path is a symbolic link, a folder or cannot be read.

    """
    path = Path(path)
    if not _own_file(path, "rows file"):
        return {}, 0
    scan = scan_rows(_read(path), plan)
    scan.warn(path)
    return scan.rows, scan.good


def _lock(out: Path) -> int:
    """Hold ``OUT/sweep.lock`` (an exclusive ``flock``, released when this process closes it
    or dies); its text is the holder's pid.

    Raises:
        SweepStoreError: another process holds it (naming its pid), or it is a link.

    """
    path = out / LOCK_FILE
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepStoreError(f"cannot write {out}: {exc.strerror or exc}") from exc
    _own_file(path, "lock file")
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        raise SweepStoreError(f"cannot write {path}: {exc.strerror or exc}") from exc
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError as exc:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
        os.close(fd)
        raise SweepStoreError(
            f"{out} is being written by another sweep (pid {holder}, holding {path}): wait "
            "for it to end, or choose another --out") from exc
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


def differences(old: Any, new: Any, path: tuple[str, ...] = ()) -> list[tuple[str, Any, Any]]:
    """Each leaf where two plans differ: (its key in full, e.g.
    ``scenarios.fidc.control_dt`` or ``inputs.files["/a/arm.urdf"]``, the old value, the new).
    """
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new)):
            if old.get(k, _ABSENT) != new.get(k, _ABSENT):
                out += differences(old.get(k, _ABSENT), new.get(k, _ABSENT), (*path, str(k)))
        return out
    return [(_key_name(path), old, new)]


_ABSENT = object()


def _key_name(path: tuple[str, ...]) -> str:
    name = ""
    for part in path:
        plain = re.fullmatch(r"[A-Za-z_][\w-]*", part) is not None
        name += (("." if name else "") + part) if plain else f"[{json.dumps(part)}]"
    return name


def _value(value: Any, width: int = 100) -> str:
    if value is _ABSENT:
        return "absent"
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= width else text[:width - 1] + "…"


@strict_keywords
class RunStore:
    """The rows of a sweep folder: those kept from earlier sessions, and new ones appended.

    The folder is locked (``sweep.lock``) from here until :meth:`close`.

    Args:
        out: The sweep's folder.
        key: What defines the sweep (JSON values); written to ``plan.json``.
        layout: How the runs are split into jobs (``workers``, ``max_batch``); on resume, the
            earlier session's (:attr:`layout`).
        resume: Continue the sweep in ``out`` (its ``plan.json`` must equal ``key``); otherwise
            start afresh, refusing a folder that holds an unfinished sweep's rows.
        plan: The sweep's runs, against which kept rows are checked (None: their index only).

    Raises:
        ParameterError: nothing to resume, a different sweep to resume (naming each differing
            key in full), or an unfinished sweep that would be overwritten without ``--resume``.
        SweepStoreError: another sweep writes ``out``; a store file is a link, a folder, or a
            ``plan.json`` that is not a sweep's.

    """

    def __init__(self, out: str | os.PathLike, key: Mapping[str, Any], resume: bool,
                 layout: Mapping[str, int] | None = None, plan: Plan | None = None) -> None:
        self.out = Path(out)
        self.key = dict(key)
        self.layout = dict(layout or {})
        self.kept: dict[int, dict[str, Any]] = {}
        self._fd: int | None = None
        self._lock: int | None = _lock(self.out)
        try:
            self._open(resume, plan)
        except BaseException:
            self.close()
            raise

    def _open(self, resume: bool, plan: Plan | None) -> None:
        plan_path, self.path = self.out / PLAN_FILE, self.out / ROWS_FILE
        old = self._read_plan(plan_path)
        old_layout = None if old is None else old.pop(LAYOUT, None)
        has_rows = _own_file(self.path, "rows file")
        if resume:
            if old is None:
                raise ParameterError(f"--resume: {self.out} holds no sweep to resume (no "
                                     f"{PLAN_FILE})")
            differ = differences(old, self.key)
            if differ:
                raise ParameterError(
                    f"--resume: {self.out} holds a different sweep; differing: " + "; ".join(
                        f"{k}: {_value(a)} there, {_value(b)} now" for k, a, b in differ))
            self.layout = old_layout if isinstance(old_layout, dict) else self.layout
            if not has_rows:
                warnings.warn(f"{self.path} is missing: no run of the sweep is kept, every run "
                              "runs", SweepRowWarning, stacklevel=3)
                write_text(self.path, "")
            else:
                scan = scan_rows(_read(self.path), plan, int(self.key.get("runs", 0)))
                scan.warn(self.path)
                self.kept = {i: r for i, r in scan.rows.items() if r["status"] in FINISHED}
                if scan.problems:  # the file holds only this sweep's rows from now on
                    write_text(self.path, b"".join(scan.kept).decode())
        else:
            if old is not None and has_rows:
                runs = old.get("runs")
                runs = runs if isinstance(runs, int) else 0
                scan = scan_rows(_read(self.path), None, runs)
                done = sum(r["status"] in FINISHED for r in scan.rows.values())
                if done < runs:
                    raise ParameterError(
                        f"{self.out} holds an unfinished sweep ({done} of {runs} "
                        "runs): continue it with --resume, or choose another --out")
            write_text(plan_path, json.dumps({**self.key, LAYOUT: self.layout}, indent=1) + "\n")
            write_text(self.path, "")
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_NOFOLLOW
                               | os.O_CLOEXEC)
        except OSError as exc:
            raise SweepStoreError(f"cannot write {self.path}: {exc.strerror or exc}") from exc

    @staticmethod
    def _read_plan(path: Path) -> dict[str, Any] | None:
        if not _own_file(path, "plan"):
            return None
        try:
            plan = json.loads(_read(path))
        except ValueError as exc:
            raise SweepStoreError(f"{path} is not a sweep's plan (not JSON: {exc}): remove it "
                                  "or choose another --out") from exc
        if not isinstance(plan, dict):
            raise SweepStoreError(f"{path} is not a sweep's plan ({_kind(plan)}, not an "
                                  "object): remove it or choose another --out")
        return plan

    def append(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Write ``rows`` at the end of ``rows.jsonl`` in one write, then ``fsync``."""
        if self._fd is None:
            raise OutputError(f"cannot write {self.path}: the sweep's store is closed")
        data = encode(rows)
        try:
            while data:
                data = data[os.write(self._fd, data):]
            os.fsync(self._fd)
        except OSError as exc:
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from exc

    def close(self) -> None:
        """Close the rows file and release the folder's lock (appending afterwards is an
        error; closing twice is not).
        """
        for fd in (self._fd, self._lock):
            if fd is not None:
                os.close(fd)
        self._fd = self._lock = None

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: Bytes of a full-precision row on disk (measured on the two-link arm: 442 in rows.jsonl, 212 in
#: runs.csv, ~500 in sweep.json), and the memory a row takes in the parent until the tables are
#: written (measured: 1.9 kB a row dict in CPython 3.11, plus its text in the tables being
#: written).
_ROW_DISK, _ROW_MEMORY = 1500, 3000


def check_sweep_fits(runs: int, out: str | os.PathLike, *, run_seconds: float,
                     cost: float | None = None, workers: int = 1,
                     max_hours: float | None = None, free_memory: int | None = None) -> None:
    """Refuse a sweep too large for the disk under ``out``, the memory, or ``max_hours``.

    Args:
        runs: Runs in the sweep.
        out: The sweep's folder (its nearest existing ancestor's disk is measured).
        run_seconds: Simulated seconds of all runs [s].
        cost: Wall seconds per simulated second of one run on one core, a lower bound (the
            bare loop's), or None (no time estimate).
        workers: Cores the runs share.
        max_hours: The bound on the estimated wall time [h]; None or 0: no bound.
        free_memory: Memory available [bytes] (None: not checked).

    Raises:
        SweepTooLargeError: with the estimate, what is available and the way out.

    """
    ancestor = Path(out)
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    free_disk = shutil.disk_usage(ancestor).free
    if runs * _ROW_DISK > free_disk:
        raise SweepTooLargeError(
            f"a sweep of {runs} runs needs about {runs * _ROW_DISK / 1e9:.3g} GB in {out} "
            f"({_ROW_DISK} bytes of tables a run), but {free_disk / 1e9:.3g} GB is free: "
            "fewer seeds, levels or controllers")
    if free_memory is not None and runs * _ROW_MEMORY > free_memory:
        raise SweepTooLargeError(
            f"a sweep of {runs} runs holds about {runs * _ROW_MEMORY / 1e9:.3g} GB of rows for "
            f"its tables ({_ROW_MEMORY} bytes a run), but {free_memory / 1e9:.3g} GB of memory "
            "is available: fewer seeds, levels or controllers")
    if cost is not None and max_hours:
        hours = run_seconds * cost / max(workers, 1) / 3600
        if hours > max_hours:
            raise SweepTooLargeError(
                f"a sweep of {runs} runs ({run_seconds:.4g} simulated s) takes at least "
                f"{hours:.3g} h on {workers} workers (the bare loop's {cost:.3g} s per simulated "
                f"second), more than --max-hours {max_hours:g}: fewer runs, or --max-hours 0 "
                "for no bound")
