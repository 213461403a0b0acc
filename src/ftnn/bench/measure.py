"""What ``ftnn bench`` times: interleaved medians of single calls, the bare loop, the scenarios.

Every comparison is measured in one process and interleaved (round-robin, call by call or run by
run), so that the rows share the machine's state; each figure is a median over the repeats.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

from ..model.dynamics import Dynamics
from ..references.trajectories import TrajectoryPoint
from ..scenario import Scenario, Setup

#: The bench scenario's plant and nominal model (what the issue's figures were taken on):
#: 20 % inertial perturbation (seed 0), viscous 0.1 N·m·s/rad and Coulomb 0.3 N·m friction on
#: every joint, τd = 0.5 sin(10 t) N·m; 1 kHz control, RK4 at 1 ms.
PERTURB, VISCOUS, COULOMB, DISTURBANCE = 0.2, 0.1, 0.3, (0.5, 10.0)
CONTROL_DT = 1e-3


def bench_scenario(robot: str, controller: str, duration: float, **params: object) -> Scenario:
    """The bench scenario on ``robot`` (see the constants above)."""
    amplitude, omega = DISTURBANCE
    return Scenario(robot=robot, controller=controller, controller_params=params, perturb=PERTURB,
                    seed=0, duration=duration, control_dt=CONTROL_DT, friction="explicit",
                    viscous=VISCOUS, coulomb=COULOMB,
                    disturbance={"type": "sine", "amplitude": amplitude, "omega": omega})


def bare_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` as :func:`bare_loop` runs it: the same robot, nominal model, reference,
    duration and control period; computed torque (default gains), no friction, no disturbance,
    exact sensing, no saturation, one physics step per control period.
    """
    return scenario.replace(controller="computed-torque", controller_params={}, friction="none",
                            viscous=None, coulomb=None, nominal_friction="none",
                            disturbance={"type": "none"}, sensors={}, saturate=False,
                            physics_dt=None)


def interleaved(calls: Sequence[Callable[[int], object]], n: int) -> np.ndarray:
    """Wall time [s] of ``n`` calls of each callable, round-robin: (len(calls), n).

    Call ``j`` gets the call index ``k`` (0 … n−1), so each can walk its own sequence of inputs.
    """
    out = np.empty((len(calls), n))
    clock = time.perf_counter
    for k in range(n):
        for j, call in enumerate(calls):
            t0 = clock()
            call(k)
            out[j, k] = clock() - t0
    return out


def bare_loop(setup: Setup) -> tuple[np.ndarray, float]:
    """The bare Pinocchio + NumPy computed-torque loop of ``setup``: (e(T) (nv,), wall [s]).

    What a user would write by hand: per control period the reference, ``τ = M0 (q̈d − Kp e −
    Kd ė) + C0 q̇ + G0`` (``crba``, ``nonLinearEffects``) and one classic RK4 step of ABA on the
    true model — the same physics as :func:`ftnn.simulate` with the computed-torque controller
    on a plant without friction or disturbance, with nothing logged or checked. ``setup`` must
    be a computed-torque scenario (its controller's gains are used).
    """
    s = setup.scenario
    model, ref = setup.robot.model, setup.reference
    data = model.createData()
    mass = Dynamics(setup.nominal_model).mass_matrix
    nominal, ndata = setup.nominal_model, setup.nominal_model.createData()
    gains = setup.controller.gains()
    kp, kd = np.asarray(gains["kp"]), np.asarray(gains["kd"])
    h, n = s.control_dt, int(round(s.duration / s.control_dt))
    neutral = pin.neutral(model)
    vector_space = setup.plant.joint_space.flat

    def integrate(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return q + dq if vector_space else pin.integrate(model, q, dq)

    def configuration(coords: np.ndarray) -> np.ndarray:
        return coords if vector_space else pin.integrate(model, neutral, coords)

    aba, nle = pin.aba, pin.nonLinearEffects
    q, v = setup.q0.copy(), setup.v0.copy()
    start = time.perf_counter()
    for k in range(n):
        qd, vd, ad = ref.evaluate(k * h)
        e = q - qd if vector_space else pin.difference(model, configuration(qd), q)
        tau = mass(q) @ (ad - kp * e - kd * (v - vd)) + nle(nominal, ndata, q, v)
        a1 = aba(model, data, q, v, tau).copy()
        v2 = v + 0.5 * h * a1
        a2 = aba(model, data, integrate(q, 0.5 * h * v), v2, tau).copy()
        v3 = v + 0.5 * h * a2
        a3 = aba(model, data, integrate(q, 0.5 * h * v2), v3, tau).copy()
        v4 = v + h * a3
        a4 = aba(model, data, integrate(q, h * v3), v4, tau)
        q = integrate(q, (h / 6.0) * (v + 2.0 * (v2 + v3) + v4))
        v = v + (h / 6.0) * (a1 + 2.0 * (a2 + a3) + a4)
    wall = time.perf_counter() - start
    qd = configuration(ref.evaluate(n * h)[0])
    return pin.difference(model, qd, q), wall


def step_inputs(setup: Setup, n: int, seed: int = 0,
                ) -> tuple[list[np.ndarray], list[np.ndarray], list[TrajectoryPoint]]:
    """``n`` states near the reference at 1 ms spacing: (q, v, reference) lists.

    q = q_d + 0.01 rad, v = q̇_d + 0.05 rad/s of Gaussian noise (seeded): what a controller
    sees while it tracks.
    """
    rng = np.random.default_rng(seed)
    robot, traj, nv = setup.robot, setup.reference, setup.robot.nv
    qs, vs, refs = [], [], []
    for k in range(n):
        qd, vd, ad = traj.evaluate(k * CONTROL_DT)
        refs.append(TrajectoryPoint(robot.configuration(qd), vd, ad))
        qs.append(robot.configuration(qd + 0.01 * rng.standard_normal(nv)))
        vs.append(vd + 0.05 * rng.standard_normal(nv))
    return qs, vs, refs
