"""The text tables ``ftnn`` prints: a run's per-joint indices, a comparison's per-controller
sums with the effective gains, the robot and controller listings; and the short lines beside
them (what the network learned, the eq. (23) settling bound). Each function returns the text;
the command prints it. The files of ``--out`` (Markdown/CSV per joint, figures) are
:mod:`ftnn.report`'s.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .simulation import SimulationResult
from .task_report import task_section


def controller_gains(controller: Any) -> dict[str, Any]:
    """The effective gains a controller reports (``gains()``), as JSON values (lists)."""
    gains = getattr(controller, "gains", None)
    if not callable(gains):
        return {}
    return {k: (np.asarray(v).tolist() if np.ndim(v) else float(v)) for k, v in gains().items()}


def format_gain(value: Any) -> str:
    """One gain, short: a scalar; one value if all joints share it; a list; a matrix's diagonal."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return f"{float(arr):.4g}"
    if arr.ndim == 2:
        return f"M: diag [{', '.join(f'{x:.3g}' for x in np.diag(arr))}]"
    if arr.size and np.all(arr == arr.flat[0]):
        return f"{arr.flat[0]:.4g}"
    if arr.size <= 8:
        return f"[{', '.join(f'{x:.3g}' for x in arr)}]"
    return f"{arr.size} values in [{arr.min():.3g}, {arr.max():.3g}]"


def residual_line(m: Mapping[str, Any]) -> str:
    """What the network learned, from a summary's ``residual_ratio_all`` (nnftc runs)."""
    ratio = m["residual_ratio_all"]
    if ratio is None or not np.isfinite(ratio):
        return (f"network: no uncertainty to learn over the last {m['residual_window_s']:g} s "
                "(w of eq. 45 is round-off: the nominal model matches the plant)")
    return (f"network: RMS(w − ŵ)/RMS(w) = {ratio:.3g} over the last "
            f"{m['residual_window_s']:g} s (0: the lumped uncertainty w of eq. 45 estimated "
            "exactly, 1: ŵ no better than 0, above 1: worse)")


def run_table(result: SimulationResult, m: Mapping[str, Any], settle: float) -> str:
    """``ftnn run``'s table: per joint IAE, ITAE, ISV, RMS and max |e| after ``settle`` [s],
    from the summary ``m`` (:func:`ftnn.metrics.summary`), units in a second header line.
    """
    width = max(len(n) for n in result.joint_names)
    lines = [f"{'joint':<{width}}  {'IAE':>10} {'ITAE':>10} {'ISV':>10} "
             f"{'RMS>' + format(settle, 'g') + 's':>10} {'max|e|':>10}",
             f"{'':<{width}}  {'[rad·s]':>10} {'[rad·s²]':>10} {'[N²m²s]':>10} {'[rad]':>10} "
             f"{'[rad]':>10}"]
    for i, name in enumerate(result.joint_names):
        lines.append(f"{name:<{width}}  {m['iae'][i]:10.4g} {m['itae'][i]:10.4g} "
                     f"{m['isv'][i]:10.4g} {m['rms_error'][i]:10.4g} {m['max_error'][i]:10.4g}")
    return "\n".join(lines)


def settling_line(finite_time: Mapping[str, Any]) -> str:
    """The eq. (23) settling bound beside the measured settling times
    (:func:`ftnn.metrics.settling_report`); ``inf`` reads "never" (not within the band).
    """
    def when(times: Sequence[float]) -> str:
        return ", ".join(f"{x:.3g} s" if np.isfinite(x) else "never" for x in times)

    return (f"eq. (23) settling bound {finite_time['bound_s']:.4g} s (holds for an exact "
            "nominal model without disturbance); measured: e within "
            f"{finite_time['tol_e']:g} after {when(finite_time['settling_e_s'])}, z within "
            f"{finite_time['tol_z']:g} after {when(finite_time['settling_z_s'])}")


def compare_table(heading: str, rows: Sequence[Mapping[str, Any]], settle: float) -> str:
    """``ftnn compare``'s text: the ``heading`` line, one row per controller of sums over the
    joints (a failed run shows its status and dashes), the network lines, the task-space
    section of the rows with ``metrics["task"]`` (:func:`ftnn.task_report.task_section`), then
    the effective gains when the rows have them.

    Each row: ``controller`` (label), ``status`` ("ok" or why not), ``metrics``
    (:func:`ftnn.metrics.summary`, empty if failed), ``us_per_step``, and optionally
    ``bandwidth`` [rad/s] and ``gains`` (:func:`controller_gains`). ``settle`` [s] starts the
    RMS error window.
    """
    lines = [heading,
             f"| controller | status | IAE [rad·s] | ITAE [rad·s²] | ISV [N²m²s] | RMS e after "
             f"{settle:g} s [rad] | chattering [N·m/s] | max abs τ [N·m] | µs/step |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["metrics"]
        if r["status"] != "ok":
            lines.append(f"| {r['controller']} | {r['status']} |" + " – |" * 7)
            continue
        rms = float(np.sqrt(np.mean(np.square(m["rms_error"]))))
        lines.append(f"| {r['controller']} | ok | {sum(m['iae']):.4g} | {sum(m['itae']):.4g} | "
                     f"{sum(m['isv']):.4g} | {rms:.3g} | {sum(m['chattering']):.4g} | "
                     f"{max(m['max_torque']):.4g} | {r['us_per_step']:.0f} |")
    lines += [f"{r['controller']} {residual_line(r['metrics'])}" for r in rows
              if "residual_ratio_all" in r["metrics"]]
    lines += task_section([{"label": r["controller"], **r["metrics"]["task"]} for r in rows
                           if r["status"] == "ok" and r["metrics"].get("task")])
    if any("bandwidth" in r for r in rows):
        lines += ["", "Effective gains (docs/tuning.md; M: a matrix in torque units, its "
                      "diagonal shown, in full with --json):", "",
                  "| controller | bandwidth ω [rad/s] | gains |", "|---|---|---|"]
        for r in rows:
            gains = "; ".join(f"{k} = {format_gain(v)}" for k, v in r["gains"].items()) or "–"
            lines.append(f"| {r['controller']} | {r['bandwidth']:.4g} | {gains} |")
    return "\n".join(lines)


def robots_listing(entries: Iterable[Any]) -> str:
    """``ftnn robots``: the catalogue entries (:func:`ftnn.robot.catalogue`) grouped by source,
    each with its controlled joints, or why it is not a controllable arm.
    """
    entries = list(entries)
    width = max(len(e.name) for e in entries)
    source = None
    lines = []
    for e in entries:
        if e.source != source:
            source = e.source
            lines.append(f"{source}:")
        if e.controllable:
            lines.append(f"  {e.name:<{width}}  {e.joints:2d} joints  arm"
                         + (f" ({e.why})" if e.why else ""))
        else:
            lines.append(f"  {e.name:<{width}}  {'-':>9}  not an arm: {e.why}")
    return "\n".join(lines)


def controllers_listing(controllers: Mapping[str, type]) -> str:
    """``ftnn controllers``: each name with the first line of its class's docstring, sorted."""
    lines = []
    for name, cls in sorted(controllers.items()):
        doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
        lines.append(f"{name:18s} {doc}")
    return "\n".join(lines)
