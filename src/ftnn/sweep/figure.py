"""The robustness figure of a sweep: metrics against the perturbation level, per controller."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.plotting import _plt
from ..io.escape import mpl_text
from ..io.files import atomic_write
from .runs import METRICS
from .summary import identical, metric_names

#: Axis labels of the metrics the figure shows by default (``{joints}``: which joints; the
#: unit follows).
LABELS = {"rms_error": "RMS error of {joints} after the settling window",
          "iae": "IAE, summed over {joints}"}


def axis_label(column: str, units: Mapping[str, str] | None = None) -> str:
    """A metric column's axis label: its meaning, which joints (per unit), and its unit."""
    base, _, kind = column.rpartition("_")
    metric, joints = (base, f"the {kind} joints") if base in METRICS else (column, "")
    unit = (units or {}).get(column)
    label = (LABELS[metric].format(joints=joints or "joints") if metric in LABELS
             else METRICS[metric] + (f" ({joints})" if joints else ""))
    return label + (f" [{unit}]" if unit else "")


def robustness_figure(rows: Sequence[dict[str, Any]], path: str | Path,
                      metrics: Sequence[str] = ("rms_error", "iae"), title: str = "",
                      units: Mapping[str, str] | None = None) -> Path:
    """Each of ``metrics`` (columns; a robot mixing units has one per unit of each, e.g.
    ``iae_revolute`` and ``iae_prismatic``) against the perturbation level, one row of panels
    per disturbance amplitude: each run a dot (spread sideways per controller), the mean a
    line, ±1 std a band, the worst case a dashed line; one colour per controller; log scale
    when a panel's values span more than a decade. Where a level's runs are identical (every
    seed gives the same value) it is one value, drawn as an open square; the band has no
    width there (its std is 0: no error bar pretends to a spread).
    ``units`` (column → unit) labels the axes. Written atomically as a PNG.
    """
    plt = _plt()
    names = metric_names(rows)
    metrics = [c for m in metrics for c in names if c == m or c.rpartition("_")[0] == m]
    amplitudes = list(dict.fromkeys(r["amplitude"] for r in rows))
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    levels_all = sorted({r["perturb"] for r in rows})
    step = min(np.diff(levels_all)) if len(levels_all) > 1 else 0.1
    fig, axes = plt.subplots(len(amplitudes), len(metrics), squeeze=False,
                             figsize=(5.2 * len(metrics), 3.8 * len(amplitudes) + 0.6))
    for row_axes, amp in zip(axes, amplitudes):
        for ax, metric in zip(row_axes, metrics):
            values = [r[metric] for r in rows if r["status"] == "ok" and r["amplitude"] == amp]
            log = bool(values) and min(values) > 0 and max(values) / min(values) > 10
            for i, name in enumerate(controllers):
                color = f"C{i}"
                runs = [r for r in rows if r["controller"] == name and r["amplitude"] == amp]
                ok = [r for r in runs if r["status"] == "ok"]
                levels = sorted({r["perturb"] for r in runs})
                shift = 0.12 * step * (i - 0.5 * (len(controllers) - 1))
                ax.plot([r["perturb"] + shift for r in ok], [r[metric] for r in ok], ".",
                        color=color, alpha=0.3, ms=3)
                stats, same = [], []
                for level in levels:
                    x = np.array([r[metric] for r in ok if r["perturb"] == level])
                    stats.append((x.mean(), x.std(), x.max()) if x.size else (np.nan,) * 3)
                    same.append(identical(x))
                mean, std, worst = (np.array(s) for s in zip(*stats))
                alike = np.array(same, dtype=bool)
                lost = {k: sum(r["status"] == k for r in runs) for k in ("diverged", "failed")}
                said = ", ".join(f"{v} {k}" for k, v in lost.items() if v)
                shown = mpl_text(name)  # a label may come from a file: io.escape
                ax.plot(levels, mean, "-o", color=color, ms=4,
                        label=f"{shown} mean" + (f" ({said})" if said else ""))
                if alike.any():
                    ax.plot(np.array(levels)[alike], mean[alike], "s", color=color, ms=6,
                            mfc="white", label=f"{shown}: identical runs")
                low = np.maximum(mean - std, 0.5 * mean if log else 0.0)
                ax.fill_between(levels, low, mean + std, color=color, alpha=0.15)
                ax.plot(levels, worst, "--", color=color, lw=1, label=f"{shown} worst")
            out = [r for r in rows if r["amplitude"] == amp and r["status"] != "ok"]
            if out:  # the runs left out of the panel's statistics, said where they would be
                counts = {name: sum(r["controller"] == name for r in out) for name in controllers}
                ax.text(0.02, 0.97, ("no run ok" if not values else "left out") + " (diverged "
                        "or failed): " + ", ".join(f"{mpl_text(name)} {k}" for name, k in counts.items()
                                                   if k),
                    transform=ax.transAxes, va="top", fontsize=8, color="0.3")
            ax.set_xlabel("perturbation level of the nominal inertias")
            ax.set_ylabel(axis_label(metric, units), fontsize=9)
            if len(amplitudes) > 1 or amp is not None:
                ax.set_title(f"disturbance amplitude {amp:g} N·m" if amp is not None else
                             "the scenario's disturbance", fontsize=9)
            ax.grid(True, alpha=0.3)
            if log:
                ax.set_yscale("log")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 6), fontsize=8)
    fig.suptitle(mpl_text(title) if title else  # the title names the robot: from a file
                 f"{len(rows)} runs: dots runs, line mean, band ±1 std, dashed worst", fontsize=10)
    fig.tight_layout(rect=(0.0, 0.07 + 0.03 * (len(labels) > 6), 1.0, 1.0))
    path = Path(path)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
    return path
