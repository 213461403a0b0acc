"""A sweep's tables: one row per run (CSV and JSON) and a summary per controller, perturbation
level and disturbance amplitude (mean, spread and worst case of each metric).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io import json_ready, write_text
from .runs import METRICS

#: The columns of the per-run table, in order.
COLUMNS = ("index", "controller", "perturb", "amplitude", "seed", "status", "diverged_at",
           *METRICS, "mode", "wall_s", "cpu_s")


def summarize(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per (controller, perturb, amplitude), in the order first met.

    Each has ``runs`` (finished rows), ``diverged`` and ``failed`` (lost with their worker)
    counts and per metric ``<m>_mean``, ``<m>_std`` (population standard deviation over the
    runs that did not diverge) and ``<m>_worst`` (the largest: every metric is better
    smaller); None, never NaN, where no run of the group is ok.
    """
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
        for m in METRICS:
            x = np.array([r[m] for r in ok], dtype=float)
            entry[f"{m}_mean"] = float(x.mean()) if x.size else None
            entry[f"{m}_std"] = float(x.std()) if x.size else None
            entry[f"{m}_worst"] = float(x.max()) if x.size else None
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


def _csv(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore",
                            lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: "" if r.get(k) is None else r[k] for k in columns})
    return buf.getvalue()


def write_tables(rows: Sequence[dict[str, Any]], summary: Sequence[dict[str, Any]],
                 out: str | Path, meta: dict[str, Any]) -> dict[str, Path]:
    """Write ``runs.csv``, ``summary.csv`` and ``sweep.json`` (meta, summary, runs) to ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary_cols = list(summary[0]) if summary else []
    files = {"runs": out / "runs.csv", "summary": out / "summary.csv", "json": out / "sweep.json"}
    texts = {"runs": _csv(rows, COLUMNS), "summary": _csv(summary, summary_cols),
             "json": json.dumps(json_ready({**meta, "summary": list(summary),
                                            "runs": [{k: r[k] for k in (*COLUMNS, "message")}
                                                     for r in rows]}),
                                indent=1, allow_nan=False) + "\n"}
    for key, path in files.items():
        write_text(path, texts[key])
    return files


def summary_markdown(summary: Sequence[dict[str, Any]],
                     metrics: Sequence[str] = ("rms_error", "max_error", "iae", "isv")) -> str:
    """The summary as a Markdown table: mean ± std (worst) of each of ``metrics``."""
    head = "| controller | perturb | amplitude [N·m] | runs | diverged | " + " | ".join(
        f"{m} mean ± std (worst)" for m in metrics) + " |"
    lines = [head, "|" + "---|" * (5 + len(metrics))]
    for e in summary:
        amp = "scenario's" if e["amplitude"] is None else f"{e['amplitude']:g}"
        cells = ["no run ok" if e[m + "_mean"] is None else
                 f"{e[m + '_mean']:.4g} ± {e[m + '_std']:.2g} ({e[m + '_worst']:.4g})"
                 for m in metrics]
        diverged = f"{e['diverged']}" + (f" (+{e['failed']} failed)" if e["failed"] else "")
        lines.append(f"| {e['controller']} | {e['perturb']:g} | {amp} | {e['runs']} | "
                     f"{diverged} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
