import numpy as np
import pytest

from ftnn.controllers import make_controller
from ftnn.disturbances import BandLimitedNoise
from ftnn.errors import ParameterError, SimulationDiverged
from ftnn.friction import Friction
from ftnn.plant import Plant
from ftnn.simulation import ARRAYS, simulate
from ftnn.trajectories import Sinusoid, default_reference
from ftnn.uncertainty import perturb


def panda_run(panda, seed=0, **kw):
    nominal = perturb(panda.model, 0.2, seed=seed)
    plant = Plant(panda.model, friction=Friction.create(7, viscous=0.1, coulomb=0.3),
                  disturbance=BandLimitedNoise(std=np.full(7, 0.5), seed=seed))
    ctrl = make_controller("computed-torque", nominal)
    ref = default_reference(panda.home(), panda.joint_range())
    q0 = panda.configuration(ref.evaluate(0.0)[0] + 0.05)
    return simulate(plant, ctrl, ref, kw.pop("duration", 1.0), q0=q0, **kw)


def test_result_shapes_and_read_only(panda):
    r = panda_run(panda, control_dt=2e-3, physics_dt=1e-3, duration=0.5)
    assert r.steps == 250 and r.t.shape == (251,)
    for name in ARRAYS[1:]:
        arr = getattr(r, name)
        assert arr.shape == (251, 7), name
        assert not arr.flags.writeable
    with pytest.raises(ValueError):
        r.q[0, 0] = 1.0
    assert r.status == "ok" and r.wall_time > 0


def test_same_seed_bit_identical(panda):
    a, b, c = panda_run(panda, 3), panda_run(panda, 3), panda_run(panda, 4)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.q, c.q)


def test_zero_order_hold_between_control_instants(two_link):
    """With a 5 ms control period over 1 ms physics steps, the plant sees a held torque: the
    result equals stepping the plant by hand with the recorded torques."""
    plant = Plant(two_link.model)
    ctrl = make_controller("computed-torque", two_link.model)
    ref = Sinusoid(amplitude=[1.0, 1.0])
    r = simulate(plant, ctrl, ref, 0.1, control_dt=5e-3, physics_dt=1e-3,
                 q0=np.array([0.2, 0.2]))
    q, v = np.array([0.2, 0.2]), np.zeros(2)
    for k in range(r.steps):
        for s in range(5):
            q, v = plant.step(r.t[k] + s * 1e-3, q, v, r.tau_applied[k], 1e-3)
        np.testing.assert_array_equal(q, r.q[k + 1])


def test_exact_model_computed_torque_error_is_the_hold_error(two_link):
    """With the exact model, computed torque leaves only the zero-order-hold error, which is
    first order in the control period: 10x shorter period, ~10x smaller steady error."""
    plant = Plant(two_link.model)
    ctrl = make_controller("computed-torque", two_link.model)

    def steady_error(dt):
        r = simulate(plant, ctrl, Sinusoid(amplitude=[1.0, 1.0]), 2.0, control_dt=dt,
                     q0=np.array([0.2, 0.2]))
        return np.abs(r.error[r.t > 1.5]).max()

    coarse, fine = steady_error(1e-3), steady_error(1e-4)
    assert coarse < 5e-3
    assert 7 < coarse / fine < 13


def test_divergence_stops_with_time_joint_and_partial_result(two_link, tmp_path):
    class Exploding:
        name = "exploding"

        def reset(self):
            pass

        def compute(self, t, q, v, ref):
            return np.array([0.0, np.nan if t >= 0.25 else 0.1])

        def diagnostics(self):
            return {}

    with pytest.raises(SimulationDiverged) as info:
        simulate(Plant(two_link.model), Exploding(), Sinusoid(amplitude=[1.0, 1.0]), 2.0)
    exc = info.value
    assert exc.joint == "joint2" and exc.quantity == "tau" and exc.time == pytest.approx(0.25)
    assert "joint 'joint2'" in str(exc) and f"t = {exc.time:.4f} s" in str(exc)
    part = exc.result
    assert part.status == "diverged" and part.steps > 0
    assert np.all(np.isfinite(part.q)) and np.all(np.isfinite(part.tau))
    assert part.t[-1] <= exc.time
    saved = np.load(part.save(tmp_path / "partial.npz"))
    assert saved["q"].shape == part.q.shape


def test_bad_time_steps(two_link):
    plant, ctrl = Plant(two_link.model), make_controller("computed-torque", two_link.model)
    ref = Sinusoid(amplitude=[1.0, 1.0])
    with pytest.raises(ParameterError, match="integer multiple"):
        simulate(plant, ctrl, ref, 1.0, control_dt=1e-3, physics_dt=3e-4)
    with pytest.raises(ParameterError, match="duration must be finite and > 0"):
        simulate(plant, ctrl, ref, -1.0)


def test_save_writes_every_array_atomically(panda, tmp_path):
    r = panda_run(panda, duration=0.05)
    path = r.save(tmp_path / "run.npz")
    data = np.load(path)
    for name in ARRAYS:
        np.testing.assert_array_equal(data[name], getattr(r, name))
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]  # no temporary left behind


def test_continuous_joint_robot_tracks(pendulum_continuous):
    r = pendulum_continuous
    plant = Plant(r.model)
    ctrl = make_controller("computed-torque", r.model)
    ref = Sinusoid(amplitude=[2.0, 1.0], omega=1.0, offset=[3.0, 0.0])  # crosses ±π
    res = simulate(plant, ctrl, ref, 3.0, q0=r.configuration(np.array([2.9, 0.1])))
    assert np.abs(res.error[res.t > 1.0]).max() < 5e-3  # no jump where q_ref crosses ±π
    assert res.q.shape[1] == 4


def test_state_blow_up_names_the_joint(two_link):
    class Pushing:
        name = "pushing"

        def reset(self):
            pass

        def compute(self, t, q, v, ref):
            return np.array([0.0, 5e3])  # an unbounded push on joint 2 only

        def diagnostics(self):
            return {}

    with pytest.raises(SimulationDiverged, match="v of joint") as info:
        simulate(Plant(two_link.model), Pushing(), Sinusoid(amplitude=[1.0, 1.0]), 10.0)
    assert info.value.quantity == "v" and np.isfinite(info.value.result.v).all()
