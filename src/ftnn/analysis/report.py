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

from ..io.escape import csv_cell, markdown_text
from ..io.files import write_text
from ..model.units import METRIC_UNITS, JointUnits
from ..simulation import SimulationResult
from . import metrics
from .task_report import (
    TASK_COLUMNS,
    task_csv_cells,
    task_rows,
    task_section,
    write_task_report,
)

#: Table columns: (name, metrics.summary key); no "|" in a name (it would split a Markdown
#: cell). The unit follows the name in the header (:func:`columns`).
NAMES = (("IAE", "iae"), ("ITAE", "itae"), ("ISV", "isv"), ("RMS e after settle", "rms_error"),
         ("max abs e after settle", "max_error"), ("chattering", "chattering"),
         ("max abs τ", "max_torque"))


def columns(unit: str | None) -> tuple[tuple[str, str], ...]:
    """(header, key) of each column: the name with the unit of joints in ``unit`` (``"rad"``
    or ``"m"``); the bare name for ``None`` (a table of joints in both: each value then says
    its unit).
    """
    return tuple((name if unit is None else f"{name} [{METRIC_UNITS[unit][key]}]", key)
                 for name, key in NAMES)


#: The columns of a table of revolute joints: (header with unit, metrics.summary key).
COLUMNS = columns("rad")


def _unit_of(rows: Sequence[Mapping[str, Any]]) -> str | None:
    """The position unit every row shares (rad if there are none), or None if they differ."""
    found = {r.get("position_unit", "rad") for r in rows}
    return found.pop() if len(found) == 1 else None if found else "rad"


def table_rows(results: Mapping[str, SimulationResult], settle: float) -> list[dict[str, Any]]:
    """One row per (label, joint): ``label``, ``joint``, ``settle_s``, each :data:`NAMES` key and
    ``position_unit`` (the joint's, ``"rad"`` or ``"m"``: :mod:`ftnn.model.units`).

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
                         **{key: m[key][i] for _, key in NAMES},
                         "position_unit": m.units.position[i]})
    return rows


def table_markdown(rows: list[dict[str, Any]],
                   task: Sequence[Mapping[str, Any]] = ()) -> str:
    """The rows as a Markdown table (4 significant digits), units in the headers (in each cell
    where the joints' units differ), then the ``task`` rows
    (:func:`ftnn.analysis.task_report.task_rows`) in their own section when there are any.
    Labels and joint names are escaped (:func:`~ftnn.io.escape.markdown_text`).
    """
    unit = _unit_of(rows)
    head = ["controller", "joint", *(h for h, _ in columns(unit))]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        own = METRIC_UNITS[r.get("position_unit", "rad")]
        cells = [markdown_text(r["label"]), markdown_text(r["joint"]),
                 *(f"{r[key]:.4g}" + ("" if unit else f" {own[key]}") for _, key in NAMES)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join([*lines, *task_section(task)]) + "\n"


def table_csv(rows: list[dict[str, Any]], task: Sequence[Mapping[str, Any]] = ()) -> str:
    """The rows as CSV (full precision), with the error window ``settle [s]``; units in the
    headers, or, where the joints' units differ, in a ``<name> unit`` column after each value.
    With ``task`` rows
    (:func:`ftnn.analysis.task_report.task_rows`) the header gains the task columns (mm, mrad), empty in
    the joint rows, and each task row follows the joint rows with ``task: FRAME`` as its joint
    and empty joint columns. Labels, joint and frame names are text cells
    (:func:`~ftnn.io.escape.csv_cell`).
    """
    extra = [h for h, _, _ in TASK_COLUMNS] if task else []
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    unit = _unit_of(rows)
    heads = [h for h, _ in columns(unit)]
    if unit is None:
        heads = [c for h in heads for c in (h, f"{h} unit")]
    writer.writerow(["controller", "joint", "settle [s]", *heads, *extra])
    for r in rows:
        own = METRIC_UNITS[r.get("position_unit", "rad")]
        values = [c for _, key in NAMES
                  for c in (repr(float(r[key])), *([own[key]] if unit is None else []))]
        writer.writerow([csv_cell(r["label"]), csv_cell(r["joint"]), repr(r["settle_s"]),
                         *values, *([""] * len(extra))])
    for t in task:
        writer.writerow([csv_cell(t["label"]), csv_cell(f"task: {t['frame']}"),
                         repr(t["settle_s"]),
                         *([""] * len(heads)), *task_csv_cells(t)])
    return buf.getvalue()


def write_report(out_dir: str | Path, results: Mapping[str, SimulationResult],
                 effort_limits: np.ndarray | None, settle: float = 1.0,
                 title: str = "") -> dict[str, Path]:
    """Write ``table.md``, ``table.csv`` (with the task rows of task-space runs), ``error.png``,
    ``torque.png`` and, for each result with a network estimate (nnftc), ``network_<label>.png``
    into ``out_dir`` (created; a label's characters other than letters, digits, ``.``, ``-`` and
    ``_`` become ``_`` in the name).
    Units follow each joint's type (the first result's :meth:`JointUnits.of_result`).
    For task-space runs also ``task.md``, ``task.csv`` and ``task.png`` (:mod:`ftnn.analysis.task_report`).

    Args:
        out_dir: The folder.
        results: Label → result, all on one robot (a diverged run's partial result is fine).
        effort_limits: The robot's effort limits (nv,) [N·m or N], drawn on the torque figure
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
    units = JointUnits.of_result(next(iter(shown.values())))
    files["error.png"] = plot_joint_signals(shown, "error",
                                            [f"e [{u}]" for u in units.of("position")],
                                            f"{prefix}tracking error e = q − q_d",
                                            out / "error.png", ylim_after=early, transient=early)
    effort = {"rad": "torque", "m": "force"}
    files["torque.png"] = plot_joint_signals(
        shown, "tau_applied", [f"τ [{u}]" for u in units.of("effort")],
        f"{prefix}applied {' and '.join(effort[u] for u in units.groups())} (dashed: effort "
        "limits)",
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
