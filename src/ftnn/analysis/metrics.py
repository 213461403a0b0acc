"""Performance indices, pure functions of a :class:`~ftnn.simulation.SimulationResult`.

Per joint (arrays of shape (nv,)):

- IAE (48) ``∫ |e| dt``, ITAE (49) ``∫ t |e| dt``: trapezoidal rule over the samples;
- ISV (50) ``∫ u² dt`` of the applied torque: exact for the zero-order-hold torque
  (``Σ_k τ_k² Δt`` over the N held intervals);
- ``*_sum`` variants: plain sums over the samples (the convention Table 1's magnitudes suggest,
  about 1/Δt times the integral);
- RMS and max ``|e|`` after a settling window; settling time; chattering index
  (total variation of τ per second of run, N·m/s).

A run logged every N-th control instant (``log_every`` > 1) carries running indices taken
in the loop from every instant (:mod:`ftnn.simulation.recorder`): there IAE, ITAE, ISV, the
sample sums, the RMS and max error after a window starting on a logged instant, the peak torque
and the chattering are computed from them, the same (to round-off) as from every instant
logged; the settling time and the network residual are taken from the logged rows (resolved to
the logging period).

Units are given for a revolute joint (rad, N·m); a prismatic joint's indices are in m and N
instead (m·s, N²s, ...: :mod:`ftnn.model.units`). No function here adds two joints together.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from numbers import Real
from typing import TYPE_CHECKING, Any, Generic, Protocol, TypeVar, overload

import numpy as np

from ..controllers.finite_time import settling_time_bound
from ..errors import ParameterError
from ..model.units import KIND, METRIC_UNITS, JointUnits
from ..references.task_metrics import task_summary
from ..validation import strict_keywords

if TYPE_CHECKING:  # metrics are pure functions of a result: no run-time import of the loop
    from ..simulation import SimulationResult


class Trace(Protocol):
    """What the error and torque indices read of a run; a SimulationResult is one, and so is
    the smaller record of a batched sweep run (``ftnn.sweep``). Arrays: first axis = sample:
    ``t`` (N+1,) [s], ``error`` (N+1, nv) [rad], ``tau`` (commanded) and ``tau_applied``
    (N+1, nv) [N·m]; ``control_dt`` [s], ``steps`` (N), ``duration`` [s].
    """

    @property
    def t(self) -> np.ndarray: ...  # noqa: D102
    @property
    def error(self) -> np.ndarray: ...  # noqa: D102
    @property
    def tau(self) -> np.ndarray: ...  # noqa: D102
    @property
    def tau_applied(self) -> np.ndarray: ...  # noqa: D102
    @property
    def control_dt(self) -> float: ...  # noqa: D102
    @property
    def steps(self) -> int: ...  # noqa: D102
    @property
    def duration(self) -> float: ...  # noqa: D102


def _trapz(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    if len(t) < 2:
        return np.zeros(y.shape[1:])
    dt = np.diff(t)[:, None]
    return (0.5 * (y[1:] + y[:-1]) * dt).sum(axis=0)


def _indices(result: Trace) -> Mapping[str, np.ndarray] | None:
    """The running indices of a decimated run (None: every instant is logged, or none kept)."""
    idx = getattr(result, "indices", None)
    return idx if getattr(result, "log_every", 1) > 1 and idx and len(result.t) else None


def iae(result: Trace) -> np.ndarray:
    """``∫ |e(t)| dt`` per joint [rad·s], eq. (48)."""
    idx = _indices(result)
    if idx is not None:  # the trapezoid over every instant: Δt (Σ|e_k| − (|e_0| + |e_N|)/2)
        ends = 0.5 * (np.abs(result.error[0]) + np.abs(result.error[-1]))
        return result.control_dt * (idx["sum_abs_error"].sum(axis=0) - ends)
    return _trapz(np.abs(result.error), result.t)


def itae(result: Trace) -> np.ndarray:
    """``∫ t |e(t)| dt`` per joint [rad·s²], eq. (49)."""
    idx = _indices(result)
    if idx is not None:
        t, e = result.t, np.abs(result.error)
        ends = 0.5 * (t[0] * e[0] + t[-1] * e[-1])
        return result.control_dt * (idx["sum_t_abs_error"].sum(axis=0) - ends)
    return _trapz(result.t[:, None] * np.abs(result.error), result.t)


def isv(result: Trace) -> np.ndarray:
    """∫ u(t)² dt per joint [N²m²s], eq. (50), exact for the held torque."""
    idx = _indices(result)
    if idx is not None:  # the last instant's torque is not held
        held = idx["sum_tau_applied_sq"].sum(axis=0) - result.tau_applied[-1] ** 2
        return held * result.control_dt
    tau = result.tau_applied[:-1]
    return (tau**2).sum(axis=0) * result.control_dt


def max_torque(result: Trace) -> np.ndarray:
    """Max ``|applied τ|`` over the run, per joint [N·m]."""
    idx = _indices(result)
    if idx is not None:
        return np.max(idx["max_abs_tau_applied"], axis=0)
    return np.max(np.abs(result.tau_applied), axis=0)


def sample_sums(result: SimulationResult, sample_dt: float | None = None) -> dict[str, np.ndarray]:
    """IAE, ITAE, ISV as plain sums over samples (Σ|e_k|, Σ t_k|e_k|, Σ τ_k²).

    Args:
        result: The run.
        sample_dt: Sampling period of the sums [s], a multiple of the logging period (the
            result is decimated); default every control instant.

    """
    every = 1
    idx = _indices(result)
    if idx is not None and (sample_dt is None or abs(sample_dt - result.control_dt)
                            <= 1e-9 * result.control_dt):
        return {"iae_sum": idx["sum_abs_error"].sum(axis=0),
                "itae_sum": idx["sum_t_abs_error"].sum(axis=0),
                "isv_sum": idx["sum_tau_applied_sq"].sum(axis=0)}
    if sample_dt is not None:
        log_every = getattr(result, "log_every", 1)
        period = log_every * result.control_dt
        every = int(round(sample_dt / period))
        if every < 1 or abs(every * period - sample_dt) > 1e-9 * sample_dt:
            raise ParameterError(f"sample_dt ({sample_dt:g} s) must be a multiple of the "
                                 f"{'logging' if log_every > 1 else 'control'} period "
                                 f"({period:g} s)")
    e = np.abs(result.error[::every])
    return {
        "iae_sum": e.sum(axis=0),
        "itae_sum": (result.t[::every, None] * e).sum(axis=0),
        "isv_sum": (result.tau_applied[::every] ** 2).sum(axis=0),
    }


def _after(result: Trace, settle: float) -> np.ndarray:
    if settle < 0:
        raise ParameterError(f"settle window must be ≥ 0 s, got {settle}")
    mask = result.t >= result.t[0] + settle - 1e-12
    if not mask.any():
        raise ParameterError(f"settle window {settle} s is longer than the run ({result.duration} s)")
    return mask


def _first(result: Trace, settle: float) -> int:
    """The first logged row at or after ``settle`` s."""
    return int(np.argmax(_after(result, settle)))


def rms_error(result: Trace, settle: float = 1.0) -> np.ndarray:
    """RMS of e after ``settle`` seconds, per joint [rad] (a decimated run: from the first
    logged instant at or after it, over every control instant).
    """
    idx = _indices(result)
    if idx is not None:
        i = _first(result, settle)
        count = (len(result.t) - 1 - i) * getattr(result, "log_every", 1) + 1
        return np.sqrt((result.error[i] ** 2 + idx["sum_error_sq"][i + 1:].sum(axis=0)) / count)
    e = result.error[_after(result, settle)]
    return np.sqrt(np.mean(e**2, axis=0))


def max_error(result: Trace, settle: float = 1.0) -> np.ndarray:
    """Max ``|e|`` after ``settle`` seconds, per joint [rad] (a decimated run: as
    :func:`rms_error`).
    """
    idx = _indices(result)
    if idx is not None:
        i = _first(result, settle)
        return np.max(np.vstack([np.abs(result.error[i])[None], idx["max_abs_error"][i + 1:]]),
                      axis=0)
    return np.max(np.abs(result.error[_after(result, settle)]), axis=0)


#: The settling band of the tracking error e per position unit (:func:`summary`,
#: :func:`settling_report`): 1 mrad on a revolute joint, 1 mm on a prismatic one (comparable
#: at the metre-scale lever of an arm: 1 mrad there is 1 mm at the tool; docs/equations.md,
#: "Units inside the laws").
SETTLING_BAND: Mapping[str, float] = {"rad": 1e-3, "m": 1e-3}
#: ... and of z = ė + K1 Sig(e)^α per unit (rad/s, m/s): z magnifies tiny errors (1e-6 rad
#: of hold error already gives z ~ 1e-3).
SETTLING_BAND_Z: Mapping[str, float] = {"rad": 3e-3, "m": 3e-3}


def settling_time(signal: np.ndarray, t: np.ndarray, tol: float | np.ndarray) -> np.ndarray:
    """First time after which ``|signal|`` stays ≤ tol, per column; ``inf`` if it never settles.

    Args:
        signal: shape (N, nv).
        t: shape (N,) [s].
        tol: Band half-width (same unit as ``signal``): a scalar, or per column (nv,) (each
            joint's band in its own unit, :func:`bands`).

    """
    outside = np.abs(signal) > tol
    out = np.empty(signal.shape[1])
    for i in range(signal.shape[1]):
        idx = np.flatnonzero(outside[:, i])
        if idx.size == 0:
            out[i] = t[0]
        elif idx[-1] == len(t) - 1:
            out[i] = np.inf
        else:
            out[i] = t[idx[-1] + 1]
    return out


def chattering(result: Trace) -> np.ndarray:
    """Total variation of the commanded torque per second, per joint [N·m/s]."""
    if result.steps < 1:
        return np.zeros(result.tau.shape[1])
    idx = _indices(result)
    if idx is not None:
        return idx["sum_tau_variation"].sum(axis=0) / result.duration
    return np.abs(np.diff(result.tau, axis=0)).sum(axis=0) / result.duration


def settle_window(duration: float, settle: float = 1.0) -> float:
    """The settling window of a run's error metrics [s]: ``settle``, at most half the run."""
    return min(settle, 0.5 * duration)


def residual_window(result: SimulationResult, last: float = 2.0) -> float:
    """The window of :func:`network_residual` [s]: the last ``last`` s, at most half the run."""
    return min(last, 0.5 * result.duration)


def _residual_terms(result: SimulationResult, last: float,
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``w``, ``w − ŵ`` and the commanded acceleration over :func:`residual_window`
    (each (K, nv)), or None for a run without the network's diagnostics.
    """
    d = result.diagnostics
    if "w" not in d or "w_hat" not in d or result.steps < 1:
        return None
    window = residual_window(result, last)
    k = result.t >= result.t[-1] - window - 1e-12
    a = d["a_cmd"][k] if "a_cmd" in d else np.zeros_like(d["w"][k])
    return d["w"][k], d["w"][k] - d["w_hat"][k], a


def _floor(a: np.ndarray) -> float:
    """The mean square of w [(rad/s²)² or (m/s²)²] at most which there is nothing to learn."""
    return max(NO_UNCERTAINTY * float(np.sqrt(np.mean(a**2))), NO_UNCERTAINTY_FLOOR) ** 2


def _ratio(w: np.ndarray, r: np.ndarray, a: np.ndarray) -> float:
    """``RMS(r)/RMS(w)`` over every sample and column together; NaN at most :func:`_floor`."""
    w2 = float(np.mean(w**2))
    return float(np.sqrt(np.mean(r**2) / w2)) if w2 > _floor(a) else float("nan")


def network_residual(result: SimulationResult, last: float = 2.0,
                     ) -> tuple[np.ndarray, float] | None:
    """How much of the lumped uncertainty the network leaves: ``RMS(w − ŵ)/RMS(w)``.

    Over the last ``last`` seconds (at most the second half of the run); per joint (nv,) and
    over all joints together (the RMS of the whole vectors: a figure of one unit only on a
    robot whose joints share one; per unit :func:`network_residual_by_unit`). 0 is a perfect
    estimate, 1 is no better than ŵ = 0, above 1 worse. NaN where there is no uncertainty to
    learn: RMS(w) at most :data:`NO_UNCERTAINTY` times the RMS of the commanded acceleration,
    or at most :data:`NO_UNCERTAINTY_FLOOR` (an exact nominal model without friction or
    disturbance leaves only round-off in w, also while a set-point is held). None for a run
    without both ``w`` and ``w_hat`` diagnostics (not NNFTC).
    """
    terms = _residual_terms(result, last)
    if terms is None:
        return None
    w, r, a = terms
    floor = _floor(a)
    w2 = np.mean(w**2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_joint = np.where(w2 > floor, np.sqrt(np.mean(r**2, axis=0) / w2), np.nan)
    return per_joint, _ratio(w, r, a)


def network_residual_by_unit(result: SimulationResult, units: JointUnits | None = None,
                             last: float = 2.0) -> dict[str, float] | None:
    """:func:`network_residual`'s ratio over all joints, per unit: position unit (``"m"``,
    ``"rad"``) → ``RMS(w − ŵ)/RMS(w)`` over the joints of that unit (``units``, default the
    result's :meth:`~ftnn.model.units.JointUnits.of_result`), so that no RMS mixes m/s² with rad/s²;
    one entry, equal to the whole ratio, on a robot whose joints share one unit. None where
    :func:`network_residual` is.
    """
    terms = _residual_terms(result, last)
    if terms is None:
        return None
    w, r, a = terms
    units = JointUnits.of_result(result) if units is None else units
    return {u: _ratio(w[:, idx], r[:, idx], a[:, idx]) for u, idx in units.groups().items()}


#: Relative size of w (to the commanded acceleration) below which a run has nothing to learn.
NO_UNCERTAINTY = 1e-6
#: ... and the absolute RMS(w) [rad/s²] below which it has nothing to learn in any case.
NO_UNCERTAINTY_FLOOR = 1e-9


T = TypeVar("T")

#: The per-joint fields of a :class:`Summary`, in order, with their units on a revolute joint
#: (a prismatic joint's are in m and N: :attr:`Summary.units`, :mod:`ftnn.model.units`).
SUMMARY_UNITS: dict[str, str] = {
    "iae": "rad·s", "itae": "rad·s²", "isv": "N²m²s", "iae_sum": "rad", "itae_sum": "rad·s",
    "isv_sum": "N²m²", "rms_error": "rad", "max_error": "rad", "settling_time": "s",
    "chattering": "N·m/s", "max_torque": "N·m", "residual_ratio": "1",
}


class _Index(Generic[T]):
    """A key of a :class:`Summary` read as a typed attribute (``s.iae`` is ``s["iae"]``)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> _Index[T]: ...
    @overload
    def __get__(self, obj: Summary, owner: type | None = None) -> T: ...
    def __get__(self, obj: Summary | None, owner: type | None = None) -> T | _Index[T]:
        return self if obj is None else obj.get(self.name)  # type: ignore[return-value]


@strict_keywords
class Summary(dict[str, Any]):
    """Every index of one run (what :func:`summary` returns): a dict of lists (JSON-ready:
    ``--json``'s ``metrics``, ``s["iae"]``, ``dict(s)``) whose keys are also typed attributes,
    printed as a table (one row per index, one column per joint).

    Per joint, lists of ``nv`` floats: ``iae`` [rad·s] (eq. 48), ``itae`` [rad·s²] (eq. 49),
    ``isv`` [N²m²s] (eq. 50), their sample sums ``iae_sum`` [rad], ``itae_sum`` [rad·s],
    ``isv_sum`` [N²m²] (:func:`sample_sums`), ``rms_error`` and ``max_error`` [rad] after the
    settling window, ``settling_time`` [s] (inf if never), ``chattering`` [N·m/s],
    ``max_torque`` [N·m] (applied); these are the units of a revolute joint, a prismatic
    joint's are in m and N (``units``: the :class:`~ftnn.model.units.JointUnits`,
    :meth:`unit_lists`). For NNFTC only (not keys otherwise; the attributes are then
    None): ``residual_ratio`` per joint, ``residual_window_s`` [s] and, on a robot whose joints
    share one unit, ``residual_ratio_all`` (:func:`network_residual`), on one mixing units
    ``residual_ratio_by_unit`` instead (position unit → ratio,
    :func:`network_residual_by_unit`). Always ``sensors`` (the measurement model, one line) and
    ``effort_excess`` (:func:`ftnn.plants.effort.excess`). ``joints`` names the joints and ``units``
    gives their units (neither is a key).
    """

    iae: _Index[list[float]] = _Index()
    itae: _Index[list[float]] = _Index()
    isv: _Index[list[float]] = _Index()
    iae_sum: _Index[list[float]] = _Index()
    itae_sum: _Index[list[float]] = _Index()
    isv_sum: _Index[list[float]] = _Index()
    rms_error: _Index[list[float]] = _Index()
    max_error: _Index[list[float]] = _Index()
    settling_time: _Index[list[float]] = _Index()
    chattering: _Index[list[float]] = _Index()
    max_torque: _Index[list[float]] = _Index()
    residual_ratio: _Index[list[float] | None] = _Index()
    residual_ratio_all: _Index[float | None] = _Index()
    residual_ratio_by_unit: _Index[dict[str, float] | None] = _Index()
    residual_window_s: _Index[float | None] = _Index()
    sensors: _Index[str] = _Index()
    effort_excess: _Index[list[dict[str, Any]]] = _Index()
    task: _Index[dict[str, Any] | None] = _Index()

    def __init__(self, indices: Mapping[str, Any], joints: Sequence[str] = (),
                 units: JointUnits | None = None) -> None:
        super().__init__(indices)
        self.joints = tuple(joints)
        nv = len(self.get("iae", ()))
        self.units = JointUnits(position=("rad",) * nv) if units is None else units

    def unit_lists(self) -> dict[str, list[str]]:
        """Each per-joint index of this summary → its joints' units (``--json``'s ``units``)."""
        return self.units.metrics(k for k in self if self[k] is not None)

    def __repr__(self) -> str:
        """A table: one row per index, one column per joint (4 significant digits)."""
        joints = self.joints or tuple(f"joint{i + 1}" for i in range(len(self.get("iae", ()))))
        mixed = not self.units.uniform  # then each value carries its unit
        width = max(11 + 8 * mixed, *(len(j) + 2 for j in joints))
        lines = [f"Summary ({self.get('sensors', '')}):",
                 f"  {'index [unit]':24s}" + "".join(f"{j:>{width}s}" for j in joints)]
        for key, unit in SUMMARY_UNITS.items():
            if key in self and self[key] is not None:
                if mixed:
                    cells = (f"{v:.4g} {u}" for v, u in zip(self[key], self.units.of(key)))
                    lines.append(f"  {key:24s}" + "".join(f"{c:>{width}s}" for c in cells))
                    continue
                if self.units.position and key in METRIC_UNITS["rad"]:
                    unit = self.units.of(key)[0]
                lines.append(f"  {f'{key} [{unit}]':24s}" + "".join(f"{v:>{width}.4g}" for v in self[key]))
        if "residual_ratio_all" in self:
            lines.append(f"  residual_ratio_all {self['residual_ratio_all']:.4g} over the last "
                         f"{self['residual_window_s']:g} s")
        for u, ratio in (self.get("residual_ratio_by_unit") or {}).items():
            lines.append(f"  residual_ratio over the {KIND[u]} joints {ratio:.4g} over the last "
                         f"{self['residual_window_s']:g} s")
        lines.extend(f"  effort limit passed: {e}" for e in self.get("effort_excess", ()))
        return "\n".join(lines)


def bands(tol: float | Mapping[str, float], units: JointUnits) -> np.ndarray:
    """A settling band per joint (nv,) in each joint's unit: ``tol`` by position unit
    (``{"rad": …, "m": …}``, each in that unit: rad or m for e, rad/s or m/s for z), or a
    number for every unit. A unit of the robot that ``tol`` leaves out is a ParameterError.
    """
    by_unit = tol if isinstance(tol, Mapping) else dict.fromkeys(units.position, tol)
    missing = sorted(set(units.position) - set(by_unit))
    if missing:
        raise ParameterError(f"settling band: no value for the {', '.join(KIND[u] for u in missing)} "
                             f"joints (unit {', '.join(missing)}); got bands for {sorted(by_unit)}")
    for u in dict.fromkeys(units.position):
        value = by_unit[u]
        if not (isinstance(value, Real) and not isinstance(value, bool) and np.isfinite(value)
                and value >= 0):
            raise ParameterError(f"settling band of the {KIND[u]} joints must be a number ≥ 0 "
                                 f"[{u}], got {value!r}")
    return np.array([float(by_unit[u]) for u in units.position])


def _band_entries(name: str, tol: float | Mapping[str, float], units: JointUnits,
                  ) -> dict[str, Any]:
    """How a report states a band: ``{name: value}`` on a robot whose joints share one unit,
    ``{name_by_unit: {unit: value}}`` on one mixing units (never one number for two units).
    """
    values = bands(tol, units)
    if units.uniform:
        return {name: float(values[0])}
    return {f"{name}_by_unit": {u: float(values[idx[0]]) for u, idx in units.groups().items()}}


def summary(result: SimulationResult, settle: float = 1.0,
            tol: float | Mapping[str, float] = SETTLING_BAND) -> Summary:
    """Every index of a run, per joint: a :class:`Summary` (also a JSON-ready mapping).

    Args:
        result: The run.
        settle: Start of the window of ``rms_error`` and ``max_error`` [s].
        tol: Band of ``settling_time`` per position unit (default :data:`SETTLING_BAND`:
            1e-3 rad, 1e-3 m), or one number in each joint's unit (:func:`bands`).

    Returns:
        :class:`Summary`: iae, itae, isv (+ sample sums), rms_error, max_error, settling_time,
        chattering, max_torque; for NNFTC also ``residual_ratio`` per joint,
        ``residual_ratio_all`` (``residual_ratio_by_unit`` on a robot mixing units) and its
        window ``residual_window_s``, see :func:`network_residual`; always ``sensors`` and
        ``effort_excess``: the joints whose
        commanded torque passed the run's ``effort_limit``, each
        ``{joint, limit, peak, time_beyond_s}`` [N·m, s] (:func:`ftnn.plants.effort.excess`); for a
        task-space reference ``task``: the frame's ``position_error_rms``,
        ``position_error_max`` [m] and ``orientation_error_max`` [rad] after ``settle`` s
        (:func:`ftnn.references.task_metrics.task_summary`).

    """
    out = {
        "iae": iae(result),
        "itae": itae(result),
        "isv": isv(result),
        **sample_sums(result),
        "rms_error": rms_error(result, settle),
        "max_error": max_error(result, settle),
        "settling_time": settling_time(result.error, result.t,
                                       bands(tol, JointUnits.of_result(result))),
        "chattering": chattering(result),
        "max_torque": max_torque(result),
    }
    lists: dict[str, Any] = {k: [float(x) for x in v] for k, v in out.items()}
    residual = network_residual(result)
    if residual is not None:
        lists["residual_ratio"] = [float(x) for x in residual[0]]
        units = JointUnits.of_result(result)
        if units.uniform:
            lists["residual_ratio_all"] = residual[1]
        else:
            lists["residual_ratio_by_unit"] = network_residual_by_unit(result, units)
        lists["residual_window_s"] = residual_window(result)
    lists["sensors"] = result.sensors
    lists["effort_excess"] = result.effort_excess
    task = task_summary(result, settle)
    if task is not None:
        lists["task"] = task
    return Summary(lists, joints=result.joint_names, units=JointUnits.of_result(result))


def settling_report(result: SimulationResult, k1: Any, k2: Any, alpha: float,
                    tol_e: float | Mapping[str, float] = SETTLING_BAND,
                    tol_z: float | Mapping[str, float] = SETTLING_BAND_Z) -> dict[str, Any]:
    """The eq. (23) bound from a run's initial state next to the measured settling times.

    The bound applies to the ideal loop (exact nominal model, no disturbance, continuous time);
    elsewhere it is reported for comparison only.

    Args:
        result: A run of ``ftc`` or ``nnftc`` (its diagnostics carry ``z``).
        k1, k2, alpha: The controller's gains.
        tol_e: Band for x1 = e per position unit [rad, m] (default :data:`SETTLING_BAND`), or
            one number in each joint's unit. tol_z: Band for z per unit [rad/s, m/s] (default
            :data:`SETTLING_BAND_Z`).

    Returns:
        ``bound_s``, per-joint ``settling_e_s`` and ``settling_z_s`` (inf if never), the bands:
        ``tol_e`` and ``tol_z`` on a robot whose joints share one unit, else ``tol_e_by_unit``
        and ``tol_z_by_unit`` (position unit → band).

    """
    z = result.diagnostics["z"]
    units = JointUnits.of_result(result)
    return {
        "bound_s": settling_time_bound(result.error[0], z[0], k1, k2, alpha),
        "settling_e_s": [float(x) for x in settling_time(result.error, result.t,
                                                         bands(tol_e, units))],
        "settling_z_s": [float(x) for x in settling_time(z, result.t, bands(tol_z, units))],
        **_band_entries("tol_e", tol_e, units),
        **_band_entries("tol_z", tol_z, units),
    }
