"""Files for a run or a comparison (``ftnn run/compare --out DIR``): the per-joint table
(Markdown and CSV, units in the headers; a task-space run's end-effector errors in their own
rows) and the figures (tracking error, torque with the effort limits, and NNFTC's estimate ŵ
against the true w).
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics
from .io import write_text
from .simulation import SimulationResult
from .task_report import (
    TASK_COLUMNS,
    task_csv_cells,
    task_rows,
    task_section,
    write_task_report,
)

#: Table columns: (header with unit, metrics.summary key); no "|" in a header (it would split a
#: Markdown cell).
COLUMNS = (("IAE [rad·s]", "iae"), ("ITAE [rad·s²]", "itae"), ("ISV [N²·m²·s]", "isv"),
           ("RMS e after settle [rad]", "rms_error"), ("max abs e after settle [rad]", "max_error"),
           ("chattering [N·m/s]", "chattering"), ("max abs τ [N·m]", "max_torque"))


def table_rows(results: Mapping[str, SimulationResult], settle: float) -> list[dict[str, Any]]:
    """One row per (label, joint): ``label``, ``joint``, ``settle_s`` and each :data:`COLUMNS` key.

    ``settle`` [s] is the start of the RMS/max error window (at most half of each run).
    """
    rows = []
    for label, res in results.items():
        if res.steps < 1:
            continue
        window = metrics.settle_window(res.duration, settle)
        m = metrics.summary(res, settle=window)
        for i, joint in enumerate(res.joint_names):
            rows.append({"label": label, "joint": joint, "settle_s": window,
                         **{key: m[key][i] for _, key in COLUMNS}})
    return rows


def table_markdown(rows: list[dict[str, Any]],
                   task: Sequence[Mapping[str, Any]] = ()) -> str:
    """The rows as a Markdown table (4 significant digits), then the ``task`` rows
    (:func:`ftnn.task_report.task_rows`) in their own section when there are any.
    """
    head = ["controller", "joint", *(h for h, _ in COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["label"], r["joint"], *(f"{r[key]:.4g}" for _, key in COLUMNS)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join([*lines, *task_section(task)]) + "\n"


def table_csv(rows: list[dict[str, Any]], task: Sequence[Mapping[str, Any]] = ()) -> str:
    """The rows as CSV (full precision), with the error window ``settle [s]``. With ``task`` rows
    (:func:`ftnn.task_report.task_rows`) the header gains the task columns (mm, mrad), empty in
    the joint rows, and each task row follows the joint rows with ``task: FRAME`` as its joint
    and empty joint columns.
    """
    extra = [h for h, _, _ in TASK_COLUMNS] if task else []
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["controller", "joint", "settle [s]", *(h for h, _ in COLUMNS), *extra])
    for r in rows:
        writer.writerow([r["label"], r["joint"], repr(r["settle_s"]),
                         *(repr(float(r[key])) for _, key in COLUMNS), *([""] * len(extra))])
    for t in task:
        writer.writerow([t["label"], f"task: {t['frame']}", repr(t["settle_s"]),
                         *([""] * len(COLUMNS)), *task_csv_cells(t)])
    return buf.getvalue()


def write_report(out_dir: str | Path, results: Mapping[str, SimulationResult],
                 effort_limits: np.ndarray | None, settle: float = 1.0,
                 title: str = "") -> dict[str, Path]:
    """Write ``table.md``, ``table.csv`` (with the task rows of task-space runs), ``error.png``,
    ``torque.png`` and, for each result with a network estimate (nnftc), ``network_<label>.png``
    into ``out_dir`` (created; a label's characters other than letters, digits, ``.``, ``-`` and
    ``_`` become ``_`` in the name).
    For task-space runs also ``task.md``, ``task.csv`` and ``task.png`` (:mod:`ftnn.task_report`).

    Args:
        out_dir: The folder.
        results: Label → result, all on one robot (a diverged run's partial result is fine).
        effort_limits: The robot's effort limits (nv,) [N·m], drawn on the torque figure
            (None: not drawn).
        settle: Start of the RMS/max error window [s] (at most half of each run).
        title: Prefix of the figure titles (robot, scenario).

    Returns:
        Name → path of every file written.

    """
    from .plotting import plot_joint_signals, plot_network

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    shown = {k: r for k, r in results.items() if r.steps >= 1}
    rows, task = table_rows(shown, settle), task_rows(shown, settle)
    files: dict[str, Path] = {}
    for name, text in (("table.md", table_markdown(rows, task)),
                       ("table.csv", table_csv(rows, task))):
        files[name] = write_text(out / name, text)
    if not shown:
        return files
    prefix = f"{title}: " if title else ""
    # the start (initial offset, torque peaks) at its whole range in a narrow left column, the
    # rest of the run on axes fitted after it, as in Fig. 4 of ftnn paper
    duration = max(r.duration for r in shown.values())
    early = min(0.05, 0.1 * duration) if duration > 0 else None
    files["error.png"] = plot_joint_signals(shown, "error", "e [rad]",
                                            f"{prefix}tracking error e = q − q_d",
                                            out / "error.png", ylim_after=early, transient=early)
    files["torque.png"] = plot_joint_signals(
        shown, "tau_applied", "τ [N·m]", f"{prefix}applied torque (dashed: effort limits)",
        out / "torque.png", ylim_after=early, transient=early,
        limits=None if effort_limits is None else np.asarray(effort_limits, dtype=float))
    files.update(write_task_report(out, shown, settle, prefix.rstrip(": ")))
    for label, res in shown.items():
        if "w" in res.diagnostics and "w_hat" in res.diagnostics:
            name = f"network_{re.sub(r'[^A-Za-z0-9._-]+', '_', label).strip('_')}.png"
            if name in files:  # two labels that differ only in such characters
                name = name.replace(".png", f"_{len(files)}.png")
            files[name] = plot_network(res, out / name, label=label)
    return files
