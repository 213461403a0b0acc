"""Task-space results on paper: a table (Markdown, CSV; errors in mm) and a figure (the path
against its target in the path's own plane, and the position error against time).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..io.escape import csv_cell, markdown_text, mpl_text
from ..io.files import atomic_write
from ..references.task_metrics import task_summary
from .metrics import settle_window

if TYPE_CHECKING:
    from ..simulation import SimulationResult

__all__ = ["TASK_COLUMNS", "plot_task", "task_csv", "task_csv_cells", "task_markdown", "task_rows",
           "task_section", "write_task_report"]

#: (header with unit, task_summary key, scale to the unit)
TASK_COLUMNS = (("RMS position error after settle [mm]", "position_error_rms", 1e3),
                ("max position error after settle [mm]", "position_error_max", 1e3),
                ("max orientation error after settle [mrad]", "orientation_error_max", 1e3))


def task_rows(results: Mapping[str, SimulationResult], settle: float) -> list[dict[str, Any]]:
    """One row per labelled task run: ``label``, ``frame``, ``settle_s`` and the task indices."""
    rows = []
    for label, res in results.items():
        if res.steps < 1:
            continue
        task = task_summary(res, settle_window(res.duration, settle))
        if task is not None:
            rows.append({"label": label, **task})
    return rows


def _cell(value: float | None, scale: float) -> str:
    return "free" if value is None else f"{value * scale:.4g}"


def task_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The task rows as a Markdown table (errors in mm and mrad, 4 significant digits); the
    labels and frames escaped (:func:`~ftnn.io.escape.markdown_text`).
    """
    head = ["controller", "frame", *(h for h, _, _ in TASK_COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [markdown_text(r["label"]), markdown_text(r["frame"]),
                 *(_cell(r[k], s) for _, k, s in TASK_COLUMNS)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def task_csv_cells(row: Mapping[str, Any]) -> list[str]:
    """A task row's :data:`TASK_COLUMNS` cells for a CSV: full precision, in mm and mrad, empty
    where the orientation is free.
    """
    return ["" if row[k] is None else repr(row[k] * s) for _, k, s in TASK_COLUMNS]


def task_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """The task rows as CSV (:func:`task_csv_cells`); the labels and frames as text cells
    (:func:`~ftnn.io.escape.csv_cell`).
    """
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["controller", "frame", "settle [s]", *(h for h, _, _ in TASK_COLUMNS)])
    for r in rows:
        writer.writerow([csv_cell(r["label"]), csv_cell(r["frame"]), repr(r["settle_s"]),
                         *task_csv_cells(r)])
    return buf.getvalue()


def task_section(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The task rows as a section to follow a joint table (the terminal's, ``table.md``): a blank
    line, a heading naming the frame(s) and the settle window(s), a blank line, the
    :func:`task_markdown` lines; none when there is no row.
    """
    if not rows:
        return []
    frames = ", ".join(dict.fromkeys(markdown_text(r["frame"]) for r in rows))
    settles = ", ".join(dict.fromkeys(f"{r['settle_s']:g}" for r in rows))
    return ["", f"Task space, frame {frames}, after {settles} s:", "",
            *task_markdown(rows).splitlines()]


def _plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre (3,) and two orthonormal axes (2, 3) of the plane that fits ``points`` (T, 3) best."""
    centre = points.mean(axis=0)
    _, s, vt = np.linalg.svd(points - centre, full_matrices=False)
    axes = vt[:2]
    if s[0] < 1e-9:  # a point: any plane
        axes = np.eye(3)[:2]
    return centre, axes


def _magnification(results: Mapping[str, SimulationResult], target: np.ndarray,
                   settle: float) -> float:
    """A power of ten that makes the largest deviation after ``settle`` about a tenth of the
    path's extent (1 when it is already visible).
    """
    extent = float(np.ptp(target, axis=0).max())
    worst = max(float(r.diagnostics["task_position_error"][r.t >= r.t[0] + settle].max(initial=0))
                for r in results.values())
    if worst <= 0 or extent <= 0 or worst > 0.02 * extent:
        return 1.0
    return float(10 ** np.floor(np.log10(0.1 * extent / worst)))


def plot_task(results: Mapping[str, SimulationResult], path: str | Path, title: str = "",
              settle: float = 1.0) -> Path:
    """Left: the frame's path against the target [mm], in the target's best-fit plane, its
    deviation magnified by a power of ten (said in the title) when it would not show; right:
    the position error ``|x − x_d|`` [mm] against time (log scale), the settle window shaded.
    """
    from .plotting import _plt

    plt = _plt()
    shown = {k: r for k, r in results.items() if "task_target" in r.diagnostics and r.steps >= 1}
    first = next(iter(shown.values()))
    target = first.diagnostics["task_target"]
    centre, axes = _plane(target)
    fig, (ax_path, ax_err) = plt.subplots(1, 2, figsize=(12, 5),
                                          gridspec_kw={"width_ratios": [1, 1.4]})
    uv = (target - centre) @ axes.T * 1e3
    gain = _magnification(shown, target, settle)
    ax_path.plot(uv[:, 0], uv[:, 1], "k--", linewidth=2.5, alpha=0.5, label="target")
    for label, res in shown.items():
        p = (res.diagnostics["task_position"] - centre) @ axes.T * 1e3
        p = uv + gain * (p - uv)  # the deviation from the target magnified
        ax_path.plot(p[:, 0], p[:, 1], linewidth=1.0, label=mpl_text(label))
        err = np.maximum(res.diagnostics["task_position_error"] * 1e3, 1e-6)
        ax_err.semilogy(res.t, err, linewidth=1.0, label=mpl_text(label))
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel("in-plane axis 1 [mm]")
    ax_path.set_ylabel("in-plane axis 2 [mm]")
    ax_path.set_title("path against target" + (f" (deviations × {gain:g})" if gain > 1 else ""))
    ax_path.grid(True, alpha=0.3)
    ax_path.legend(loc="upper right", fontsize=8)
    window = settle_window(first.duration, settle)
    ax_err.axvspan(first.t[0], first.t[0] + window, color="0.9", zorder=0,
                   label=f"settling window ({window:g} s)")
    ax_err.axhline(1.0, color="0.4", linestyle=":", linewidth=1.0)
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("|x − x_d| [mm]")
    ax_err.set_title("end-effector position error (dotted: 1 mm)")
    ax_err.grid(True, which="both", alpha=0.3)
    ax_err.legend(loc="best", fontsize=8)
    frame = first.provenance.get("task_frame", "")
    fig.suptitle(mpl_text(f"{title}{': ' if title else ''}frame {frame}"))
    fig.tight_layout()
    out = atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
    return out


def write_task_report(out: Path, results: Mapping[str, SimulationResult], settle: float,
                      title: str = "") -> dict[str, Path]:
    """``task.md``, ``task.csv`` and ``task.png`` in ``out`` for the task runs of ``results``
    (nothing when there is none).
    """
    from ..io.files import write_text

    rows = task_rows(results, settle)
    if not rows:
        return {}
    task = {k: r for k, r in results.items() if "task_target" in r.diagnostics}
    return {"task.md": write_text(out / "task.md", task_markdown(rows)),
            "task.csv": write_text(out / "task.csv", task_csv(rows)),
            "task.png": plot_task(task, out / "task.png", title, settle)}
