"""Joint-space waypoints: timed joint positions, joined by the C² quintic spline of :mod:`.spline`."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DimensionError, ParameterError
from .spline import PiecewiseQuintic, check_times, knot_derivatives

__all__ = ["waypoints"]


def waypoints(times: ArrayLike, positions: ArrayLike, *, holds: Any = 0.0,
              nv: int | None = None) -> PiecewiseQuintic:
    """A reference through ``positions`` (K, nv) [rad] at ``times`` (K,) [s], exactly.

    Velocity and acceleration are continuous everywhere and zero at the first and last waypoint
    (it starts and ends at rest). ``holds`` [s] (scalar or one per waypoint) makes the arm stop
    and stay at a waypoint that long: the waypoint's knot is doubled (at rest) and every later
    waypoint's time is shifted by the holds before it. ``nv``, when given, is the expected
    number of joints.
    """
    t = check_times("waypoints times", times)
    p = np.asarray(positions, dtype=float)
    if p.ndim == 1 and nv == 1:
        p = p[:, None]
    if p.ndim != 2 or p.shape[0] != t.size or (nv is not None and p.shape[1] != nv):
        want = f"({t.size}, {nv if nv is not None else 'nv'})"
        raise DimensionError(f"waypoints positions must be one list of joint values per time, "
                             f"shape {want}, got {p.shape}")
    if not np.all(np.isfinite(p)):
        k = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise ParameterError(f"waypoints positions at t = {t[k]:g} s are not finite: {p[k].tolist()}")
    hold = np.broadcast_to(np.asarray(holds, dtype=float), t.shape) if np.ndim(holds) == 0 \
        else np.asarray(holds, dtype=float)
    if hold.shape != t.shape or not np.all(np.isfinite(hold)) or np.any(hold < 0):
        raise ParameterError(f"waypoints holds must be ≥ 0 s, a number or one per waypoint "
                             f"({t.size}), got {np.asarray(holds).tolist()}")
    kt, kp, stops = [], [], []
    shift = 0.0
    for i in range(t.size):
        kt.append(t[i] + shift)
        kp.append(p[i])
        if hold[i] > 0:
            stops.append(len(kt) - 1)
            shift += hold[i]
            kt.append(t[i] + shift)
            kp.append(p[i])
            stops.append(len(kt) - 1)
    times_k, pos_k = np.array(kt), np.array(kp)
    v, a = knot_derivatives(times_k, pos_k, stops)
    return PiecewiseQuintic(times=times_k, positions=pos_k, velocities=v, accelerations=a)
