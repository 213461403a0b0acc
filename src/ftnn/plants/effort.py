"""Effort limits said out loud: where the commanded torque passed a joint's URDF effort limit.

:func:`excess` measures it on a run's arrays; :func:`warn_excess` issues one
:class:`ftnn.errors.EffortLimitWarning` per run, one line listing every joint beyond its limit.
The torque of sample k is held over ``[t_k, t_k+1)``, so the time beyond a limit is ``dt`` per
sample beyond it (the last sample, which is not applied, excluded). A limit of 0 or ∞ (the URDF
gives none) is not checked; :func:`warn_unclipped` names such joints where the plant clips.
:func:`model_limits` is where a run's limits come from when nobody gave them: the plant's
Pinocchio model's ``effortLimit`` (whoever built the plant), else its clipping limits.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import EffortLimitWarning, user_stacklevel
from ..model.units import METRIC_UNITS, coordinate_units


def excess(tau: np.ndarray, limit: np.ndarray, control_dt: float,
           names: Sequence[str]) -> list[dict[str, Any]]:
    """The joints whose ``|τ|`` passed their limit, each ``{joint, limit, peak, time_beyond_s}``.

    Args:
        tau: Commanded effort per sample (N+1, nv) [N·m, or N on a prismatic joint].
        limit: Effort limit per joint (nv,) [N·m or N].
        control_dt: Control period [s].
        names: Joint names (nv,).

    """
    applied = np.abs(np.asarray(tau)[:-1])
    if not applied.size:
        return []
    checked = (limit > 0) & np.isfinite(limit)
    beyond = (applied > limit) & checked
    return excess_of(applied.max(axis=0), beyond.sum(axis=0), limit, control_dt, names)


def excess_of(peak: np.ndarray, count: np.ndarray, limit: np.ndarray, control_dt: float,
              names: Sequence[str]) -> list[dict[str, Any]]:
    """:func:`excess` from each joint's peak ``|τ|`` (nv,) and count of held instants beyond its
    limit (nv,) (what a run logged every N-th instant keeps of every instant).
    """
    return [{"joint": names[i], "limit": float(limit[i]), "peak": float(peak[i]),
             "time_beyond_s": float(count[i] * control_dt)}
            for i in map(int, np.flatnonzero(count))]


def effort_units(model: Any, nv: int) -> tuple[str, ...]:
    """The unit of each joint's effort (nv,): ``"N"`` on a prismatic joint, ``"N·m"`` otherwise
    (also every joint when ``model``, a ``pin.Model``, is None), from :mod:`ftnn.model.units`.
    """
    units = coordinate_units(model) if model is not None else ()
    if len(units) != nv:
        return ("N·m",) * nv
    return tuple(METRIC_UNITS[u]["effort"] for u in units)


def model_limits(plant: Any) -> np.ndarray | None:
    """The effort limits a run on ``plant`` is checked against (nv,) [N·m or N]: the URDF's,
    the ``effortLimit`` of the plant's Pinocchio ``model`` (a :class:`~ftnn.plants.PinocchioPlant`
    or :class:`~ftnn.plants.MujocoPlant`, whoever made it: a scenario or your own code); for a
    plant without one, its clipping limits (None if it does not clip: then pass
    ``effort_limit`` to :func:`ftnn.simulate`).
    """
    limit = getattr(getattr(plant, "model", None), "effortLimit", None)
    if limit is not None and len(limit) == plant.nv:
        return np.array(limit, dtype=float)
    clip = getattr(plant, "effort_limit", None)
    return None if clip is None else np.array(clip, dtype=float)


def describe_excess(report: list[dict[str, Any]], controller: str,
                    units: Sequence[str] | None = None,
                    names: Sequence[str] | None = None) -> str:
    """One line for an :func:`excess` report: every joint beyond, its peak and limit (in the
    joint's unit) and how long it was beyond, e.g. ``x 142.6 N (limit 100 N, beyond it for
    0.031 s)``.

    ``units`` (nv,) and ``names`` (nv,) give each joint's effort unit (default N·m).
    """
    unit = dict(zip(names or (), units or ()))
    parts = [f"{r['joint']} {r['peak']:.4g} {unit.get(r['joint'], 'N·m')} (limit "
             f"{r['limit']:.4g} {unit.get(r['joint'], 'N·m')}, beyond it for "
             f"{r['time_beyond_s']:.4g} s)" for r in report]
    joints = "1 joint" if len(report) == 1 else f"{len(report)} joints"
    return (f"{controller} commanded beyond the URDF effort limit at {joints}: "
            f"{', '.join(parts)}; the plant applied it unclipped (add --saturate to clip at the "
            f"limits; in Python, the plant's effort_limit)")


def merge_runs(reports: Sequence[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """The :func:`excess` reports of several runs as one: per joint beyond in any run, the
    largest peak and time beyond (joints in the order they first appear).
    """
    merged: dict[str, dict[str, Any]] = {}
    for report in reports:
        for r in report:
            m = merged.setdefault(r["joint"], dict(r))
            m["peak"] = max(m["peak"], r["peak"])
            m["time_beyond_s"] = max(m["time_beyond_s"], r["time_beyond_s"])
    return list(merged.values())


def warn_excess(report: list[dict[str, Any]], controller: str,
                units: Sequence[str] | None = None,
                names: Sequence[str] | None = None) -> None:
    """One :class:`EffortLimitWarning` for an :func:`excess` report (none if it is empty):
    :func:`describe_excess`.
    """
    if report:
        warnings.warn(describe_excess(report, controller, units, names), EffortLimitWarning,
                      stacklevel=user_stacklevel())


def warn_runs_excess(reports: Sequence[list[dict[str, Any]]], controller: str,
                     units: Sequence[str] | None = None, names: Sequence[str] | None = None,
                     runs_of: str = "runs") -> None:
    """One :class:`EffortLimitWarning` for the :func:`excess` reports of several runs
    (``runs_of``: what they are, e.g. ``"lockstep runs"``): each joint's worst run
    (:func:`merge_runs`) and how many runs passed a limit; a single run's line as it is.
    """
    beyond = sum(1 for r in reports if r)
    who = controller if len(reports) == 1 else (
        f"{controller} (in {beyond} of {len(reports)} {runs_of}; the worst of them per joint)")
    warn_excess(merge_runs(reports), who, units, names)


def unclipped(limit: np.ndarray, names: Sequence[str]) -> list[str]:
    """The joints a plant clipping at ``limit`` (nv,) leaves unclipped: limit 0 or ∞ (none)."""
    limit = np.asarray(limit, dtype=float)
    return [names[i] for i in map(int, np.flatnonzero(~((limit > 0) & np.isfinite(limit))))]


def warn_unclipped(limit: np.ndarray, names: Sequence[str]) -> None:
    """One :class:`EffortLimitWarning` naming the joints that saturation does not clip."""
    free = unclipped(limit, names)
    if free:
        listed = ", ".join(repr(n) for n in free)
        one = len(free) == 1
        warnings.warn(f"not clipped: joint{'' if one else 's'} {listed} {'has' if one else 'have'}"
                      f" no effort limit in the URDF (effort 0 or absent); saturation leaves "
                      f"{'its' if one else 'their'} effort unbounded", EffortLimitWarning,
                      stacklevel=user_stacklevel())
