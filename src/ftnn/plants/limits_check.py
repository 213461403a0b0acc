"""Joint limits respected: a reference that leaves them is refused before the run, and a run
whose joints pass them says so.

Two checks, both against the robot description's limits (:class:`Bounds`: the URDF position
range of each bounded joint, from :func:`ftnn.robot.limits.joint_limits`, continuous joints
unbounded; the URDF velocity limit, ``model.velocityLimit``, 0 or ∞ meaning none):

- :func:`check_reference`, before a run: the reference is sampled where the run will follow
  it (every control instant ``k·control_dt`` of the whole duration, blends included), and the
  first joint to leave its range or exceed its velocity limit is named in one
  :class:`ftnn.errors.ReferenceLimitError` line (joint, value, limit, first time). The opt-out
  (``beyond_limits=True``, ``--beyond-limits``, the scenario key ``beyond_limits``) runs it
  anyway with one :class:`ftnn.errors.BeyondLimitsWarning`. :func:`check_start` refuses a
  start (the initial coordinates and velocity) outside them the same way.
- :func:`passes` and :func:`warn_passes`, after a run: the joints whose simulated position
  went past a limit (at the control instants), one :class:`ftnn.errors.PositionLimitWarning`
  line listing each joint with how far and when first. The plant's ``position_limits``
  setting (:data:`POSITION_LIMITS`) says what a plant does at a limit: ``"warn"`` (default:
  nothing physical, this warning), ``"stop"`` (a hard stop,
  :class:`ftnn.plants.PinocchioPlant`; docs/limits.md), ``"off"`` (nothing, no warning).

Units per joint type: m and m/s for prismatic joints, rad and rad/s otherwise.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np
import pinocchio as pin

from ..errors import (
    BeyondLimitsWarning,
    ParameterError,
    PositionLimitWarning,
    ReferenceLimitError,
    user_stacklevel,
)
from ..model.units import coordinate_units
from ..robot.limits import joint_limits
from ..validation import strict_keywords

if TYPE_CHECKING:
    from ..references.trajectories import Trajectory

__all__ = ["POSITION_LIMITS", "Bounds", "PositionLimits", "batch_passes",
           "check_position_limits", "check_reference", "check_start", "passes", "plant_bounds",
           "plant_passes", "reference_violation", "warn_batch_passes", "warn_passes",
           "warn_plant_passes", "warn_runs_passes"]

#: What a plant does when a joint reaches a position limit (docs/limits.md).
PositionLimits = Literal["warn", "stop", "off"]
POSITION_LIMITS: tuple[str, ...] = get_args(PositionLimits)

#: Relative slack of the checks (a reference that ends exactly on a limit is within it).
SLACK = 1e-9

#: The opt-out, as the message names it.
OPT_OUT = "pass --beyond-limits / beyond_limits=True to run it anyway"


def check_position_limits(value: Any) -> PositionLimits:
    """``value`` if it is one of :data:`POSITION_LIMITS`, else a one-line ParameterError."""
    if value not in POSITION_LIMITS:
        raise ParameterError(f"position_limits must be one of {list(POSITION_LIMITS)}, got "
                             f"{value!r}")
    return value  # type: ignore[no-any-return]


@strict_keywords
@dataclass(frozen=True, eq=False)
class Bounds:
    """A robot's joint limits in joint coordinates, each (nv,): ``lower``, ``upper`` [rad or m]
    (±∞: unbounded), ``velocity`` [rad/s or m/s] (∞: none); ``names`` and the position
    ``units`` per joint (``"m"`` for prismatic joints, else ``"rad"``).

    A range of zero width (lower = upper, what a URDF that leaves both out is read as) is no
    range: such a joint is unbounded (:func:`ftnn.robot.limits.joint_limits`).
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    names: tuple[str, ...]
    units: tuple[str, ...]

    @classmethod
    def of_model(cls, model: pin.Model, names: Sequence[str] | None = None) -> Bounds:
        """The limits of a Pinocchio model (names default to the model's joint names)."""
        lower, upper = joint_limits(model)  # a range of zero width is none there
        vel = np.array(model.velocityLimit, dtype=float).reshape(-1)
        if vel.shape != (model.nv,):
            vel = np.full(model.nv, np.inf)
        vel = np.where((vel > 0) & (vel < 1e10), vel, np.inf)
        names = tuple(names) if names is not None else tuple(list(model.names)[1:])
        return cls(lower, upper, vel, names, coordinate_units(model))

    @property
    def any_position(self) -> bool:
        """Whether any joint has a finite position limit."""
        return bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any())


def plant_bounds(plant: Any) -> Bounds | None:
    """The :class:`Bounds` of a plant's model (``plant.model``, a Pinocchio model), or None
    where the plant has none (a user plant without one is not checked).
    """
    model = getattr(plant, "model", None)
    if not isinstance(model, pin.Model):
        return None
    names = getattr(plant, "joint_names", None)
    return Bounds.of_model(model, names if names and len(names) == model.nv else None)


def _first(beyond: np.ndarray) -> tuple[int, int] | None:
    """(sample, joint) of the earliest True in ``beyond`` (T, nv) (lowest joint on a tie)."""
    rows = beyond.any(axis=1)
    if not rows.any():
        return None
    k = int(np.argmax(rows))
    return k, int(np.argmax(beyond[k]))


def reference_violation(reference: Trajectory, samples: int, control_dt: float,
                        bounds: Bounds) -> str | None:
    """The refusal line of a reference that leaves ``bounds`` over ``samples`` control instants
    ``k·control_dt`` [s] (k = 0..samples−1), or None if it stays within them.

    Position first (the earliest sample and joint leaving its range), then velocity; the value
    named is the worst the joint reaches on that side, the time the first instant beyond.
    """
    t = np.arange(samples) * control_dt
    q, v, _ = reference.sample(t)
    return _violation("reference", np.asarray(q, dtype=float), np.asarray(v, dtype=float),
                      bounds, lambda k: f"first at t = {t[k]:.4g} s")


def _violation(subject: str, q: np.ndarray, v: np.ndarray, bounds: Bounds,
               when: Callable[[int], str]) -> str | None:
    """The refusal line of ``subject``'s coordinates ``q`` and velocities ``v`` (K, nv) against
    ``bounds`` (``when(k)``: where row k is, e.g. its time), or None if within them.
    """
    lo, hi, vmax = bounds.lower, bounds.upper, bounds.velocity
    slack_q = SLACK * np.maximum(1.0, np.maximum(np.abs(np.where(np.isfinite(lo), lo, 0.0)),
                                                 np.abs(np.where(np.isfinite(hi), hi, 0.0))))
    above, below = q > hi + slack_q, q < lo - slack_q
    first = _first(above | below)
    if first is not None:
        k, j = first
        unit = bounds.units[j]
        if above[k, j]:
            value, rel, limit = float(q[:, j].max()), ">", f"upper limit {hi[j]:.6g} {unit}"
        else:
            value, rel, limit = float(q[:, j].min()), "<", f"lower limit {lo[j]:.6g} {unit}"
        return (f"{subject} leaves joint {bounds.names[j]!r} range: {value:.6g} {unit} {rel} "
                f"{limit} {when(k)}{_others(above | below, j, bounds)} ({OPT_OUT})")
    fast = np.abs(v) > vmax * (1.0 + SLACK)
    first = _first(fast)
    if first is not None:
        k, j = first
        unit = f"{bounds.units[j]}/s"
        return (f"{subject} exceeds joint {bounds.names[j]!r} velocity limit: "
                f"{float(np.abs(v[:, j]).max()):.6g} {unit} > {vmax[j]:.6g} {unit} "
                f"{when(k)}{_others(fast, j, bounds)} ({OPT_OUT})")
    return None


def _others(beyond: np.ndarray, j: int, bounds: Bounds) -> str:
    """``"; also joints 'a', 'b'"`` for the other joints ever beyond, else ``""``."""
    others = [bounds.names[i] for i in np.flatnonzero(beyond.any(axis=0)) if i != j]
    return f"; also joint{'s' if len(others) > 1 else ''} {', '.join(map(repr, others))}" if (
        others) else ""


def check_reference(reference: Trajectory, samples: int, control_dt: float,
                    bounds: Bounds | None, *, beyond_limits: bool = False) -> None:
    """Refuse a reference that leaves the joint limits over the run's ``samples`` control
    instants (:func:`reference_violation`); with ``beyond_limits`` warn instead.

    Raises:
        ReferenceLimitError: one line naming the joint, the value, the limit and the first
            time, and the opt-out.

    """
    if bounds is None:
        return
    problem = reference_violation(reference, samples, control_dt, bounds)
    _refuse(problem, beyond_limits)


def _refuse(problem: str | None, beyond_limits: bool) -> None:
    """Raise :class:`ReferenceLimitError` with ``problem`` (a violation's line, or None: nothing
    to say), or, with ``beyond_limits``, warn it (:class:`ftnn.errors.BeyondLimitsWarning`).
    """
    if problem is None:
        return
    if not beyond_limits:
        raise ReferenceLimitError(problem)
    warnings.warn(problem.replace(f" ({OPT_OUT})", "") + " (run anyway: beyond_limits)",
                  BeyondLimitsWarning, stacklevel=user_stacklevel())


def check_start(coordinates: np.ndarray, velocity: np.ndarray, bounds: Bounds | None, *,
                beyond_limits: bool = False) -> None:
    """Refuse a start outside the joint limits, as :func:`check_reference` refuses a reference:
    the initial coordinates (nv,) or, for lockstep runs, (B, nv) [rad or m] outside a joint's
    position range, or the initial velocity (same shape) [rad/s or m/s] beyond its limit; with
    ``beyond_limits`` warn instead.

    Raises:
        ReferenceLimitError: one line naming the joint, the value, the limit, "at t = 0 (the
            initial state)" (and the run, of several), and the opt-out.

    """
    if bounds is None:
        return
    q = np.atleast_2d(np.asarray(coordinates, dtype=float))
    v = np.atleast_2d(np.asarray(velocity, dtype=float))
    several = len(q) > 1
    problem = _violation("the start", q, v, bounds, lambda k: "at t = 0 (the initial state"
                         + (f" of run {k})" if several else ")"))
    _refuse(problem, beyond_limits)


def passes(t: np.ndarray, coordinates: np.ndarray, bounds: Bounds) -> list[dict[str, Any]]:
    """The joints whose position went past a limit in a run, each ``{joint, side, limit,
    amount, unit, time}``: the largest amount beyond [rad or m] and the first time [s] it was.

    Args:
        t: Sample instants (N,) [s].
        coordinates: Joint coordinates per sample (N, nv) [rad or m].
        bounds: The limits.

    """
    q = np.asarray(coordinates, dtype=float)
    if not len(q) or not bounds.any_position:
        return []
    out = []
    for side, over in (("upper", q - bounds.upper), ("lower", bounds.lower - q)):
        limit = bounds.upper if side == "upper" else bounds.lower
        slack = SLACK * np.maximum(1.0, np.abs(np.where(np.isfinite(limit), limit, 0.0)))
        beyond = over > slack
        for j in map(int, np.flatnonzero(beyond.any(axis=0))):
            out.append({"joint": bounds.names[j], "side": side, "limit": float(limit[j]),
                        "amount": float(over[:, j].max()), "unit": bounds.units[j],
                        "time": float(t[int(np.argmax(beyond[:, j]))])})
    return sorted(out, key=lambda r: r["time"])


def warn_passes(report: list[dict[str, Any]], controller: str = "the controller") -> None:
    """One :class:`ftnn.errors.PositionLimitWarning` line for a :func:`passes` report of a run
    of ``controller``: every joint that passed a limit with the amount and the first time
    (nothing if none did).
    """
    if not report:
        return
    joints = ", ".join(f"{r['joint']!r} {r['amount']:.3g} {r['unit']} beyond its {r['side']} "
                       f"limit {r['limit']:.4g} {r['unit']} (first at t = {r['time']:.4g} s)"
                       for r in report)
    warnings.warn(f"under {controller}, joints passed their position limits (the plant does not "
                  f"stop them): {joints}; position_limits = 'stop' (--position-limits stop) "
                  "enforces them", PositionLimitWarning, stacklevel=user_stacklevel())


def plant_passes(plant: Any, t: np.ndarray, q: np.ndarray) -> list[dict[str, Any]] | None:
    """The :func:`passes` report of a run on ``plant`` from its logged configurations ``q``
    (N, nq) at the instants ``t`` (N,) [s], where the plant's ``position_limits`` is ``"warn"``
    (a plant without the setting counts as ``"warn"``); None where nothing is checked.
    """
    if getattr(plant, "position_limits", "warn") != "warn":
        return None
    bounds = plant_bounds(plant)
    if bounds is None or not bounds.any_position or not len(q):
        return None
    return passes(t, plant.joint_space.coordinates(np.asarray(q)), bounds)


def warn_plant_passes(plant: Any, t: np.ndarray, q: np.ndarray,
                      controller: str = "the controller") -> None:
    """After a run of ``controller`` on ``plant``: :func:`warn_passes` of its
    :func:`plant_passes` report (nothing where it is not checked).
    """
    report = plant_passes(plant, t, q)
    if report:
        warn_passes(report, controller)


def batch_passes(plant: Any, t: np.ndarray, reference: Trajectory,
                 errors: Sequence[np.ndarray]) -> list[list[dict[str, Any]]] | None:
    """The :func:`passes` report of each of lockstep runs on ``plant`` (which log no
    positions), where ``position_limits`` is ``"warn"``; None where nothing is checked. A
    joint's coordinate is the reference's (sampled at the instants ``t`` (N,) [s]) plus the
    run's error (``errors``: each run's (n_i, nv), n_i ≤ N).
    """
    if getattr(plant, "position_limits", "warn") != "warn" or not errors:
        return None
    bounds = plant_bounds(plant)
    if bounds is None or not bounds.any_position:
        return None
    reference_q = np.asarray(reference.sample(t)[0], dtype=float)
    return [passes(t[:len(e)], reference_q[:len(e)] + e, bounds) for e in errors]


def warn_batch_passes(plant: Any, t: np.ndarray, reference: Trajectory,
                      errors: Sequence[np.ndarray], controller: str = "the controller") -> None:
    """After lockstep runs on ``plant`` (:func:`ftnn.simulate_batch`): :func:`warn_runs_passes`
    of their :func:`batch_passes` reports (``errors``: the runs that did not diverge).
    """
    reports = batch_passes(plant, t, reference, errors)
    if reports:
        warn_runs_passes(reports, controller)


def warn_runs_passes(reports: Sequence[list[dict[str, Any]]], controller: str = "the controller",
                     runs_of: str = "lockstep runs") -> None:
    """One :class:`ftnn.errors.PositionLimitWarning` line for the :func:`passes` reports of
    several runs (``runs_of``: what they are, e.g. ``"lockstep runs"``) that passed a limit:
    per joint and side, the largest amount over the runs, the earliest time and how many runs
    (the warning points at the first caller outside ftnn).
    """
    merged: dict[tuple[str, str], dict[str, Any]] = {}
    runs = 0
    for report in reports:
        runs += bool(report)
        for r in report:
            m = merged.setdefault((r["joint"], r["side"]), {**r, "runs": 0})
            m["amount"], m["time"] = max(m["amount"], r["amount"]), min(m["time"], r["time"])
            m["runs"] += 1
    if not runs:
        return
    joints = ", ".join(f"{r['joint']!r} up to {r['amount']:.3g} {r['unit']} beyond its "
                       f"{r['side']} limit {r['limit']:.4g} {r['unit']} (first at t = "
                       f"{r['time']:.4g} s, in {r['runs']} run{'s' if r['runs'] > 1 else ''})"
                       for r in sorted(merged.values(), key=lambda r: r["time"]))
    warnings.warn(f"under {controller}, {runs} of {len(reports)} {runs_of} passed joint "
                  f"position limits (the plant does not stop them): {joints}; position_limits "
                  "= 'stop' (--position-limits stop) enforces them", PositionLimitWarning,
                  stacklevel=user_stacklevel())
