"""A sweep's rows on disk as they finish, so that an interrupted sweep keeps them and can resume.

``OUT/plan.json`` holds what defines the sweep (:meth:`ftnn.sweep.plan.Plan.key` and whether runs
are batched); ``OUT/rows.jsonl`` one JSON object per finished run, one line each, appended by the
parent process only (the workers send rows back) with one ``write`` per job's rows followed by
``fsync``. A reader (:func:`read_rows`) ignores a torn last line (a line without its newline, or
one that is not JSON: the process was killed mid-write), and :class:`RunStore` cuts such a line
off before it appends. Appending, rather than a file per run, keeps a million-run sweep to one
file of about 0.5 kB a run.

:func:`check_sweep_fits` refuses, before anything runs, a sweep whose rows would not fit on the
disk or in memory, or whose time (at least the bare loop's) exceeds a stated bound.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..errors import OutputError, ParameterError, SweepTooLargeError
from ..io.files import json_ready, write_text
from ..validation import strict_keywords
from .runs import METRICS, is_metric

#: Files of a sweep folder kept between sessions.
PLAN_FILE, ROWS_FILE = "plan.json", "rows.jsonl"
#: The key of plan.json that is not compared on resume but reused: how the runs were split into
#: jobs (``workers``, ``max_batch``), so that a resumed sweep's jobs are the same as an
#: uninterrupted one's (a run left alone in a job would run unbatched).
LAYOUT = "layout"
#: Statuses of a finished run (a ``failed`` run, whose worker died twice, is run again on resume).
FINISHED = ("ok", "diverged")


def encode(rows: Iterable[Mapping[str, Any]]) -> bytes:
    """One strict-JSON line per row (NaN and infinities as null)."""
    return b"".join(json.dumps(json_ready(dict(r)), allow_nan=False).encode() + b"\n"
                    for r in rows)


def _decode(line: bytes) -> dict[str, Any]:
    r: dict[str, Any] = json.loads(line)
    for m in [k for k in r if is_metric(k)] or METRICS:  # a diverged or failed run's were NaN
        if r.get(m) is None:
            r[m] = math.nan
    return r


def read_rows(path: str | os.PathLike) -> tuple[dict[int, dict[str, Any]], int]:
    """The rows of ``rows.jsonl`` by run index (a later row of an index replaces an earlier
    one) and the byte length of its whole lines (a torn last line is ignored).

    Raises:
        OutputError: a line before the last is not a row (the file is not one of ours).

    """
    data = Path(path).read_bytes() if Path(path).exists() else b""
    rows: dict[int, dict[str, Any]] = {}
    good = 0
    lines = data.split(b"\n")
    for n, line in enumerate(lines[:-1]):  # the piece after the last newline is torn or empty
        try:
            r = _decode(line)
            rows[int(r["index"])] = r
        except (ValueError, KeyError, TypeError) as exc:
            if n == len(lines) - 2:  # the last line: torn by a kill mid-write
                break
            raise OutputError(f"{path}: line {n + 1} is not a sweep row ({exc})") from exc
        good += len(line) + 1
    return rows, good


@strict_keywords
class RunStore:
    """The rows of a sweep folder: those kept from earlier sessions, and new ones appended.

    Args:
        out: The sweep's folder.
        key: What defines the sweep (JSON values); written to ``plan.json``.
        layout: How the runs are split into jobs (``workers``, ``max_batch``); on resume, the
            earlier session's (:attr:`layout`).
        resume: Continue the sweep in ``out`` (its ``plan.json`` must equal ``key``); otherwise
            start afresh, refusing a folder that holds an unfinished sweep's rows.

    Raises:
        ParameterError: nothing to resume, a different sweep to resume (naming the differing
            keys), or an unfinished sweep that would be overwritten without ``--resume``.

    """

    def __init__(self, out: str | os.PathLike, key: Mapping[str, Any], resume: bool,
                 layout: Mapping[str, int] | None = None) -> None:
        self.out = Path(out)
        self.key = dict(key)
        self.layout = dict(layout or {})
        plan_path, self.path = self.out / PLAN_FILE, self.out / ROWS_FILE
        old = self._read_plan(plan_path)
        old_layout = None if old is None else old.pop(LAYOUT, None)
        self.kept: dict[int, dict[str, Any]] = {}
        if resume:
            if old is None:
                raise ParameterError(f"--resume: {self.out} holds no sweep to resume (no "
                                     f"{PLAN_FILE})")
            differ = sorted(k for k in set(old) | set(self.key) if old.get(k) != self.key.get(k))
            if differ:
                raise ParameterError(
                    f"--resume: {self.out} holds a different sweep; differing: "
                    + "; ".join(f"{k}: {_short(old.get(k))} there, {_short(self.key.get(k))} "
                                f"now" for k in differ))
            self.layout = old_layout or self.layout
            rows, good = read_rows(self.path)
            self.kept = {i: r for i, r in rows.items() if r["status"] in FINISHED}
            with open(self.path, "r+b") as f:  # cut off a torn last line before appending
                f.truncate(good)
        else:
            if old is not None and self.path.exists():
                done = sum(r["status"] in FINISHED for r in read_rows(self.path)[0].values())
                if done < int(old.get("runs", 0)):
                    raise ParameterError(
                        f"{self.out} holds an unfinished sweep ({done} of {old.get('runs')} "
                        "runs): continue it with --resume, or choose another --out")
            write_text(plan_path, json.dumps({**self.key, LAYOUT: self.layout}, indent=1) + "\n")
            write_text(self.path, "")
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)

    @staticmethod
    def _read_plan(path: Path) -> dict[str, Any] | None:
        if not path.exists():
            return None
        try:
            plan: dict[str, Any] = json.loads(path.read_text())
        except (ValueError, OSError) as exc:
            raise ParameterError(f"{path} is not a sweep's plan ({exc})") from exc
        return plan

    def append(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Write ``rows`` at the end of ``rows.jsonl`` in one write, then ``fsync``."""
        data = encode(rows)
        try:
            while data:
                data = data[os.write(self._fd, data):]
            os.fsync(self._fd)
        except OSError as exc:
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from exc

    def close(self) -> None:
        """Close the rows file (appending afterwards is an error)."""
        os.close(self._fd)


def _short(value: Any, width: int = 120) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= width else text[:width - 1] + "…"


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
