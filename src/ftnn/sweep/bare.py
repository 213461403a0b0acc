"""The yardstick of a sweep's wall time: a bare Pinocchio + numpy computed-torque RK4 loop.

No ftnn object in the loop: ``τ = M(q)(q̈d − Kp e − Kd ė) + nle(q, q̇)`` on the exact model
(CRBA and ``nonLinearEffects``), held over each control period and integrated by classic RK4
(:func:`ftnn.plant.rk4`, a pure function) with ``pin.aba`` at the same period, no friction, no
logging but the state. Measured in the
same process as what it is compared with, so that the ratio survives a loaded machine.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from ..plant import rk4
from ..robot import load_robot


def bare_loop(robot: str = "panda", duration: float = 2.0, dt: float = 1e-3,
              ) -> tuple[float, float]:
    """(wall, CPU) seconds per simulated second of the bare loop on ``robot`` (joints with
    nq = nv) at period ``dt`` [s], tracking ``q_d = home + 0.2 sin(πt)`` rad on every joint.
    """
    model = load_robot(robot).model
    data = model.createData()
    nv = model.nv
    home = pin.neutral(model)
    kp, kd = 1e4, 200.0
    amp, omega = 0.2, np.pi
    q, v = home.copy(), np.zeros(nv)
    steps = int(round(duration / dt))

    def forward(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return pin.aba(model, data, q, v, tau).copy()

    def integrate(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return q + dq  # the Panda's joints: nq = nv

    start, cpu = time.perf_counter(), time.process_time()
    for k in range(steps):
        t = k * dt
        s, c = np.sin(omega * t), np.cos(omega * t)
        qd, vd, ad = home + amp * s, np.full(nv, amp * omega * c), np.full(nv, -amp * omega**2 * s)
        a_cmd = ad - kp * (q - qd) - kd * (v - vd)
        tau = pin.crba(model, data, q) @ a_cmd + pin.nonLinearEffects(model, data, q, v)
        q, v = rk4(forward, integrate, q, v, tau, tau, tau, dt)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    if not np.all(np.isfinite(q)) or np.abs(q - home).max() > 1.0:  # the loop must track
        raise RuntimeError(f"the bare loop on {robot} did not track its reference: "
                           f"|q − home| = {np.abs(q - home).max():.3g} rad")
    return wall / duration, cpu / duration
