"""Lockstep runs: B runs of one sweep group advanced together, arrays with a leading batch axis.

The runs of a group share the robot (the true plant model), the reference, the time steps and
the controller's law; they differ in the nominal model (one perturbation seed each), the
disturbance amplitude and hence in the gains derived from the nominal model. Each run is built
by :func:`ftnn.scenario.build` as a single run would be; this module only reads the built
objects and steps them together:

- the plant: :func:`ftnn.plant.rk4` with Pinocchio's ``abaInParallel`` on one ``ModelPool`` of
  the true model (the same for every run), then the implicit friction of
  :class:`ftnn.plant.Plant` over the batch (the Coulomb box problem is solved vectorised where
  every joint slides, by :func:`ftnn.plant.solve_coulomb_box` per run where one sticks);
- the controller: the shared math of the laws (``commanded_acceleration`` of
  :mod:`ftnn.controllers.computed_torque` and :mod:`ftnn.controllers.fidc`, elementwise over
  (B, nv); for NNFTC the compiled law single runs use, :func:`ftnn.kernels.law.law_batch`, on
  each run's own packed gains, network and θ̂); the nominal torque ``M0 a + C0 q̇ + G0`` is one
  ``pin.rnea`` per run on its own nominal model. A ``ModelPool`` cannot batch these:
  ``rneaInParallel`` uses the pool's model of the *thread*, not of the batch item, so differing
  models in ``getModels()`` are not per run.

What it does not cover falls back to single runs (:func:`unbatchable` says why): controllers
other than computed-torque, FIDC and NNFTC, robots with nq ≠ nv (continuous joints). A batched
run agrees with the same run alone to round-off: the operations differ only in summation order
(RNEA against CRBA·a + NLE, ABA columns against ``computeMinverse``, ``hypot``), so metrics agree
to a relative 1e-9 (``tests/test_sweep.py``), not bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers import computed_torque, fidc
from ..controllers.computed_torque import ComputedTorque
from ..controllers.fidc import FIDC
from ..controllers.nnftc import NNFTC
from ..disturbances import Disturbance, NoDisturbance, SinusoidalDisturbance, StepDisturbance
from ..friction import Friction
from ..kernels import law as kernel_law
from ..plant import aba_in_parallel, check_steps, rk4, solve_coulomb_box
from ..scenario import Setup
from ..simulation import PROGRESS_EVERY, DivergenceLimits
from ..validation import strict_keywords
from .runs import Outcome

#: The controllers whose laws step over a batch axis here.
BATCHED = (ComputedTorque, FIDC, NNFTC)


def unbatchable(setups: Sequence[Setup]) -> str | None:
    """Why these runs cannot step in lockstep, or None if they can."""
    first = setups[0]
    s0 = first.scenario
    kind = type(first.controller)
    if kind not in BATCHED:
        return f"controller {s0.controller!r} has no batched law (only " \
               f"{', '.join(c.name for c in BATCHED)})"
    if first.plant.nq != first.plant.nv:
        return "the robot has joints with nq ≠ nv (continuous joints)"
    if not s0.sensor_model().exact:
        return "the runs model sensors (encoder, noise, velocity estimate or delay)"
    common = s0.replace(perturb=0.0, seed=0)
    for s in setups[1:]:
        if type(s.controller) is not kind:
            return "the runs have different controllers"
        if s.scenario.replace(perturb=0.0, seed=0, disturbance=s0.disturbance) != common:
            return "the runs differ in more than the nominal model and the disturbance"
        if type(s.plant.disturbance) is not type(first.plant.disturbance):
            return "the runs have different kinds of disturbance"
    if kind is NNFTC:
        c0 = first.controller
        assert isinstance(c0, NNFTC)
        for s in setups[1:]:
            c = s.controller
            assert isinstance(c0, NNFTC) and isinstance(c, NNFTC)
            if (c.input, c.layout, c.boundary, c.alpha) != (c0.input, c0.layout, c0.boundary,
                                                            c0.alpha):
                return "the NNFTC runs differ in their network or exponent"
            if c.network is not None and c0.network is not None and not (
                    np.array_equal(c.network.centers, c0.network.centers)
                    and np.array_equal(c.network.widths, c0.network.widths)):
                return "the NNFTC runs have different network centres"
    return None


@strict_keywords
@dataclass(frozen=True, eq=False)
class BatchTrace:
    """What the sweep's metrics read of one batched run (a :class:`ftnn.metrics.Trace`).

    ``t`` (N+1,) [s]; ``error``, ``tau``, ``tau_applied`` (N+1, nv) [rad, N·m].
    """

    t: np.ndarray
    error: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    control_dt: float

    @property
    def steps(self) -> int:
        """Control steps taken (samples − 1)."""
        return len(self.t) - 1

    @property
    def duration(self) -> float:
        """Simulated time covered [s]."""
        return float(self.t[-1] - self.t[0])


def _stack(values: Sequence[Any]) -> np.ndarray:
    return np.stack([np.asarray(x, dtype=float) for x in values])


class _Plant:
    """The true plant of every run, advanced together; state arrays (B, nv)."""

    def __init__(self, setups: Sequence[Setup], h: float) -> None:
        plant = setups[0].plant
        self.model, self.h = plant.model, h
        self.pool = pin.ModelPool(plant.model, 1)
        self.fv, self.fc = np.array(plant.friction.viscous), np.array(plant.friction.coulomb)
        self.has_coulomb = self.fc > 0
        self.coulomb = bool(self.has_coulomb.any())
        self.friction = self.coulomb or bool(np.any(self.fv > 0))
        damped = pin.Model(plant.model)  # K = M + h Fv as armature, without gravity: aba → K⁻¹ τ
        damped.armature = np.array(plant.model.armature) + h * self.fv
        damped.gravity = pin.Motion.Zero()
        self.damped = pin.ModelPool(damped, 1)
        limits = [s.plant.effort_limit for s in setups]
        self.limit = None if limits[0] is None else _stack(limits)
        self.disturbance = _disturbance([s.plant.disturbance for s in setups])
        self._units: tuple[np.ndarray, list[np.ndarray]] | None = None  # v = 0, unit torques

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        return tau if self.limit is None else np.clip(tau, -self.limit, self.limit)

    def _aba(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        return aba_in_parallel(1, self.pool, q, v, u)

    @staticmethod
    def _integrate(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return q + dq  # pin.integrate of joints with nq = nv

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
             ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`ftnn.plant.Plant.step` of every run."""
        h, d = self.h, self.disturbance
        q_new, v_new = rk4(self._aba, self._integrate, q, v, tau - d(t), tau - d(t + 0.5 * h),
                           tau - d(t + h), h)
        if not self.friction:
            return q_new, v_new
        stuck = np.zeros(v.shape, dtype=bool)
        if self.coulomb:  # the box problem needs K⁻¹ itself
            k_inv = self._k_inv(q_new)
            b = v_new - h * np.einsum("bij,bj->bi", k_inv, self.fv * v_new)
            v_plus, stuck = self._coulomb(h * k_inv, b)
        else:  # viscous only: one product K⁻¹ (Fv v*), one ABA of the damped model
            v_plus = v_new - h * self._k_inv_times(q_new, self.fv * v_new)
        dq = (q_new - q) + 0.5 * h * (v_plus - v_new)
        dq = np.where(stuck, 0.5 * h * v, dq)
        return q + dq, v_plus

    def _k_inv_times(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """(M(q) + h Fv)⁻¹ x of every run, (B, nv)."""
        return aba_in_parallel(1, self.damped, q, np.zeros(x.shape), x)

    def _k_inv(self, q: np.ndarray) -> np.ndarray:
        """(M(q) + h Fv)⁻¹ of every run, (B, nv, nv): ABA of the damped model on unit torques."""
        batch, nv = q.shape
        if self._units is None or self._units[0].shape[0] != batch:
            zero = np.zeros((batch, nv))
            self._units = (zero, [np.repeat(np.eye(nv)[i:i + 1], batch, axis=0) for i in range(nv)])
        zero, units = self._units
        out = np.empty((batch, nv, nv))
        for i, unit in enumerate(units):
            out[:, :, i] = aba_in_parallel(1, self.damped, q, zero, unit)
        return out

    def _coulomb(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """v⁺ and the stuck mask of every run; vectorised where every joint slides."""
        fc, has = self.fc, self.has_coulomb
        sign = np.sign(b)
        stuck = has & (np.abs(b) <= fc * np.diagonal(a, axis1=1, axis2=2))
        b_plus = b - np.einsum("bij,bj->bi", a, fc * sign)
        slides = ~stuck.any(axis=1) & np.all((b_plus * sign > 0) | ~has, axis=1)
        for i in np.flatnonzero(~slides):
            _, b_plus[i], stuck[i] = solve_coulomb_box(a[i], b[i], fc, has)
        return b_plus, stuck


def _disturbance(ds: Sequence[Disturbance]) -> Callable[[float], np.ndarray]:
    """τd(t) of every run, (B, nv): vectorised for none, sine and step; else run by run."""
    if all(isinstance(d, NoDisturbance) for d in ds):
        zero = np.zeros((len(ds), ds[0].nv))
        return lambda t: zero
    if all(isinstance(d, SinusoidalDisturbance) for d in ds):
        amp = _stack([d.amplitude for d in ds])  # type: ignore[attr-defined]
        omega = _stack([np.full(d.nv, d.omega) for d in ds])  # type: ignore[attr-defined]
        phase = _stack([d.phase for d in ds])  # type: ignore[attr-defined]
        return lambda t: amp * np.sin(omega * t + phase)
    if all(isinstance(d, StepDisturbance) for d in ds):
        amp = _stack([d.amplitude for d in ds])  # type: ignore[attr-defined]
        start = _stack([[d.t_start] for d in ds])  # type: ignore[attr-defined]
        return lambda t: np.where(t >= start, amp, 0.0)
    return lambda t: np.stack([d(t) for d in ds])


class _Law:
    """The controllers of every run: ``torque(t, q, v, qd, vd, ad)`` (B, nv)."""

    def __init__(self, setups: Sequence[Setup]) -> None:
        cs = [s.controller for s in setups]
        self.controllers = cs
        self.nominal = [(c.dynamics.model, c.dynamics.model.createData()) for c in cs]
        fr = [c.friction for c in cs]
        self.friction = None if fr[0] is None else Friction(
            viscous=_stack([f.viscous for f in fr]),  # type: ignore[union-attr]
            coulomb=_stack([f.coulomb for f in fr]))  # type: ignore[union-attr]

    def nominal_torque(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``M0 a + C0 q̇ + G0`` of every run's own nominal model (one RNEA each), (B, nv)."""
        rnea = pin.rnea
        return np.array([rnea(m, d, qi, vi, ai) for (m, d), qi, vi, ai in zip(self.nominal, q, v, a)])

    def torque(self, k: int, t: float, q: np.ndarray, v: np.ndarray, qd: np.ndarray,
               vd: np.ndarray, ad: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class _ComputedTorque(_Law):
    def __init__(self, setups: Sequence[Setup]) -> None:
        super().__init__(setups)
        self.kp = _stack([c.kp for c in self.controllers])  # type: ignore[attr-defined]
        self.kd = _stack([c.kd for c in self.controllers])  # type: ignore[attr-defined]

    def torque(self, k: int, t: float, q: np.ndarray, v: np.ndarray, qd: np.ndarray,
               vd: np.ndarray, ad: np.ndarray) -> np.ndarray:
        a = computed_torque.commanded_acceleration(ad, q - qd, v - vd, self.kp, self.kd)
        tau = self.nominal_torque(q, v, a)
        return tau if self.friction is None else tau + self.friction.torque(v)


class _FIDC(_ComputedTorque):
    def __init__(self, setups: Sequence[Setup]) -> None:
        super().__init__(setups)
        c0 = self.controllers[0]
        assert isinstance(c0, FIDC)
        self.alpha1, self.alpha2 = c0.alpha1, c0.alpha2
        if any((c.alpha1, c.alpha2) != (c0.alpha1, c0.alpha2)  # type: ignore[attr-defined]
               for c in self.controllers):
            self.alpha1 = _stack([[c.alpha1] for c in self.controllers])  # type: ignore
            self.alpha2 = _stack([[c.alpha2] for c in self.controllers])  # type: ignore

    def torque(self, k: int, t: float, q: np.ndarray, v: np.ndarray, qd: np.ndarray,
               vd: np.ndarray, ad: np.ndarray) -> np.ndarray:
        a = fidc.commanded_acceleration(ad, q - qd, v - vd, self.kp, self.kd, self.alpha1,
                                        self.alpha2)
        tau = self.nominal_torque(q, v, a)
        return tau if self.friction is None else tau + self.friction.torque(v)


class _NNFTC(_Law):
    """Eqs. (46)–(47) of every run: the compiled law of :class:`ftnn.controllers.nnftc.NNFTC`
    (:func:`ftnn.kernels.law.law_batch`) on each run's own packed gains, network and θ̂, with
    the torque from each run's nominal model (RNEA).
    """

    def __init__(self, setups: Sequence[Setup]) -> None:
        super().__init__(setups)
        cs: list[NNFTC] = [c for c in self.controllers if isinstance(c, NNFTC)]
        self.cs = cs
        self.work = _stack([c._work for c in cs])  # θ̂, φ, Γ z of every run (B, 2m + 1, nv)
        self.gains, self.consts = _stack([c._gains for c in cs]), _stack([c._consts for c in cs])
        self.net, self.node_factor = _stack([c._net for c in cs]), _stack([c._node_factor for c in cs])
        self.leakage = _stack([c.leakage for c in cs])
        self.freeze_after = _stack([c.freeze_after for c in cs])
        self.reference_input = cs[0].input == "reference"
        self.t_prev: float | None = None

    def torque(self, k: int, t: float, q: np.ndarray, v: np.ndarray, qd: np.ndarray,
               vd: np.ndarray, ad: np.ndarray) -> np.ndarray:
        prev, self.t_prev = self.t_prev, t
        dt = np.where(t <= self.freeze_after, 0.0 if prev is None else t - prev, 0.0)
        batch = q.shape[0]
        rqd, rvd, rad = (np.repeat(x[None], batch, axis=0) for x in (qd, vd, ad))
        xq, xv = (rqd, rvd) if self.reference_input else (q, v)
        out = kernel_law.law_batch(q, rqd, v, rvd, rad, xq, xv, self.work, self.gains,
                                   self.consts, self.net, self.node_factor, dt,
                                   1.0 - dt * self.leakage)
        tau = self.nominal_torque(q, v, np.ascontiguousarray(out[:, kernel_law.A_CMD]))
        kernel_law.windup_batch(self.work, self.gains, self.consts, out, tau)
        return tau


LAWS: dict[type, type[_Law]] = {ComputedTorque: _ComputedTorque, FIDC: _FIDC, NNFTC: _NNFTC}


def simulate_batch(setups: Sequence[Setup], limits: DivergenceLimits | None = None,
                   progress: Callable[[int, int], None] | None = None) -> list[Outcome]:
    """Simulate every run of ``setups`` (see :func:`unbatchable`) in lockstep.

    The loop is :func:`ftnn.simulation.simulate`'s (zero-order hold, the same samples, the same
    divergence checks), without the logs the sweep's metrics do not read; ``progress(steps
    done, steps in all)`` is called as :func:`~ftnn.simulation.simulate` calls it.
    """
    limits = DivergenceLimits() if limits is None else limits
    reason = unbatchable(setups)
    if reason is not None:
        raise ValueError(f"these runs cannot be batched: {reason}")
    s0 = setups[0].scenario
    control_dt = s0.control_dt
    h = s0.physics_dt or control_dt
    substeps = check_steps(control_dt, h)
    n = int(round(s0.duration / control_dt)) + 1
    reference, model = setups[0].reference, setups[0].plant.model
    neutral = pin.neutral(model)
    for s in setups:
        s.controller.plan(s.reference, s0.duration)
        s.controller.reset()
    law = LAWS[type(setups[0].controller)](setups)
    plant = _Plant(setups, h)
    q = _stack([s.q0 for s in setups])
    v = _stack([s.v0 for s in setups])
    batch, nv = v.shape
    rec = {name: np.zeros((n, batch, nv)) for name in ("error", "tau", "tau_applied")}
    alive = np.ones(batch, dtype=bool)
    faults: dict[int, tuple[float, str]] = {}  # run → (time, what), as simulate's message
    q_safe, v_safe = q.copy(), v.copy()
    names = setups[0].plant.joint_names

    def check(t: float, x: np.ndarray, bound: float, quantity: str) -> None:
        if np.abs(x).max() <= bound:  # False for NaN too: one cheap test per step, as simulate
            return
        for i in map(int, np.flatnonzero(alive & ~(np.abs(x).max(axis=1) <= bound))):
            j = int(np.flatnonzero(~(np.abs(x[i]) <= bound))[0])
            faults[i] = (t, f"{quantity} of joint {names[j]!r} is {x[i, j]:.6g}")
            alive[i] = False

    for k in range(n):
        if progress is not None and k % PROGRESS_EVERY == 0:
            progress(k, n - 1)
        t = k * control_dt
        qd_c, vd, ad = reference.evaluate(t)
        qd = pin.integrate(model, neutral, qd_c)
        tau = law.torque(k, t, q, v, qd, vd, ad)
        check(t, tau, limits.torque, "tau")
        tau_app = plant.saturate(tau)
        rec["error"][k], rec["tau"][k], rec["tau_applied"][k] = q - qd, tau, tau_app
        if k == n - 1:
            break
        for j in range(substeps):
            q, v = plant.step(t + j * h, q, v, tau_app)
        t_next = t + control_dt
        check(t_next, v, limits.velocity, "v")
        check(t_next, q - neutral, limits.position, "q")
        if not alive.all():  # a diverged run restarts from its initial state, ignored
            q, v = np.where(alive[:, None], q, q_safe), np.where(alive[:, None], v, v_safe)
    t_all = np.arange(n) * control_dt
    out = []
    for i in range(batch):
        if i in faults:
            time, what = faults[i]
            out.append(Outcome(None, time, f"simulation diverged at t = {time:.4f} s: {what}"))
            continue
        out.append(Outcome(BatchTrace(t=t_all, error=rec["error"][:, i], tau=rec["tau"][:, i],
                                      tau_applied=rec["tau_applied"][:, i],
                                      control_dt=control_dt)))
    return out
