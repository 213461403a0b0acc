"""The default demonstration reference, made one the robot's actuators can perform.

:func:`ftnn.references.trajectories.default_reference` is a sinusoid about the mid-range
configuration that respects the joint ranges and velocity limits. Where the URDF gives effort
limits, :func:`performable_sinusoid` also checks the torque that sinusoid needs on the robot's
own model with the plant's friction, ``τ_ff = M q̈d + C q̇d + G + f(q̇d)`` over one period,
against :data:`EFFORT_SHARE` of each limit (the rest is left to the model error and the
feedback). If it passes, the amplitude is reduced (down to a tenth), then the centre moved
towards the configuration where the robot's own weight loads the actuators least
(:func:`light_configuration`: an arm held out at mid-range may not carry its weight, a humanoid
held fixed at the pelvis leans on its waist) as long as the inertia there stays within a factor
:data:`INERTIA_FACTOR` of the mid-range one (where the gains in torque units are made). The
first sinusoid that fits is taken, and its ``note`` says what was changed; when none fits, the
one needing the least is taken and the note says so.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from ..model.friction import Friction
    from ..robot import Robot

#: The share of each URDF effort limit the default reference's own feedforward may use.
EFFORT_SHARE = 0.6
#: Amplitude factors tried, largest first, and fractions of the way from the mid-range centre
#: to :func:`light_configuration`.
AMPLITUDE_FACTORS = (1.0, 0.5, 0.25, 0.1)
CENTRE_STEPS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Instants per period at which the feedforward is evaluated.
SAMPLES = 64


def feedforward_ratio(robot: Robot, amplitude: np.ndarray, omega: float, centre: np.ndarray,
                      friction: Friction | None = None) -> np.ndarray:
    """``max_t |τ_ff,i| / limit_i`` (nv,) over one period of ``centre + amplitude sin(ω t)`` on
    the robot's model, with ``friction``'s torque (the plant's; None: none), 0 where the URDF
    gives no limit.
    """
    model, data = robot.model, robot.model.createData()
    omega = float(omega) or 1.0
    t = np.linspace(0.0, 2 * np.pi / omega, SAMPLES, endpoint=False)[:, None]
    s, c = np.sin(omega * t), np.cos(omega * t)
    q, v, a = centre + amplitude * s, amplitude * omega * c, -amplitude * omega**2 * s
    limit = np.array(robot.effort_limit, dtype=float)
    has = np.isfinite(limit) & (limit > 0)
    peak = np.zeros(robot.nv)
    for qi, vi, ai in zip(q, v, a):
        tau = pin.rnea(model, data, robot.configuration(qi), vi, ai)
        if friction is not None:
            tau = tau + friction.torque(vi)
        np.maximum(peak, np.abs(tau), out=peak)
    return np.where(has, peak / np.where(has, limit, 1.0), 0.0)


def light_configuration(robot: Robot, iterations: int = 40) -> np.ndarray:
    """Joint coordinates (nv,) near mid-range where gravity loads the actuators least: damped
    Gauss–Newton on ``Σ_i (G_i(q)/limit_i)²`` from the mid-range configuration, each step at
    most 0.2 rad, kept inside the joint ranges with a tenth of each range to spare.
    """
    model, data = robot.model, robot.model.createData()
    lo, hi = robot.joint_limits()
    width = hi - lo
    margin = np.where(np.isfinite(width), 0.1 * width, 0.0)
    lo, hi = lo + margin, hi - margin
    limit = np.array(robot.effort_limit, dtype=float)
    scale = np.where(np.isfinite(limit) & (limit > 0), 1.0 / np.where(limit > 0, limit, 1.0), 0.0)
    x = robot.home()
    for _ in range(iterations):
        q = robot.configuration(x)
        r = scale * pin.computeGeneralizedGravity(model, data, q)
        jac = scale[:, None] * pin.computeGeneralizedGravityDerivatives(model, data, q)
        step = np.linalg.solve(jac.T @ jac + 1e-3 * np.eye(robot.nv), -jac.T @ r)
        norm = float(np.max(np.abs(step)))
        if norm > 0.2:
            step *= 0.2 / norm
        x = np.clip(x + step, lo, hi)
        if norm < 1e-6:
            break
    return x


#: How far the inertia at a moved centre may differ from the mid-range one, in any direction:
#: the torque-unit gains are made at mid-range (ftnn.controllers.tuning.nominal_configuration).
INERTIA_FACTOR = 4.0


def inertia_close(robot: Robot, home: np.ndarray, centre: np.ndarray) -> bool:
    """Whether every eigenvalue of ``M(centre)⁻¹ M(home)`` lies within
    ``[1/INERTIA_FACTOR, INERTIA_FACTOR]``.
    """
    model, data = robot.model, robot.model.createData()
    m0 = pin.crba(model, data, robot.configuration(home)).copy()
    m1 = pin.crba(model, data, robot.configuration(centre)).copy()
    m0, m1 = 0.5 * (m0 + m0.T), 0.5 * (m1 + m1.T)
    lam = np.real(np.linalg.eigvals(np.linalg.solve(m1, m0)))
    return bool(lam.min() >= 1.0 / INERTIA_FACTOR and lam.max() <= INERTIA_FACTOR)


def performable_sinusoid(robot: Robot, amplitude: np.ndarray, omega: float,
                         friction: Friction | None = None,
                         ) -> tuple[np.ndarray, np.ndarray, str]:
    """``(amplitude, centre, note)`` of the default sinusoid (``amplitude`` (nv,) [rad or m]
    about the mid-range configuration at ``omega`` [rad/s]), changed where its feedforward with
    the plant's ``friction`` passes :data:`EFFORT_SHARE` of an effort limit (module docstring);
    ``note`` is ``""`` when unchanged.
    """
    lo, hi = robot.joint_limits()
    home = robot.home()
    limit = np.array(robot.effort_limit, dtype=float)
    if not np.any(np.isfinite(limit) & (limit > 0)):
        return amplitude, home, ""
    light: np.ndarray | None = None
    best: tuple[float, np.ndarray, np.ndarray, float, float] | None = None
    for step in CENTRE_STEPS:
        if step > 0 and light is None:
            light = light_configuration(robot)
        centre = home if light is None else home + step * (light - home)
        if step > 0 and not inertia_close(robot, home, centre):
            break  # further on, the gains made at mid-range no longer hold
        room = np.minimum(centre - lo, hi - centre)  # the sinusoid stays inside the range
        for factor in AMPLITUDE_FACTORS:
            amp = np.minimum(factor * amplitude, np.where(np.isfinite(room), 0.8 * room, np.inf))
            worst = float(np.max(feedforward_ratio(robot, amp, omega, centre, friction)))
            if best is None or worst < best[0]:
                best = (worst, amp, centre, factor, step)
            if worst <= EFFORT_SHARE:
                return amp, centre, _note(factor, step, worst, fits=True)
    assert best is not None
    worst, amp, centre, factor, step = best
    return amp, centre, _note(factor, step, worst, fits=False)


def _note(factor: float, step: float, worst: float, fits: bool) -> str:
    """What was changed, for the run's header ("" for the rule's sinusoid as it is)."""
    changes = []
    if factor < 1.0:
        changes.append(f"amplitude × {factor:g}")
    if step > 0.0:
        changes.append(f"centre {step:.0%} of the way from mid-range to where gravity loads the "
                       "actuators least")
    if fits and not changes:
        return ""
    if fits:
        return (f"reference: the default sinusoid with {' and '.join(changes)}, so that its own "
                f"torque stays within {EFFORT_SHARE:.0%} of the URDF effort limits (its peak: "
                f"{worst:.0%}; docs/tuning.md)")
    least = " and ".join(changes) or "the rule's"
    return (f"reference: no default sinusoid keeps its own torque within {EFFORT_SHARE:.0%} of "
            f"the URDF effort limits; the one needing the least ({least}) needs {worst:.3g}× a "
            "limit (a smaller reference of your own, or --saturate to clip)")
