"""The compiled control law (ftnn.kernels.law) against the NumPy formulas it replaces.

Each controller step is recomputed here from the NumPy reference pieces the controllers keep
(``finite_time_terms``, ``robust_term``, ``network_input``/``features``, Pinocchio's crba and
nonLinearEffects) and the forward-Euler update of eq. (47) written out; torque, θ̂ and every
diagnostic must agree to round-off over a sequence of steps.
"""

import numpy as np
import pinocchio as pin
import pytest

from ftnn.controllers import make_controller
from ftnn.kernels.checks import within
from ftnn.model.uncertainty import perturb
from ftnn.references.trajectories import Sinusoid, TrajectoryPoint

RTOL = 1e-11  # relative to the largest entry of each compared vector


def close(got, want, what):
    scale = max(1.0, float(np.max(np.abs(want))))
    np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * scale, err_msg=what)


def reference_step(c, q, v, ref, state, dt):
    """τ, θ̂ and the diagnostics of one NNFTC/FTC step from the NumPy reference formulas."""
    model, data = c.dynamics.model, c.dynamics.model.createData()
    M0, h0 = pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, v)
    M0 = np.triu(M0) + np.triu(M0, 1).T
    e, de, z, a0 = c.finite_time_terms(q, v, ref)
    u2 = c.robust_term(z)
    tau_f = c.friction_term(e, ref.v)
    if c.name == "ftc":
        a_cmd = a0 + u2
        return M0 @ a_cmd + h0 + tau_f, {"z": z, "tau0": M0 @ a0 + h0, "tau2": M0 @ u2,
                                         "a_cmd": a_cmd, "tau_f": tau_f}
    theta, phi_prev, gz_prev = state
    if dt > 0 and phi_prev is not None:
        theta = theta * (1.0 - dt * c.leakage) + phi_prev * (dt * gz_prev)
    phi = c.features(c.network_input(q, v, e, de, ref))
    w_hat = (phi * theta).sum(axis=0) if phi.shape[1] > 1 else phi[:, 0] @ theta
    a_cmd = a0 - w_hat + u2
    tau = M0 @ a_cmd + h0 + tau_f
    gz = c.gamma * z
    if c.params.anti_windup and c.effort_limit is not None:
        gz = gz * (np.abs(tau) < c.effort_limit)
    state[:] = [theta, phi, gz]
    return tau, {"z": z, "tau0": M0 @ a0 + h0, "tau2": M0 @ u2, "a_cmd": a_cmd, "w_hat": w_hat,
                 "tau1": -(M0 @ w_hat), "theta_norm": np.linalg.norm(theta), "tau_f": tau_f}


CASES = [
    ("panda", "nnftc", {}),
    ("panda", "nnftc", {"network": "paper", "boundary": "paper"}),
    ("panda", "nnftc", {"boundary": "none", "leakage": 2.0, "input": "error"}),
    ("panda", "nnftc", {"input": "state", "nodes": 3, "freeze_after": 0.004}),
    ("panda", "ftc", {}),
    ("two_link", "nnftc", {"network": "state-grid", "Delta": 3e-4}),
    ("two_link", "nnftc", {"effort_limit": [0.5, 0.05]}),
    ("pendulum_continuous", "nnftc", {}),
    ("pendulum_continuous", "nnftc", {"network": "state-grid"}),
]


@pytest.mark.parametrize("robot, name, params", CASES)
def test_compiled_law_equals_the_numpy_formulas(robot, name, params, request):
    robot = request.getfixturevalue(robot)
    nominal = perturb(robot.model, 0.2, seed=1)
    params = dict(params)
    limit = params.pop("effort_limit", None)
    c = make_controller(name, nominal, effort_limit=limit, **params)
    nv = robot.nv
    traj = Sinusoid(amplitude=np.full(nv, 0.4), omega=np.linspace(1.0, 3.0, nv),
                    offset=np.linspace(-0.3, 0.3, nv))
    if hasattr(c, "plan"):
        c.plan(traj, 0.02)
    c.reset()
    rng = np.random.default_rng(7)
    state = [np.zeros_like(getattr(c, "theta", np.zeros((1, nv)))), None, None]
    for k in range(12):
        t = k * 1e-3
        qd_c, vd, ad = traj.evaluate(t)
        qd = pin.integrate(robot.model, pin.neutral(robot.model), qd_c)
        q = pin.integrate(robot.model, qd, 0.02 * rng.standard_normal(nv))
        v = vd + 0.3 * rng.standard_normal(nv)
        if k == 5:
            q, v = qd.copy(), vd.copy()  # e = ė = 0: the guards of eqs. (24) and (39)
        ref = TrajectoryPoint(qd, vd, ad)
        dt = 1e-3 if (k > 0 and t <= getattr(c, "freeze_after", np.inf)) else 0.0
        want_tau, want = reference_step(c, q, v, ref, state, dt)
        got_tau = c.compute(t, q, v, ref)
        close(got_tau, want_tau, f"tau at step {k}")
        got = c.diagnostics()
        assert set(got) == set(want)
        for key in want:
            close(got[key], want[key], f"{key} at step {k}")
        if name == "nnftc":
            close(c.theta, state[0], f"theta at step {k}")
    if limit is not None:  # the anti-windup branch was taken
        assert not np.all(np.abs(got_tau) < c.effort_limit)


def test_within_is_false_for_nan_inf_and_out_of_bound():
    assert within(np.array([1.0, -2.0]), 2.0)
    assert not within(np.array([1.0, -2.5]), 2.0)
    assert not within(np.array([np.nan, 0.0]), 2.0)
    assert not within(np.array([0.0, np.inf]), 1e300)
    assert within(np.zeros(0), 0.0)


# ------------------------------------------------------------ what reaches the kernels


def test_compute_takes_lists_and_scalar_references_and_names_a_wrong_shape(two_link):
    from ftnn.errors import DimensionError

    for name in ("ftc", "nnftc"):
        c = make_controller(name, two_link.model, span=(0.5, 5.0)) if name == "nnftc" else \
            make_controller(name, two_link.model)
        qd = np.array([0.1, 0.2])
        arrays = c.compute(0.0, qd + 0.01, np.zeros(2), TrajectoryPoint(qd, np.zeros(2), np.zeros(2)))
        c.reset()
        plain = c.compute(0.0, list(qd + 0.01), [0, 0], TrajectoryPoint([0.1, 0.2], 0.0, 0))
        np.testing.assert_array_equal(arrays, plain)  # lists, ints and scalars: the same step
        with pytest.raises(DimensionError, match=r"ref.v must have shape \(2,\), got \(3,\)"):
            c.compute(0.001, qd, np.zeros(2), TrajectoryPoint(qd, np.zeros(3), np.zeros(2)))


def test_the_law_kernel_refuses_arrays_of_different_lengths(two_link):
    from ftnn.errors import DimensionError
    from ftnn.kernels import law

    c = make_controller("nnftc", two_link.model)
    x, bad = np.zeros(2), np.zeros(3)
    with pytest.raises(DimensionError, match="same number of joints"):
        law.law(x, x, x, bad, x, np.eye(2), x, x, x, c._work, c._gains, c._consts, c._net,
                c._node_factor, 0.0, 1.0, np.zeros((law.OUT_ROWS, 2)))
    with pytest.raises(DimensionError, match="same number of joints"):  # the rows too
        law.law(x, x, x, x, x, np.eye(2), x, x, x, c._work, c._gains, c._consts, c._net,
                c._node_factor, 0.0, 1.0, np.zeros((law.OUT_ROWS, 3)))


def test_plant_step_and_box_refuse_wrong_shapes(two_link):
    from ftnn.errors import DimensionError
    from ftnn.model.friction import Friction
    from ftnn.plants import PinocchioPlant
    from ftnn.plants.pinocchio import solve_coulomb_box

    plant = PinocchioPlant(two_link.model, friction=Friction.create(2, viscous=0.1, coulomb=0.2))
    q, v = np.array([0.1, 0.2]), np.zeros(2)
    with pytest.raises(DimensionError, match=r"tau must have shape \(2,\), got \(1,\)"):
        plant.step(0.0, q, v, np.zeros(1), 1e-3)
    with pytest.raises(DimensionError, match="nq = nv joints"):
        plant.step(0.0, np.zeros(3), v, np.zeros(2), 1e-3)
    q1, v1 = plant.step(0.0, q, v, [0.5, 0], 1e-3)  # a list is converted
    q2, v2 = plant.step(0.0, q, v, np.array([0.5, 0.0]), 1e-3)
    np.testing.assert_array_equal(np.r_[q1, v1], np.r_[q2, v2])
    with pytest.raises(DimensionError, match="solve_coulomb_box"):
        solve_coulomb_box(np.eye(2), np.zeros(3), np.ones(3), np.ones(3, dtype=bool))


def test_simulate_takes_a_list_torque_and_names_a_controller_with_the_wrong_shape(two_link):
    from ftnn.controllers import Controller
    from ftnn.errors import DimensionError
    from ftnn.plants import PinocchioPlant
    from ftnn.simulation import simulate

    class Hold(Controller):
        name = "hold"
        Params = type(make_controller("pd-gravity", two_link.model).params)
        size = 2

        def compute(self, t, q, v, ref):
            return [0.0] * self.size

    traj = Sinusoid(amplitude=np.full(2, 0.1))
    r = simulate(PinocchioPlant(two_link.model), Hold(two_link.model), traj, 0.01)
    assert r.status == "ok" and r.tau.shape == (11, 2) and not r.tau.any()
    Hold.size = 3
    with pytest.raises(DimensionError, match=r"the torque hold returned must have shape \(2,\)"):
        simulate(PinocchioPlant(two_link.model), Hold(two_link.model), traj, 0.01)


def test_theta_is_the_weights_the_step_uses_and_can_be_set(two_link):
    from ftnn.errors import DimensionError

    c = make_controller("nnftc", two_link.model, network="paper")
    qd = np.array([0.1, 0.2])
    ref = TrajectoryPoint(qd, np.zeros(2), np.zeros(2))
    cold = c.compute(0.0, qd + 0.01, np.zeros(2), ref)
    c.reset()
    c.theta = np.ones((c.m, 2))  # a warm start reaches the law: ŵ = Σφ per joint
    warm = c.compute(0.0, qd + 0.01, np.zeros(2), ref)
    w_hat = c.diagnostics()["w_hat"]
    np.testing.assert_allclose(w_hat, c.features(c.network_input(
        qd + 0.01, np.zeros(2), np.full(2, 0.01), np.zeros(2), ref)).sum(), rtol=1e-12)
    assert not np.allclose(cold, warm)
    with pytest.raises(DimensionError, match="theta must have shape"):
        c.theta = np.ones((2, 2))


def test_kernels_compile_uncached_where_numba_cannot_cache(monkeypatch):
    from ftnn import kernels

    def no_locator(dispatcher):
        raise RuntimeError("cannot cache function 'f': no locator available for file 'f.py'")

    monkeypatch.setattr(kernels, "enable_checked_cache", no_locator)
    monkeypatch.setattr(kernels, "_NO_CACHE", [])

    def double(x):
        return 2.0 * x

    with pytest.warns(RuntimeWarning, match="NUMBA_CACHE_DIR"):
        compiled = kernels.kernel(double)
    assert compiled(1.5) == 3.0
    assert kernels.kernel(double)(2.0) == 4.0  # later kernels: no second warning, no retry
