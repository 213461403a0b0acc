"""Matplotlib figures of results (pure functions of :class:`~ftnn.simulation.SimulationResult`).

matplotlib is imported lazily with the non-interactive Agg backend, so figures can be written on a
machine without a display. Every text a figure shows (titles, labels, legend entries, joint names)
is drawn as written: ``$`` never starts mathtext (:func:`~ftnn.io.escape.mpl_text`), since names
come from URDFs and saved runs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io.escape import mpl_text
from ..io.files import atomic_write
from ..model.units import KIND, JointUnits
from ..simulation import SimulationResult


def _plt() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ModuleNotFoundError as exc:  # pragma: no cover - matplotlib is a dependency
        raise ModuleNotFoundError("plotting needs matplotlib: pip install matplotlib") from exc
    return plt


def plot_joint_signals(results: Mapping[str, SimulationResult], signal: str,
                       ylabel: str | Sequence[str], title: str, path: str | Path,
                       ylim_after: float | None = None, *,
                       limits: np.ndarray | None = None, transient: float | None = None) -> Path:
    """One panel per joint with ``signal`` (a result array name) of every labelled result.

    The legend sits above the panels, clear of the data.

    Args:
        results: Label → result; all on the same robot.
        signal: ``"error"``, ``"tau"``, ``"tau_applied"``, ...
        ylabel: Axis label with unit, e.g. ``"e [rad]"``, or one per joint (a robot whose
            joints differ in unit: ``["e [m]", "e [rad]"]``, :mod:`ftnn.model.units`).
        title: Figure title.
        path: PNG file to write (atomically).
        ylim_after: If given, the y axes fit the data from this time on [s] (an initial peak is
            then cut off by the axis, not removed from the data).
        limits: Per-joint bounds (nv,) drawn as ±limit lines (e.g. the effort limits [N·m]); a
            bound beyond twice the data's range is written in the panel instead.
        transient: If given [s], a narrow left column shows the first ``transient`` seconds at
            their whole range (so peaks cut off by ``ylim_after`` stay visible).

    """
    plt = _plt()
    first = next(iter(results.values()))
    nv = len(first.joint_names)
    cols = 2 if transient is not None else 1
    height = 2.2 * nv + 0.9
    fig, axes = plt.subplots(nv, cols, figsize=(7 + 2.5 * (cols - 1), height), squeeze=False,
                             sharex="col", gridspec_kw={"width_ratios": [1, 3][-cols:]})
    main = axes[:, -1]
    for label, res in results.items():
        data = getattr(res, signal)
        for i in range(nv):
            main[i].plot(res.t, data[:, i], label=mpl_text(label), linewidth=1.0)
            if transient is not None:
                early = res.t <= res.t[0] + transient
                axes[i, 0].plot(res.t[early], data[early, i], linewidth=1.0)
    if ylim_after is not None:
        for i in range(nv):
            vals = [getattr(r, signal)[r.t >= ylim_after, i] for r in results.values()]
            vals = [v for v in vals if v.size]
            if vals:
                lo = min(v.min() for v in vals)
                hi = max(v.max() for v in vals)
                pad = 0.1 * (hi - lo) or 1e-9
                main[i].set_ylim(lo - pad, hi + pad)
    ylabels = [ylabel] * nv if isinstance(ylabel, str) else list(ylabel)
    if len(ylabels) != nv:
        raise ValueError(f"{len(ylabels)} axis labels for {nv} joints")
    for i, name in enumerate(first.joint_names):
        ax = axes[i, 0]
        ax.set_ylabel(f"{mpl_text(name)}\n{mpl_text(ylabels[i])}")
        for a in axes[i]:
            a.grid(True, alpha=0.3)
        if limits is not None:
            _draw_limit(main[i], float(limits[i]), ylabels[i])
    if transient is not None:
        axes[0, 0].set_title(f"first {transient:g} s (whole range)", fontsize=9)
        axes[0, 1].set_title("whole run" + (f" (axis from t ≥ {ylim_after:g} s)"
                                            if ylim_after is not None else ""), fontsize=9)
        axes[-1, 0].set_xlabel("t [s]")
    main[-1].set_xlabel("t [s]")
    handles, labels = main[0].get_legend_handles_labels()
    top = 1.0 - 0.35 / height  # room for the legend (tight_layout leaves room for the title)
    fig.suptitle(mpl_text(title), fontsize=11)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, top))
    above = max(ax.get_position().y1 for ax in fig.axes) + (0.25 if transient else 0.03) / height
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 6), fontsize=8,
               bbox_to_anchor=(0.5, above))  # after the layout: just above the panels
    path = Path(path)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120))
    plt.close(fig)
    return path


def _draw_limit(ax: Any, limit: float, ylabel: str) -> None:
    """±``limit`` as dashed lines if near the data, else a note in the panel's corner."""
    if not np.isfinite(limit) or limit <= 0:
        return
    lo, hi = ax.get_ylim()
    unit = ylabel[ylabel.find("[") + 1: ylabel.find("]")] if "[" in ylabel else ""
    if limit <= 2 * max(abs(lo), abs(hi)):
        for sign in (1, -1):
            ax.axhline(sign * limit, color="tab:red", linestyle="--", linewidth=0.8)
        note = f"effort limit ±{limit:.4g} {unit}"
    else:
        note = f"effort limit ±{limit:.4g} {unit} (off the axis)"
    ax.text(0.99, 0.97, note, transform=ax.transAxes, ha="right", va="top", fontsize=7,
            color="tab:red", bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none",
                                   "pad": 1.0})


def plot_network(result: SimulationResult, path: str | Path, title: str | None = None, *,
                 label: str | None = None) -> Path:
    """What NNFTC's network did: ŵ against the true w per joint, and ‖θ̂‖_F.

    The default ``title`` names the robot and the run's ``label`` (default its controller).

    One panel per joint (w and ŵ [rad/s²], or [m/s²] for a prismatic joint, eq. 45 and eq. 26),
    then ‖θ̂‖ over time. The y axes fit the data after the first tenth of the run, so the
    initial transient does not flatten the learned part (it is drawn, and may leave the axis).
    """
    d = result.diagnostics
    if "w" not in d or "w_hat" not in d:
        raise ValueError(f"{result.controller!r} has no network estimate: plot_network needs a "
                         "run of nnftc (diagnostics w and w_hat)")
    plt = _plt()
    nv = len(result.joint_names)
    height = 1.9 * (nv + 1) + 0.9  # [in]: the panels, then 0.9 in for the title and legend
    fig, axes = plt.subplots(nv + 1, 1, figsize=(7, height), sharex=True, squeeze=False)
    late = result.t >= result.t[0] + 0.1 * result.duration
    acceleration = JointUnits.of_result(result).of("acceleration")
    for i, name in enumerate(result.joint_names):
        ax = axes[i, 0]
        ax.plot(result.t, d["w"][:, i], color="0.55", linewidth=1.6, label="w (true, eq. 45)")
        ax.plot(result.t, d["w_hat"][:, i], color="tab:red", linewidth=1.0,
                label="ŵ = θ̂ᵀφ (network)")
        if late.any():
            vals = np.concatenate([d["w"][late, i], d["w_hat"][late, i]])
            lo, hi = float(vals.min()), float(vals.max())
            pad = 0.1 * (hi - lo) or 1e-9
            ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(mpl_text(name) + f"\n[{acceleration[i]}]")
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    ax = axes[nv, 0]
    ax.plot(result.t, d["theta_norm"], color="tab:blue", linewidth=1.0)
    ax.set_ylabel("‖θ̂‖_F")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("t [s]")
    from .metrics import network_residual_by_unit, residual_window

    residual = network_residual_by_unit(result)
    window = f"last {residual_window(result):g} s" if residual else ""
    ratio = ("" if residual is None else f", nothing to learn ({window}: w is round-off)"
             if not any(np.isfinite(r) for r in residual.values())
             else f", RMS(w − ŵ)/RMS(w) = {next(iter(residual.values())):.3g} ({window})"
             if len(residual) == 1
             else ", RMS(w − ŵ)/RMS(w) = " + ", ".join(
                 (f"{r:.3g}" if np.isfinite(r) else "nothing to learn") + f" {KIND[u]}"
                 for u, r in residual.items()) + f" ({window})")
    # title 0.1 in below the top edge, the legend 0.4 in below it, the panels from 0.9 in
    fig.suptitle(mpl_text(title or f"{result.robot} {label or result.controller}: network "
                          f"estimate{ratio}"),
                 fontsize=10, y=1.0 - 0.1 / height, va="top")
    fig.legend(handles, labels, loc="upper center", ncol=2, fontsize=8,
               bbox_to_anchor=(0.5, 1.0 - 0.4 / height))
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.9 / height))
    path = Path(path)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
    return path
