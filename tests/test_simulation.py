import re

import numpy as np
import pytest

from ftnn.controllers import make_controller
from ftnn.errors import ParameterError, SimulationDiverged
from ftnn.model.friction import Friction
from ftnn.model.uncertainty import perturb
from ftnn.plants import PinocchioPlant
from ftnn.plants.disturbances import BandLimitedNoise
from ftnn.references.trajectories import Sinusoid, default_reference
from ftnn.simulation import ARRAYS, simulate

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")


def panda_run(panda, seed=0, **kw):
    nominal = perturb(panda.model, 0.2, seed=seed)
    plant = PinocchioPlant(panda.model, friction=Friction.create(7, viscous=0.1, coulomb=0.3),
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
    plant = PinocchioPlant(two_link.model)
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
    plant = PinocchioPlant(two_link.model)  # no friction: nor does the controller feed any forward
    ctrl = make_controller("computed-torque", two_link.model, friction_feedforward=False)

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
        simulate(PinocchioPlant(two_link.model), Exploding(), Sinusoid(amplitude=[1.0, 1.0]), 2.0)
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
    plant, ctrl = PinocchioPlant(two_link.model), make_controller("computed-torque", two_link.model)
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
    plant = PinocchioPlant(r.model)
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
        simulate(PinocchioPlant(two_link.model), Pushing(), Sinusoid(amplitude=[1.0, 1.0]), 10.0)
    assert info.value.quantity == "v" and np.isfinite(info.value.result.v).all()


# --------------------------------------------------------------------------- the result record


def two_link_run(two_link, **kw):
    from ftnn.scenario import Scenario, run

    return run(Scenario(robot="two_link_planar", controller="nnftc", duration=0.05, **kw))


def assert_same_result(a, b):
    import dataclasses

    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, f.name
            np.testing.assert_array_equal(x, y, err_msg=f.name)
            assert not y.flags.writeable, f.name
        elif f.name == "diagnostics":
            assert list(x) == list(y)
            for k in x:
                assert x[k].dtype == y[k].dtype
                np.testing.assert_array_equal(x[k], y[k], err_msg=k)
                assert not y[k].flags.writeable
        else:
            assert type(x) is type(y) and x == y, f.name


def test_load_round_trips_save_exactly(two_link, tmp_path):
    from ftnn.simulation import SimulationResult

    r = two_link_run(two_link)
    assert r.diagnostics  # nnftc logs its internals: they must round-trip too
    assert_same_result(r, SimulationResult.load(r.save(tmp_path / "r.npz")))


def test_load_round_trips_a_diverged_run(tmp_path):
    from ftnn.scenario import Scenario, run
    from ftnn.simulation import SimulationResult

    with pytest.raises(SimulationDiverged) as info:
        run(Scenario(robot="two_link_planar", nominal_urdf="two_link_planar_estimated",
                     controller="fidc", controller_params={"kp": 1000.0, "kd": 500.0},
                     control_dt=2e-3, duration=2.0))  # the paper's gains at 2 ms diverge
    r = info.value.result
    back = SimulationResult.load(r.save(tmp_path / "d.npz"))
    assert_same_result(r, back)
    assert back.status == "diverged" and back.message == r.message


def test_load_names_what_is_wrong(tmp_path):
    from ftnn.errors import ResultFileError
    from ftnn.simulation import SimulationResult

    with pytest.raises(ResultFileError, match=r"^result file not found: .*nope\.npz$"):
        SimulationResult.load(tmp_path / "nope.npz")
    text = tmp_path / "t.npz"
    text.write_text("not an npz")
    with pytest.raises(ResultFileError, match=r"t\.npz: not a saved result \(\.npz\): "):
        SimulationResult.load(text)
    other = tmp_path / "o.npz"
    np.savez(other, t=np.zeros(3))
    with pytest.raises(ResultFileError, match=r"o\.npz: not a saved result: missing \['q', 'v', "):
        SimulationResult.load(other)


def test_repr_is_short_and_says_what_the_run_is(two_link):
    r = two_link_run(two_link)
    assert repr(r) == (
        "SimulationResult(robot='two_link_planar', controller='nnftc', status='ok', samples=51, "
        "duration=0.05 s, control_dt=0.001 s, physics_dt=0.001 s, nq=2, nv=2, diagnostics="
        f"{list(r.diagnostics)})")


def test_simulate_names_the_robot_in_the_result(two_link):
    plant = PinocchioPlant(two_link.model)
    ctrl = make_controller("pd-gravity", two_link.model)
    ref = default_reference(two_link.home(), two_link.joint_range())
    assert simulate(plant, ctrl, ref, 0.01).robot == "two_link_planar"
    assert simulate(plant, ctrl, ref, 0.01, robot_name="arm").robot == "arm"


def test_a_log_that_cannot_fit_is_refused_before_the_run(two_link, monkeypatch):
    from ftnn.errors import LogTooLargeError
    from ftnn.simulation import loop as simulation

    monkeypatch.setattr(simulation, "available_memory", lambda: 10**6)
    plant = PinocchioPlant(two_link.model)
    ctrl = make_controller("pd-gravity", two_link.model)
    ref = default_reference(two_link.home(), two_link.joint_range())
    simulate(plant, ctrl, ref, 1.0)  # 1001 samples × 25 values × 8 B = 0.2 MB: fits
    msg = ("the run's log needs 0.002 GB (10001 samples, one per control period, × 25 values × "
           "8 bytes), but 0.001 GB of memory is available: log every N-th control period "
           "(--log-every N, log_every; now 1), stream the run to its file (--save FILE.npz), "
           "shorten the duration or lengthen control_dt (now 0.001 s)")
    with pytest.raises(LogTooLargeError, match=f"^{re.escape(msg)}$"):
        simulate(plant, ctrl, ref, 10.0)
    assert isinstance(LogTooLargeError("x"), MemoryError)
    # every 10th instant: 1001 rows × (25 + 9 indices × 2) values × 8 B = 0.34 MB fits
    assert len(simulate(plant, ctrl, ref, 10.0, log_every=10).t) == 1001


def test_log_size_counts_every_array():
    from ftnn.simulation import log_size

    # t (1) + q, q_ref (nq each) + the other ten arrays (nv each), float64
    assert log_size(11, nq=3, nv=2) == 11 * (1 + 2 * 3 + 10 * 2) * 8
    # with sensors, q_measured (nq) and v_measured (nv) as well
    assert log_size(11, nq=3, nv=2, measured=True) == 11 * (1 + 3 * 3 + 11 * 2) * 8
    # every 5th instant: 3 rows, each with the 9 running indices (nv each); the sensors'
    # arrays stay at every instant (the sensor model filters them instant by instant)
    assert log_size(11, nq=3, nv=2, every=5) == 3 * (1 + 2 * 3 + 10 * 2 + 9 * 2) * 8
    assert log_size(11, nq=3, nv=2, measured=True, every=5) == (
        3 * (1 + 2 * 3 + 10 * 2 + 9 * 2) * 8 + 11 * (3 + 2) * 8)
