"""A sweep's tables: one row per run (CSV and JSON) and a summary per controller, perturbation
level and disturbance amplitude (mean, spread and worst case of each metric).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io.escape import csv_cell
from ..io.files import json_ready, write_text
from .runs import METRICS, is_metric

#: The columns of the per-run table, in order (on a robot whose joints share one unit; a mixed
#: robot's metrics are per unit: :func:`run_columns`).
COLUMNS = ("index", "controller", "perturb", "amplitude", "seed", "status", "diverged_at",
           *METRICS, "mode", "wall_s", "cpu_s")


def identical(x: np.ndarray) -> bool:
    """True for two or more values that are one value (equal to 1e-12 relative: the round-off
    of a mean, never a spread a seed could make).
    """
    return x.size > 1 and bool(np.ptp(x) <= 1e-12 * np.max(np.abs(x)))


def metric_names(rows: Iterable[dict[str, Any]]) -> list[str]:
    """The metric columns of ``rows`` (:func:`ftnn.sweep.runs.metric_columns`), in the order
    first met, those of finished runs first (a failed run's row has the plain names).
    """
    rows = list(rows)
    ok = [k for r in rows if r["status"] == "ok" for k in r if is_metric(k)]
    return list(dict.fromkeys(ok or [k for r in rows for k in r if is_metric(k)] or METRICS))


def run_columns(rows: Sequence[dict[str, Any]]) -> tuple[str, ...]:
    """The columns of the per-run table of ``rows``: :data:`COLUMNS` with their metrics."""
    return (*COLUMNS[:7], *metric_names(rows), *COLUMNS[-3:])


def summarize(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per (controller, perturb, amplitude), in the order first met.

    Each has ``runs`` (finished rows), ``diverged`` and ``failed`` (lost with their worker)
    counts and per metric ``<m>_mean``, ``<m>_std`` (population standard deviation over the
    runs that did not diverge) and ``<m>_worst`` (the largest: every metric is better
    smaller); None, never NaN, where no run of the group is ok. ``identical`` is True where
    two or more runs are ok and every metric of theirs is the same (:func:`identical`; a level
    at which nothing
    random differs between the seeds, e.g. perturbation 0 without noise): one value, not a
    sample.
    """
    rows = list(rows)
    names = metric_names(rows)
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["controller"], r["perturb"], r["amplitude"]), []).append(r)
    out = []
    for (controller, perturb, amplitude), members in groups.items():
        ok = [r for r in members if r["status"] == "ok"]
        entry: dict[str, Any] = {"controller": controller, "perturb": perturb,
                                 "amplitude": amplitude, "runs": len(members),
                                 "diverged": sum(r["status"] == "diverged" for r in members),
                                 "failed": sum(r["status"] == "failed" for r in members)}
        same = len(ok) > 1
        for m in names:
            x = np.array([r.get(m, np.nan) for r in ok], dtype=float)
            entry[f"{m}_mean"] = float(x.mean()) if x.size else None
            entry[f"{m}_std"] = float(x.std()) if x.size else None
            entry[f"{m}_worst"] = float(x.max()) if x.size else None
            same = same and identical(x)
        entry["identical"] = same
        out.append(entry)
    return out


def diverged_note(summary: Sequence[dict[str, Any]]) -> str:
    """One line on the runs left out of the statistics ('' if none): how many diverged and
    how many were lost with their worker, of how many.
    """
    runs = sum(e["runs"] for e in summary)
    diverged, failed = (sum(e[k] for e in summary) for k in ("diverged", "failed"))
    parts = [f"{diverged} diverged"] * bool(diverged) + [
        f"{failed} failed (their worker died twice)"] * bool(failed)
    return (f"{' and '.join(parts)} of {runs} runs: left out of the statistics"
            if parts else "")


def effort_words(units: Mapping[str, str]) -> str:
    """The unit of a disturbance amplitude from the metric units (column → unit): the joints'
    effort unit, ``N·m``, ``N`` or ``N or N·m``; N·m if ``units`` has no ``max_torque``.
    """
    efforts = [units[c] for c in units if c.partition("_")[0] == "max" and "torque" in c]
    return " or ".join(dict.fromkeys(efforts)) or "N·m"


def csv_headers(columns: Sequence[str], units: Mapping[str, str]) -> list[str]:
    """Each column's CSV header: its name, then ``[unit]`` where it has one: a metric column
    (``rms_error [rad]``) and its statistics (``iae_prismatic_mean [m·s]``) from ``units``
    (column → unit, :func:`ftnn.sweep.runs.metric_units`), the amplitude in the effort unit,
    ``diverged_at [s]``. Without ``units`` the names alone.
    """
    if not units:
        return list(columns)
    own = {"amplitude": effort_words(units), "diverged_at": "s"}
    for column, unit in units.items():
        own.update({column: unit, **{f"{column}_{stat}": unit for stat in ("mean", "std", "worst")}})
    return [f"{c} [{own[c]}]" if c in own else c for c in columns]


def _csv(rows: Sequence[dict[str, Any]], columns: Sequence[str],
         units: Mapping[str, str] | None = None) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore",
                            lineterminator="\n")
    writer.writerow(dict(zip(columns, csv_headers(columns, units or {}))))
    for r in rows:  # text cells (labels, robot, messages) may come from a file: io.escape
        writer.writerow({k: "" if r.get(k) is None else csv_cell(r[k]) if isinstance(r[k], str)
                         else r[k] for k in columns})
    return buf.getvalue()


def write_tables(rows: Sequence[dict[str, Any]], summary: Sequence[dict[str, Any]],
                 out: str | Path, meta: dict[str, Any]) -> dict[str, Path]:
    """Write ``runs.csv``, ``summary.csv`` and ``sweep.json`` (meta, summary, runs) to ``out``;
    the CSV headers carry the units of ``meta["units"]`` (column → unit, :func:`csv_headers`).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary_cols = list(summary[0]) if summary else []
    files = {"runs": out / "runs.csv", "summary": out / "summary.csv", "json": out / "sweep.json"}
    columns = run_columns(rows)
    units = meta.get("units") or {}
    texts = {"runs": _csv(rows, columns, units), "summary": _csv(summary, summary_cols, units),
             "json": json.dumps(json_ready({**meta, "summary": list(summary),
                                            "runs": [{k: r.get(k) for k in (*columns, "message")}
                                                     for r in rows]}),
                                indent=1, allow_nan=False) + "\n"}
    for key, path in files.items():
        write_text(path, texts[key])
    return files


def summary_markdown(summary: Sequence[dict[str, Any]],
                     metrics: Sequence[str] = ("rms_error", "max_error", "iae", "isv"),
                     units: Mapping[str, str] | None = None) -> str:
    """The summary as a Markdown table: mean ± std (worst) of each of ``metrics`` (each as
    many columns as the summary has units of it: ``iae_revolute``, ``iae_prismatic``), with
    its unit from ``units`` (column → unit, :func:`ftnn.sweep.runs.metric_units`; default
    none said). A group of identical runs (``identical``) shows its one value, "(identical)".
    The amplitude is in the joints' effort units (N·m, N).
    """
    units = units or {}
    present = [k[:-5] for k in (summary[0] if summary else {}) if k.endswith("_mean")]
    shown = [c for m in metrics for c in present if c == m or c.rpartition("_")[0] == m] or [
        m for m in metrics if not present]
    head = f"| controller | perturb | amplitude [{effort_words(units)}] | runs | diverged | " + " | ".join(
        f"{m}{f' [{units[m]}]' if m in units else ''} mean ± std (worst)" for m in shown) + " |"
    lines = [head, "|" + "---|" * (5 + len(shown))]
    for e in summary:
        amp = "scenario's" if e["amplitude"] is None else f"{e['amplitude']:g}"
        cells = ["no run ok" if e.get(m + "_mean") is None else
                 f"{e[m + '_mean']:.4g} (identical)" if e.get("identical") else
                 f"{e[m + '_mean']:.4g} ± {e[m + '_std']:.2g} ({e[m + '_worst']:.4g})"
                 for m in shown]
        diverged = f"{e['diverged']}" + (f" (+{e['failed']} failed)" if e["failed"] else "")
        lines.append(f"| {e['controller']} | {e['perturb']:g} | {amp} | {e['runs']} | "
                     f"{diverged} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
