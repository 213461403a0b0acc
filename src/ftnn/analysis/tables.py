"""The text tables ``ftnn`` prints: a run's per-joint indices, a comparison's per-controller
sums with the effective gains, the robot and controller listings; and the short lines beside
them (what the network learned, the eq. (23) settling bound). Each function returns the text;
the command prints it. The files of ``--out`` (Markdown/CSV per joint, figures) are
:mod:`ftnn.analysis.report`'s.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..io.escape import markdown_text
from ..model.units import KIND, METRIC_UNITS, JointUnits
from ..simulation import SimulationResult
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
    """What the network learned, from a summary's ``residual_ratio_all``, or on a robot mixing
    units its ``residual_ratio_by_unit`` (one ratio per kind of joint; nnftc runs).
    """
    window = m["residual_window_s"]
    by_unit = m.get("residual_ratio_by_unit")
    if by_unit:
        said = [f"{_ratio_words(r)} over the {KIND[u]} joints" for u, r in by_unit.items()]
        return (f"network: RMS(w − ŵ)/RMS(w) = {', '.join(said)}, over the last {window:g} s "
                "(0: the lumped uncertainty w of eq. 45 estimated exactly, 1: ŵ no better "
                "than 0, above 1: worse; never one RMS across units)")
    ratio = m["residual_ratio_all"]
    if ratio is None or not np.isfinite(ratio):
        return (f"network: no uncertainty to learn over the last {window:g} s "
                "(w of eq. 45 is round-off: the nominal model matches the plant)")
    return (f"network: RMS(w − ŵ)/RMS(w) = {ratio:.3g} over the last "
            f"{window:g} s (0: the lumped uncertainty w of eq. 45 estimated "
            "exactly, 1: ŵ no better than 0, above 1: worse)")


def _ratio_words(ratio: float | None) -> str:
    """One residual ratio: ``0.42``, or ``nothing to learn`` (NaN, or None from JSON)."""
    return "nothing to learn" if ratio is None or not np.isfinite(ratio) else f"{ratio:.3g}"


def run_table(result: SimulationResult, m: Mapping[str, Any], settle: float,
              units: JointUnits | None = None) -> str:
    """``ftnn run``'s table: per joint IAE, ITAE, ISV, RMS and max |e| after ``settle`` [s],
    from the summary ``m`` (:func:`ftnn.analysis.metrics.summary`), units in a second header line; on a
    robot mixing units (``units``, default the result's :meth:`JointUnits.of_result`) the
    joints are listed per unit, each group under its own unit line.
    """
    units = JointUnits.of_result(result) if units is None else units
    groups = units.groups()
    labels = {u: f"({KIND[u]})" for u in groups} if len(groups) > 1 else {u: "" for u in groups}
    width = max(*(len(n) for n in result.joint_names), *(len(v) for v in labels.values()))
    lines = [f"{'joint':<{width}}  {'IAE':>10} {'ITAE':>10} {'ISV':>10} "
             f"{'RMS>' + format(settle, 'g') + 's':>10} {'max|e|':>10}"]
    for unit, joints in groups.items():
        heads = (f"[{METRIC_UNITS[unit][k]}]" for k in _RUN_KEYS)
        lines.append(f"{labels[unit]:<{width}}  " + " ".join(f"{h:>10}" for h in heads))
        for i in joints:
            lines.append(f"{result.joint_names[i]:<{width}}  "
                         + " ".join(f"{m[k][i]:10.4g}" for k in _RUN_KEYS))
    return "\n".join(lines)


#: The indices of :func:`run_table`, in its column order.
_RUN_KEYS = ("iae", "itae", "isv", "rms_error", "max_error")


def settling_line(finite_time: Mapping[str, Any], units: JointUnits | None = None) -> str:
    """The eq. (23) settling bound beside the measured settling times
    (:func:`ftnn.analysis.metrics.settling_report`); ``inf`` reads "never" (not within the band). The
    bands are in each joint's units (``units``; default every joint revolute): e in rad or m,
    z = ė + K1 Sig(e)^α in rad/s or m/s, one band per unit on a robot mixing them
    (``tol_e_by_unit``, ``tol_z_by_unit``).
    """
    def when(times: Sequence[float]) -> str:
        return ", ".join(f"{x:.3g} s" if np.isfinite(x) else "never" for x in times)

    def band(key: str, quantity: str) -> str:
        by_unit = finite_time.get(f"{key}_by_unit")
        if by_unit is None:  # one number in each joint's unit
            kinds = units.groups() if units is not None and units.position else {"rad": []}
            by_unit = {u: finite_time[key] for u in kinds}
        if len(by_unit) == 1:
            (u, tol), = by_unit.items()
            return f"{tol:g} {METRIC_UNITS[u][quantity]}"
        return ", ".join(f"{tol:g} {METRIC_UNITS[u][quantity]} ({KIND[u]} joints)"
                         for u, tol in by_unit.items())

    return (f"eq. (23) settling bound {finite_time['bound_s']:.4g} s (holds for an exact "
            "nominal model without disturbance); measured: e within "
            f"{band('tol_e', 'position')} after {when(finite_time['settling_e_s'])}, "
            f"z within {band('tol_z', 'velocity')} after "
            f"{when(finite_time['settling_z_s'])}")


def compare_table(heading: str, rows: Sequence[Mapping[str, Any]],
                  settle: float | Sequence[float], units: JointUnits | None = None) -> str:
    """``ftnn compare``'s text: the ``heading`` line, one row per controller of sums over the
    joints (a failed run shows its status and dashes), the network lines, the task-space
    section of the rows with ``metrics["task"]`` (:func:`ftnn.analysis.task_report.task_section`), then
    the effective gains when the rows have them.

    Each row: ``controller`` (label), ``status`` ("ok" or why not), ``metrics``
    (:func:`ftnn.analysis.metrics.summary`, empty if failed), ``us_per_step``, and optionally
    ``bandwidth`` [rad/s] and ``gains`` (:func:`controller_gains`). ``settle`` [s] is where the
    RMS error window actually started (:func:`ftnn.analysis.metrics.settle_window`: at most half a
    run), one for all rows or one per row (saved runs of different lengths: their range).
    ``units`` (default: every joint revolute) gives the headers' units; on a
    robot mixing units, nothing of two units is summed: each controller has a row per unit
    (:func:`sums_by_unit`), its cells with their units. The labels, statuses and joint names
    are escaped for Markdown (:func:`~ftnn.io.escape.markdown_text`); ``heading`` is the
    caller's to escape.
    """
    nv = next((len(r["metrics"]["iae"]) for r in rows if r["status"] == "ok"), 0)
    units = JointUnits(position=("rad",) * nv) if units is None else units
    after = _window_words(settle)
    if units.uniform:
        one = METRIC_UNITS[units.position[0] if units.position else "rad"]
        lines = [heading,
                 f"| controller | status | IAE [{one['iae']}] | ITAE [{one['itae']}] | ISV "
                 f"[{one['isv']}] | RMS e after {after} [{one['rms_error']}] | "
                 f"chattering [{one['chattering']}] | max abs τ [{one['max_torque']}] | "
                 "µs/step |",
                 "|---|---|---|---|---|---|---|---|---|"]
    else:
        lines = [heading,
                 f"| controller | status | joints | IAE | ITAE | ISV | RMS e after {after} | "
                 "chattering | max abs τ | µs/step |", "|---|---|---|---|---|---|---|---|---|---|"]
    names = next((getattr(r["metrics"], "joints", None) for r in rows if r["status"] == "ok"),
                 None)
    for r in rows:
        m = r["metrics"]
        label = markdown_text(r["controller"])
        if r["status"] != "ok":
            lines.append(f"| {label} | {markdown_text(r['status'])} |"
                         + " – |" * (7 if units.uniform else 8))
            continue
        for unit, sums in sums_by_unit(m, units).items():
            cells = [f"{sums['iae']:.4g}", f"{sums['itae']:.4g}", f"{sums['isv']:.4g}",
                     f"{sums['rms_error']:.3g}", f"{sums['chattering']:.4g}",
                     f"{sums['max_torque']:.4g}"]
            if units.uniform:
                lines.append(f"| {label} | ok | " + " | ".join(cells)
                             + f" | {r['us_per_step']:.0f} |")
                continue
            said = [f"{c} {METRIC_UNITS[unit][k]}" for c, k in zip(cells, _SUM_KEYS)]
            joints = _joint_list(names, units.groups()[unit])
            lines.append(f"| {label} | ok | {KIND[unit]}{joints} | "
                         + " | ".join(said) + f" | {r['us_per_step']:.0f} |")
    lines += [f"{markdown_text(r['controller'])} {residual_line(r['metrics'])}" for r in rows
              if "residual_ratio" in r["metrics"]]
    lines += task_section([{"label": r["controller"], **r["metrics"]["task"]} for r in rows
                           if r["status"] == "ok" and r["metrics"].get("task")])
    if any("bandwidth" in r for r in rows):
        lines += ["", "Effective gains (docs/tuning.md; M: a matrix in torque units, its "
                      "diagonal shown, in full with --json):", "",
                  "| controller | bandwidth ω [rad/s] | gains |", "|---|---|---|"]
        for r in rows:
            gains = "; ".join(f"{k} = {format_gain(v)}" for k, v in r["gains"].items()) or "–"
            lines.append(f"| {markdown_text(r['controller'])} | {r['bandwidth']:.4g} | {gains} |")
    return "\n".join(lines)


def _window_words(settle: float | Sequence[float]) -> str:
    """Where the RMS error windows started: ``1 s``, or ``0.5–1 s`` for windows that differ."""
    windows = sorted({float(w) for w in np.atleast_1d(np.asarray(settle, dtype=float))})
    if len(windows) <= 1:
        return f"{windows[0] if windows else 0.0:g} s"
    return f"{windows[0]:g}–{windows[-1]:g} s"


def sums_heading(units: JointUnits) -> str:
    """What :func:`compare_table`'s numbers are: sums over the joints, per unit if mixed."""
    if units.uniform:
        return "sums over joints"
    return ("sums over the joints of each unit (" + " and ".join(
        f"{KIND[u]} in {u}" for u in units.groups()) + "), never across units")


#: The indices :func:`sums_by_unit` reduces, in :func:`compare_table`'s column order.
_SUM_KEYS = ("iae", "itae", "isv", "rms_error", "chattering", "max_torque")


def sums_by_unit(m: Mapping[str, Any], units: JointUnits) -> dict[str, dict[str, float]]:
    """A summary's indices reduced over the joints of each unit (position unit → key → value):
    IAE, ITAE, ISV and chattering summed, the RMS error as the RMS over the joints, the
    largest |τ|; one entry on a robot whose joints share one unit.
    """
    out = {}
    for unit, idx in units.groups().items():
        def pick(key: str, idx: list[int] = idx) -> list[float]:
            return [float(m[key][i]) for i in idx]

        out[unit] = {"iae": sum(pick("iae")), "itae": sum(pick("itae")), "isv": sum(pick("isv")),
                     "rms_error": float(np.sqrt(np.mean(np.square(pick("rms_error"))))),
                     "chattering": sum(pick("chattering")), "max_torque": max(pick("max_torque"))}
    return out


def _joint_list(names: Sequence[str] | None, idx: Sequence[int]) -> str:
    """`` (a, b)``: the names of the joints ``idx``, escaped for Markdown (empty if the names
    are not known).
    """
    return f" ({', '.join(markdown_text(names[i]) for i in idx)})" if names else ""


#: The unit of each disturbance parameter, by kind: ``effort`` is the joint's (N·m or N).
_PARAMETER_UNITS = {"amplitude": "effort", "std": "effort", "omega": "rad/s", "phase": "rad",
                    "t_start": "s", "cutoff_hz": "Hz"}
#: The disturbance parameters said even when left at their defaults (what sizes and times it).
_SAID_BY_DEFAULT = ("amplitude", "std", "omega", "t_start", "cutoff_hz")
#: The unit of a joint's viscous friction coefficient, by position unit.
_VISCOUS_UNITS = {"rad": "N·m·s/rad", "m": "N·s/m"}


def scenario_words(scenario: Any, units: JointUnits | None = None) -> str:
    """A scenario in words, for the run and compare headers, e.g. ``perturb 0.3 (seed 0),
    friction urdf, disturbance sine (amplitude 0.5 N·m, omega 10 rad/s), 5 s``.

    Said: the perturbation, the friction (with explicit values), the disturbance with its
    amplitude and timing (its defaults filled in), the reference type, then every other
    setting that differs from its default (controller parameters, bandwidth, saturation, the
    start, the nominal model, the periods, the position limits), then the duration. Sensors
    and the plant are said beside it by the commands (they describe them). A quantity in
    joint units is in N·m, N, or both per joint type (``units``, default revolute).
    """
    from ..scenario.record import spec_type

    s = scenario
    units = JointUnits(position=("rad",)) if units is None else units
    parts = [f"perturb {s.perturb:g}" + (f" (seed {s.seed})" if s.perturb else ""),
             _friction_words(s, units)]
    kind = spec_type("disturbance", s.disturbance)
    if kind == "none":
        parts.append("no disturbance")
    else:
        said = []
        for key, value in _disturbance_keys(kind, s.disturbance).items():
            unit = _PARAMETER_UNITS.get(key, "")
            unit = _unit_words(units, "effort") if unit == "effort" else unit
            said.append(f"{key} {_value_words(value)}" + (f" {unit}" if unit else ""))
        parts.append(f"disturbance {kind}" + (f" ({', '.join(said)})" if said else ""))
    if spec_type("reference", s.reference) != "default":
        parts.append(f"reference {spec_type('reference', s.reference)}")
    parts += _setting_words(s, units)
    parts.append(f"{s.duration:g} s")
    return ", ".join(parts)


def _unit_words(units: JointUnits, quantity: str) -> str:
    """The unit of ``quantity`` on these joints: ``N·m``, or ``N or N·m by joint type``."""
    said = list(dict.fromkeys(units.of(quantity)))
    return said[0] if len(said) == 1 else " or ".join(said) + " by joint type"


def _friction_words(s: Any, units: JointUnits) -> str:
    """``friction urdf``, or explicit with its values: ``friction explicit (viscous 0.1
    N·m·s/rad, coulomb from the URDF)``.
    """
    if s.friction != "explicit":
        return f"friction {s.friction}"
    viscous = list(dict.fromkeys(_VISCOUS_UNITS[u] for u in units.position))
    unit = {"viscous": viscous[0] if len(viscous) == 1 else " or ".join(viscous)
            + " by joint type", "coulomb": _unit_words(units, "effort")}
    said = [f"{key} from the URDF" if value is None else f"{key} {_value_words(value)} {unit[key]}"
            for key, value in (("viscous", s.viscous), ("coulomb", s.coulomb))]
    return f"friction explicit ({', '.join(said)})"


def _disturbance_keys(kind: str, spec: Mapping[str, Any]) -> dict[str, Any]:
    """A disturbance's parameters as the run uses them: those given, and the defaults of
    :data:`_SAID_BY_DEFAULT` (its size and timing) filled in from its factory.
    """
    import inspect

    from ..plants.disturbances import DISTURBANCES

    given = {k: v for k, v in spec.items() if k != "type"}
    defaults = {name: p.default for name, p in inspect.signature(DISTURBANCES[kind]).parameters.items()
                if p.kind is p.KEYWORD_ONLY and name in _SAID_BY_DEFAULT
                and p.default is not p.empty}
    return {**defaults, **given}


def _setting_words(s: Any, units: JointUnits) -> list[str]:
    """The scenario's other settings that differ from their defaults, each a few words."""
    import dataclasses

    default = {f.name: f.default for f in dataclasses.fields(s)}
    out = []
    if s.controller_params:
        out.append("controller " + ", ".join(f"{k} = {_value_words(v)}"
                                             for k, v in s.controller_params.items()))
    if s.bandwidth is not None:
        out.append(f"bandwidth {s.bandwidth:g} rad/s")
    if s.saturate:
        out.append("effort clipped at the URDF limits")
    if s.initial_offset is not None:
        out.append(f"initial offset {_value_words(s.initial_offset)} "
                   f"{_unit_words(units, 'position')}")
    if s.initial_velocity != default["initial_velocity"]:
        out.append("initial velocity of the reference" if s.initial_velocity == "reference"
                   else f"initial velocity {_value_words(s.initial_velocity)} "
                        f"{_unit_words(units, 'velocity')}")
    if s.blend is not None:
        out.append(f"blend {s.blend:g} s")
    if s.nominal_urdf is not None:
        out.append(f"nominal model from {s.nominal_urdf}")
    if s.nominal_friction != default["nominal_friction"]:
        out.append(f"nominal friction {s.nominal_friction}")
    if s.control_dt != default["control_dt"]:
        out.append(f"control period {1e3 * s.control_dt:g} ms")
    if s.physics_dt is not None:
        out.append(f"physics step {1e3 * s.physics_dt:g} ms")
    if s.position_limits != default["position_limits"]:
        out.append(f"position limits {s.position_limits}")
    if s.beyond_limits:
        out.append("reference beyond the joint limits run anyway")
    return out


def _value_words(value: Any) -> str:
    """A parameter's value, short: ``0.5``, ``[0.2, 0.1]``."""
    arr = np.asarray(value)
    if arr.dtype.kind in "biuf":
        return f"{float(arr):g}" if arr.ndim == 0 else f"[{', '.join(f'{x:g}' for x in arr.ravel())}]"
    return str(value)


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
