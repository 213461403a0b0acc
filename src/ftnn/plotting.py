"""Matplotlib figures of results (pure functions of :class:`~ftnn.simulation.SimulationResult`).

matplotlib is imported lazily with the non-interactive Agg backend, so figures can be written on a
machine without a display.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from .simulation import SimulationResult, atomic_write


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ModuleNotFoundError as exc:  # pragma: no cover - matplotlib is a dependency
        raise ModuleNotFoundError("plotting needs matplotlib: pip install matplotlib") from exc
    return plt


def plot_joint_signals(results: Mapping[str, SimulationResult], signal: str, ylabel: str,
                       title: str, path: str | Path) -> Path:
    """One panel per joint with ``signal`` (a result array name) of every labelled result.

    Args:
        results: Label → result; all on the same robot.
        signal: ``"error"``, ``"tau"``, ``"tau_applied"``, ...
        ylabel: Axis label with unit, e.g. ``"e [rad]"``.
        title: Figure title.
        path: PNG file to write (atomically).
    """
    plt = _plt()
    first = next(iter(results.values()))
    nv = len(first.joint_names)
    fig, axes = plt.subplots(nv, 1, figsize=(7, 2.2 * nv + 0.6), sharex=True, squeeze=False)
    for label, res in results.items():
        data = getattr(res, signal)
        for i in range(nv):
            axes[i, 0].plot(res.t, data[:, i], label=label, linewidth=1.0)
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
