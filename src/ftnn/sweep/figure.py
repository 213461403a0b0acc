"""The robustness figure of a sweep: a metric against the perturbation level, per controller."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write
from ..plotting import _plt
from .runs import METRICS


def robustness_figure(rows: Sequence[dict[str, Any]], path: str | Path,
                      metric: str = "rms_error", title: str = "") -> Path:
    """``metric`` against the perturbation level: each run a dot, the mean a line, ±1 std a band,
    the worst case a dashed line; one colour per controller, one panel per disturbance amplitude.
    Log scale when the values span more than a decade. Written atomically as a PNG.
    """
    plt = _plt()
    amplitudes = list(dict.fromkeys(r["amplitude"] for r in rows))
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    fig, axes = plt.subplots(1, len(amplitudes), figsize=(5.5 * len(amplitudes), 4.2),
                             squeeze=False, sharey=True)
    values = [r[metric] for r in rows if r["status"] == "ok"]
    log = bool(values) and min(values) > 0 and max(values) / min(values) > 10
    for ax, amp in zip(axes[0], amplitudes):
        for i, name in enumerate(controllers):
            color = f"C{i}"
            runs = [r for r in rows if r["controller"] == name and r["amplitude"] == amp]
            levels = sorted({r["perturb"] for r in runs})
            ok = [r for r in runs if r["status"] == "ok"]
            ax.plot([r["perturb"] for r in ok], [r[metric] for r in ok], ".", color=color,
                    alpha=0.25, ms=4)
            stats = []
            for level in levels:
                x = np.array([r[metric] for r in ok if r["perturb"] == level])
                stats.append((x.mean(), x.std(), x.max()) if x.size else (np.nan,) * 3)
            mean, std, worst = (np.array(s) for s in zip(*stats))
            diverged = sum(r["status"] != "ok" for r in runs)
            label = name + (f" ({diverged} diverged)" if diverged else "")
            ax.plot(levels, mean, "-o", color=color, label=f"{label}: mean")
            ax.fill_between(levels, np.maximum(mean - std, 0 if not log else mean * 0.5),
                            mean + std, color=color, alpha=0.2)
            ax.plot(levels, worst, "--", color=color, lw=1, label=f"{name}: worst")
        ax.set_xlabel("perturbation level of the nominal inertias")
        ax.set_title("disturbance: the scenario's" if amp is None else
                     f"disturbance amplitude {amp:g} N·m", fontsize=10)
        ax.grid(True, alpha=0.3)
        if log:
            ax.set_yscale("log")
    axes[0][0].set_ylabel(METRICS[metric].replace(" after the settling window", "\n(after the "
                                                   "settling window)"))
    axes[0][-1].legend(fontsize=8)
    n = len(rows)
    fig.suptitle(title or f"{metric} over {n} runs (dots: runs; band: mean ± 1 std)",
                 fontsize=11)
    fig.tight_layout()
    path = Path(path)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
    return path
