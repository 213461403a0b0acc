"""Matplotlib figures of results (pure functions of :class:`~ftnn.simulation.SimulationResult`).

matplotlib is imported lazily with the non-interactive Agg backend, so figures can be written on a
machine without a display.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .io import atomic_write
from .simulation import SimulationResult


def _plt() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ModuleNotFoundError as exc:  # pragma: no cover - matplotlib is a dependency
        raise ModuleNotFoundError("plotting needs matplotlib: pip install matplotlib") from exc
    return plt


def plot_joint_signals(results: Mapping[str, SimulationResult], signal: str, ylabel: str,
                       title: str, path: str | Path, ylim_after: float | None = None) -> Path:
    """One panel per joint with ``signal`` (a result array name) of every labelled result.

    Args:
        results: Label → result; all on the same robot.
        signal: ``"error"``, ``"tau"``, ``"tau_applied"``, ...
        ylabel: Axis label with unit, e.g. ``"e [rad]"``.
        title: Figure title.
        path: PNG file to write (atomically).
        ylim_after: If given, the y axes fit the data from this time on [s] (an initial peak is
            then cut off by the axis, not removed from the data).

    """
    plt = _plt()
    first = next(iter(results.values()))
    nv = len(first.joint_names)
    fig, axes = plt.subplots(nv, 1, figsize=(7, 2.2 * nv + 0.6), sharex=True, squeeze=False)
    for label, res in results.items():
        data = getattr(res, signal)
        for i in range(nv):
            axes[i, 0].plot(res.t, data[:, i], label=label, linewidth=1.0)
    if ylim_after is not None:
        for i in range(nv):
            vals = [getattr(r, signal)[r.t >= ylim_after, i] for r in results.values()]
            vals = [v for v in vals if v.size]
            if vals:
                lo = min(v.min() for v in vals)
                hi = max(v.max() for v in vals)
                pad = 0.1 * (hi - lo) or 1e-9
                axes[i, 0].set_ylim(lo - pad, hi + pad)
    for i, name in enumerate(first.joint_names):
        ax = axes[i, 0]
        ax.set_ylabel(f"{name}\n{ylabel}")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="upper right")
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120))
    plt.close(fig)
    return path
