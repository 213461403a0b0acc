"""One tuning rule for the default gains of every controller (docs/tuning.md).

Every controller is constructed with the control period ``dt`` it runs at and a closed-loop
bandwidth ``ω`` [rad/s] (``Controller(..., control_dt=..., bandwidth=...)``). Each law derives its
default gains from ``ω`` so that, with an exact nominal model, the error of every joint obeys (or,
for the finite-time laws, is linearised at a stated error scale to) the same critically damped
loop ``ë + 2ω ė + ω² e = 0``: a double pole at ``−ω``. Any gain can still be set explicitly.

1. **Bandwidth from the control period.** ``ω = BANDWIDTH_PER_RATE / dt`` (100 rad/s at 1 kHz).
   The ZOH of the sampled loop adds a phase lag ``ω dt / 2`` at the crossover (3°), and the
   sampled double pole at ``−ω`` stays stable while the plant's gain along any direction,
   ``λ(M⁻¹ M0)``, stays below ``1 / (ω dt) = 10`` (:func:`sampled_gain_margin`): the margin
   a 25 % (or 4×) error of the nominal inertia needs, and what the paper's estimated two-link arm
   uses (``λ ≈ 6–14``).
2. **Gains in acceleration units** (computed torque's Kp, Kd, which ``M0`` multiplies):
   ``Kp = ω²``, ``Kd = 2ω`` (:func:`linear_gains`).
3. **Gains in torque units** (PD + gravity's Kp, Kd; Slotine–Li's KD): the same gains times the
   nominal joint-space inertia, the *full* symmetric matrix (:func:`inertia_gain`), not
   ``diag M0``: on a coupled chain the loop would then see ``M⁻¹ diag M0``, whose largest
   eigenvalue is 9 on the UR5, 77 on the Panda, 101 on the xArm7 and 364 on a light 5-link
   pendulum chain, i.e. a velocity gain ``2ω λ`` far beyond the sampled limit (those arms
   diverge within milliseconds). The stiffness is constant, ``Kp = ω² M0(q̄)`` at the mid-range
   configuration ``q̄`` (:func:`nominal_configuration`, the centre of the default reference):
   it is a potential, and the Takegaki–Arimoto proof of PD + gravity needs it constant. The
   damping follows the configuration, ``Kd(q) = 2ω M0(q)`` and ``KD(q) = ω M0(q)``: dissipation
   only needs ``Kd(q) > 0`` (both proofs hold), and a constant one breaks the sampled limit as
   ``M(q)`` moves away from ``M(q̄)`` (xArm7: ``λmax(M(q)⁻¹ M0(q̄))`` reaches 17 along its
   default reference; PD + gravity with ``Kd = 2ω M0(q̄)`` diverges there after 0.57 s).
4. **Finite-time exponents** (FIDC's ``Kp Sig(e)^α1 + Kd Sig(ė)^α2``): ``|e|^α`` has the secant
   gain ``|e|^(α−1)``, so the gains are chosen for the linear loop at the error scale
   ``ERROR_SCALE = e0`` = 1e-3 rad and the velocity scale ``ω e0``: ``Kp = ω² e0^(1−α1)``,
   ``Kd = 2ω (ω e0)^(1−α2)`` (:func:`finite_time_gain`). Stiffer below ``e0``, softer above.
5. **Adaptation** (Slotine–Li's γ): ``γ = 50/ω²`` (:func:`adaptation_gain`). The regressor of
   the transient grows with ``Λ ė ∝ ω``, so the forward-Euler update's gain
   ``dt γ ‖Y S‖²`` grows as ``ω²``; at ω = 100 rad/s, γ = 0.05 diverges on the Bravo7 within
   11 ms and γ = 0.02 within 37 ms, γ = 0.005 runs on every arm.

FTC and NNFTC derive K1, K2 (and their robust and adaptive gains) from the same ω in their own
modules. docs/tuning.md has the measurements behind each choice.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..model.dynamics import Dynamics, joint_limits
from ..validation import positive

#: Control period assumed when none is given [s].
DEFAULT_CONTROL_DT = 1e-3

#: ω·dt of the default bandwidth: ω = 0.1/dt (100 rad/s at 1 kHz), a tenth of the sampled-loop
#: stability limit of the double pole, so the loop tolerates a plant gain λ(M⁻¹M0) up to
#: :func:`sampled_gain_margin` = 1/(ω dt) = 10 (model error) before the hold destabilises it.
BANDWIDTH_PER_RATE = 0.1

#: e0 [rad], the error scale at which the finite-time laws match the linear loop (rule 4): where
#: the comparison lives after the transient (the linear baselines' RMS errors at ω dt = 0.1 are
#: 1e-4 to 5e-3 rad); FTC/NNFTC's ``error_scale`` has the same default.
ERROR_SCALE = 1e-3


def default_bandwidth(control_dt: float) -> float:
    """Default closed-loop bandwidth ω = ``BANDWIDTH_PER_RATE / control_dt`` [rad/s]."""
    return BANDWIDTH_PER_RATE / positive("control_dt", control_dt)


def linear_gains(omega: float) -> tuple[float, float]:
    """(Kp, Kd) = (ω², 2ω) [1/s², 1/s]: the critically damped double pole at −ω."""
    omega = positive("bandwidth", omega)
    return omega**2, 2.0 * omega


def finite_time_gain(linear_gain: float, alpha: float, scale: float) -> float:
    """Gain k of ``k Sig(x)^α`` whose secant gain at ``|x| = scale`` is ``linear_gain``.

    ``k |x|^α = linear_gain · |x|`` at ``|x| = scale`` gives ``k = linear_gain · scale^(1−α)``.
    """
    return linear_gain * positive("scale", scale) ** (1.0 - alpha)


def nominal_configuration(model: pin.Model) -> np.ndarray:
    """Mid-range configuration q̄ (nq,) of ``model``: limit midpoints, neutral where unbounded.

    The same point as :meth:`ftnn.robot.Robot.home`, the centre of the default reference.
    """
    lo, hi = joint_limits(model)
    bounded = np.isfinite(lo) & np.isfinite(hi)
    mid = 0.5 * (np.where(bounded, lo, 0.0) + np.where(bounded, hi, 0.0))
    return pin.integrate(model, pin.neutral(model), mid)


def nominal_inertia(dynamics: Dynamics) -> np.ndarray:
    """``M0(q̄)`` (nv, nv): the nominal joint-space inertia at :func:`nominal_configuration`."""
    return dynamics.mass_matrix(nominal_configuration(dynamics.model))


def inertia_gain(dynamics: Dynamics, rate: float) -> np.ndarray:
    """A gain in torque units, ``rate · M0(q̄)`` (nv, nv), read-only (rule 3)."""
    gain = rate * nominal_inertia(dynamics)
    gain.setflags(write=False)
    return gain


def sampled_gain_margin(omega_dt: float) -> float:
    """Largest plant gain λ for which the double pole at −ω stays stable under a ZOH of period dt.

    The commanded acceleration reaches the joints multiplied by ``λ`` (an eigenvalue of
    ``M⁻¹ M0``, 1 for an exact model): ``ë = −λ (ω² e + 2ω ė)``, with the command held over dt.
    In units of dt the sampled loop is ``x⁺ = (A − B K) x`` with ``A = [[1, 1], [0, 1]]``,
    ``B = [½, 1]``, ``K = λ [(ω dt)², 2 ω dt]``. At ``λ = 1/(ω dt)`` it is
    ``[[1 − ω dt/2, 0], [−ω dt, −1]]``, with the eigenvalue −1: the margin is ``1/(ω dt)``
    exactly (10 at the default ω dt = 0.1; tests/test_tuning.py checks it by bisection).
    """
    return 1.0 / positive("omega_dt", omega_dt)


def gain_matrix(name: str, value: Any, nv: int) -> np.ndarray:
    """A gain in torque units as a read-only (nv, nv) matrix.

    A scalar ``k`` means ``k I``, a (nv,) vector a diagonal matrix (both > 0), and an (nv, nv)
    matrix must be symmetric positive definite (the stability proofs of PD + gravity and of
    Slotine–Li need exactly that).
    """
    from ..errors import DimensionError, ParameterError
    from ..validation import numeric, per_joint

    arr = numeric(name, value, f"a number, one per joint or a ({nv}, {nv}) matrix")
    if arr.ndim < 2:
        if arr.ndim == 1 and arr.shape != (nv,):
            raise DimensionError(f"{name} must be a scalar or have shape ({nv},) or ({nv}, {nv}), "
                                 f"got {arr.shape}")
        out = np.diag(per_joint(name, arr, nv, minimum=0.0, strict=True))
    else:
        if arr.shape != (nv, nv):
            raise DimensionError(f"{name} must be a scalar or have shape ({nv},) or ({nv}, {nv}), "
                                 f"got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{name} must be finite")
        if not np.allclose(arr, arr.T, rtol=1e-10, atol=0.0):
            raise ParameterError(f"{name} must be symmetric")
        out = 0.5 * (arr + arr.T)
        if np.linalg.eigvalsh(out).min() <= 0.0:
            raise ParameterError(f"{name} must be positive definite, smallest eigenvalue "
                                 f"{np.linalg.eigvalsh(out).min():g}")
    out.setflags(write=False)
    return out


#: γ ω² [1/(J·s²)] of Slotine–Li's default adaptation gain (rule 5): γ = 0.005 /J at ω = 100 rad/s.
ADAPTATION_PER_BANDWIDTH2 = 50.0


def adaptation_gain(omega: float) -> float:
    """Slotine–Li's default γ = ``ADAPTATION_PER_BANDWIDTH2 / ω²`` [1/J] (rule 5)."""
    return ADAPTATION_PER_BANDWIDTH2 / positive("bandwidth", omega) ** 2


# -- what a run's settings let the rule do (checked before a run, said after a divergence) ----

#: ``λ ω dt`` from which a run is said to be beyond the rule before it starts: the sampled double
#: pole has an eigenvalue at −1 there (:func:`sampled_gain_margin`), so the linear laws diverge
#: at mid-range already. The paper's estimated two-link arm at 1 kHz is at 0.78 and runs.
SAMPLED_LOAD_LIMIT = 1.0
#: ``λ ω dt`` the suggested control period or bandwidth bring a run back to (a factor 2 of room
#: for M(q) moving away from M(q̄) along the motion).
SAMPLED_LOAD_TARGET = 0.5


def plant_gain(model: pin.Model, nominal: pin.Model) -> float:
    """``λmax(M(q̄)⁻¹ M0(q̄))``: how much more acceleration a commanded one becomes on the plant.

    ``model`` is the true plant's, ``nominal`` the controller's (same joints), both at the
    mid-range configuration q̄ (:func:`nominal_configuration`); 1 for an exact model.
    """
    q = nominal_configuration(model)
    m = pin.crba(model, model.createData(), q)
    m0 = pin.crba(nominal, nominal.createData(), q)
    m, m0 = 0.5 * (m + m.T), 0.5 * (m0 + m0.T)
    return float(np.max(np.real(np.linalg.eigvals(np.linalg.solve(m, m0)))))


def sampled_loop_warning(omega: float, control_dt: float, gain: float) -> str | None:
    """A one-line warning if ``gain · ω · dt`` (``gain`` = :func:`plant_gain`) reaches
    :data:`SAMPLED_LOAD_LIMIT`, naming the control period and the bandwidth that bring it back
    to :data:`SAMPLED_LOAD_TARGET` (each alone); None when the settings are inside what the
    rule can make stable.
    """
    load = gain * omega * control_dt
    if load < SAMPLED_LOAD_LIMIT:
        return None
    dt_fix = SAMPLED_LOAD_TARGET / (gain * omega)
    omega_fix = SAMPLED_LOAD_TARGET / (gain * control_dt)
    return (f"bandwidth {omega:g} rad/s at a control period of {control_dt:g} s with a nominal "
            f"inertia that turns a commanded acceleration into up to {gain:.3g}× as much "
            f"(λmax(M⁻¹M0) at mid-range): λ ω dt = {load:.3g} ≥ 1, beyond what the tuning rule "
            f"can make stable (docs/tuning.md); use --control-dt {period_down(dt_fix):g} or "
            f"--bandwidth {round_down(omega_fix):g}")


def divergence_hint(omega: float, control_dt: float) -> str:
    """The likely cause of a divergence under the tuning rule, and what changes it."""
    margin = sampled_gain_margin(omega * control_dt)
    dt_fix = min(control_dt / 10.0, BANDWIDTH_PER_RATE / omega)
    omega_fix = min(omega / 2.0, BANDWIDTH_PER_RATE / control_dt)
    return (f"likely cause: the sampled loop at ω = {omega:g} rad/s and dt = {control_dt:g} s "
            f"stays stable only while the plant turns a commanded acceleration into less than "
            f"1/(ω dt) = {margin:.3g}× as much (a nominal inertia that far off, or gains given "
            f"stiffer than the rule's; docs/tuning.md); try --control-dt {period_down(dt_fix):g} "
            f"or --bandwidth {round_down(omega_fix):g}")


def round_down(x: float) -> float:
    """``x`` rounded down to two significant digits (a suggested setting that still holds)."""
    if not x > 0 or not np.isfinite(x):
        return x
    scale = 10.0 ** (np.floor(np.log10(x)) - 1)
    return float(np.floor(x / scale) * scale)


def period_down(x: float) -> float:
    """A control period ``x`` [s] rounded down to 1, 2 or 5 × 10^k s: a suggested period that
    still holds and divides every duration written in as many decimals (0.5 s, 5 s, 0.37 s).
    """
    if not x > 0 or not np.isfinite(x):
        return x
    scale = 10.0 ** np.floor(np.log10(x))
    step = max(m for m in (1.0, 2.0, 5.0) if m * scale <= x * (1 + 1e-12))
    return float(f"{step * scale:.1g}")


def effort_bandwidth(omega: float, feedforward: np.ndarray, inertia: np.ndarray,
                     e0: np.ndarray, de0: np.ndarray, limit: np.ndarray,
                     ) -> tuple[float, int | None]:
    """The largest bandwidth ≤ ``omega`` whose command at the start stays within ``limit``.

    The linear loop's command at t = 0 is the feedforward plus ``M0(q0)(ω² e0 + 2ω ė0)`` (the
    four linear laws exactly, the finite-time ones less: softer above e_s). Joint i can take it
    while ``a_i ω² + b_i ω ≤ h_i`` with ``a = |M0 e0|``, ``b = 2|M0 ė0|`` and the headroom
    ``h_i = limit_i − max_t |τ_ff,i|`` left by the reference's own feedforward; the bandwidth is
    the smallest positive root over the joints, capped at ``omega``.

    Args:
        omega: The rule's bandwidth [rad/s].
        feedforward: ``max_t |τ_ff(t)|`` (nv,) [N·m] along the reference on the nominal model.
        inertia: ``M0(q0)`` (nv, nv).
        e0, de0: ``q0 ⊖ q_d(0)`` and ``q̇0 − q̇_d(0)`` (nv,).
        limit: Effort limits (nv,) [N·m]; inf or 0 = none.

    Returns:
        ``(ω, joint)``: the bandwidth and the joint that set it (None: ``omega`` itself, or no
        bandwidth helps because the feedforward alone passes a limit, see
        :func:`feedforward_excess`).

    """
    limit = np.where(np.isfinite(limit) & (limit > 0), limit, np.inf)
    a, b = np.abs(inertia @ e0), 2.0 * np.abs(inertia @ de0)
    head = limit - feedforward
    best, joint = float(omega), None
    for i in np.flatnonzero(np.isfinite(limit) & (head > 0) & ((a > 0) | (b > 0))):
        if a[i] > 0:
            root = (-b[i] + np.sqrt(b[i] ** 2 + 4.0 * a[i] * head[i])) / (2.0 * a[i])
        else:
            root = head[i] / b[i]
        if root < best:
            best, joint = float(root), int(i)
    return best, joint


def feedforward_excess(feedforward: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Indices of the joints whose feedforward alone passes its effort limit (no gain helps)."""
    return np.flatnonzero(np.isfinite(limit) & (limit > 0) & (feedforward > limit))
