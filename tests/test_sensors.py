"""The measurement model between plant and controller, and the effort limits (docs/sensors.md)."""

import json
import math
import warnings

import numpy as np
import pinocchio as pin
import pytest

from ftnn.analysis import metrics
from ftnn.cli import main
from ftnn.controllers import make_controller
from ftnn.errors import (
    EffortLimitWarning,
    ParameterError,
    PositionLimitWarning,
    ScenarioError,
    SimulationDiverged,
)
from ftnn.model.friction import Friction
from ftnn.model.uncertainty import perturb
from ftnn.plants import PinocchioPlant
from ftnn.plants.effort import excess
from ftnn.plants.sensors import SensorModel
from ftnn.references.trajectories import Sinusoid, TrajectoryPoint, default_reference
from ftnn.scenario import build, run
from ftnn.scenario.record import Scenario
from ftnn.simulation import SimulationResult, simulate

DT = 1e-3


def sensed_run(robot, sensors, controller="pd-gravity", duration=0.5, ref=None, q0=None):
    ref = ref or Sinusoid(amplitude=np.full(robot.nv, 0.5), omega=2.0, offset=np.zeros(robot.nv))
    ctrl = make_controller(controller, robot.model, control_dt=DT)
    res = simulate(PinocchioPlant(robot.model), ctrl, ref, duration, control_dt=DT, sensors=sensors, q0=q0)
    return res, ctrl, ref


def test_quantised_positions_lie_within_half_a_step_and_on_the_grid(two_link):
    r = 1e-3
    res, _, _ = sensed_run(two_link, SensorModel(encoder_resolution=r))
    dev = np.abs(res.q_measured - res.q)
    assert dev.max() <= 0.5 * r + 1e-12
    assert dev.max() > 0.3 * r  # really quantised, not exact
    np.testing.assert_allclose(res.q_measured / r, np.round(res.q_measured / r), atol=1e-9)
    np.testing.assert_array_equal(res.v_measured, res.v)  # exact velocity by default


def test_difference_velocity_is_the_finite_difference_of_the_measured_positions(two_link):
    res, _, _ = sensed_run(two_link, SensorModel(encoder_resolution=1e-4, velocity="difference",
                                                 position_noise=1e-5))
    qm = res.q_measured
    np.testing.assert_allclose(res.v_measured[1:], np.diff(qm, axis=0) / DT, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(res.v_measured[0], 0.0)  # no earlier reading


def test_filtered_velocity_is_the_first_order_low_pass_of_the_difference(two_link):
    fc, sigma = 40.0, 1e-4
    noisy = {"position_noise": sigma, "seed": 2}
    diff, _, _ = sensed_run(two_link, SensorModel(velocity="difference", **noisy))
    filt, _, _ = sensed_run(two_link, SensorModel(velocity="filtered", velocity_cutoff=fc, **noisy))
    beta = 1 - math.exp(-2 * math.pi * fc * DT)
    vd = np.vstack([np.zeros(2), np.diff(filt.q_measured, axis=0) / DT])
    expected = np.zeros_like(vd)
    for k in range(1, len(vd)):
        expected[k] = expected[k - 1] + beta * (vd[k] - expected[k - 1])
    np.testing.assert_allclose(filt.v_measured, expected, atol=1e-9)
    # White position noise σ gives the difference a noise of std √2 σ/dt. Filter ∘ difference
    # has the impulse response g = h − h shifted by one (h_i = β (1 − β)^i, the low-pass), so
    # the filtered noise has std σ/dt · ‖g‖ (about 0.31 of the raw one at β = 0.22).
    late = diff.t > 0.1
    raw = np.std(diff.v_measured[late] - diff.v[late])
    smooth = np.std(filt.v_measured[late] - filt.v[late])
    assert raw == pytest.approx(math.sqrt(2) * sigma / DT, rel=0.1)
    h = beta * (1 - beta) ** np.arange(2000)
    g = np.concatenate([h, [0.0]]) - np.concatenate([[0.0], h])  # filter ∘ difference
    assert smooth == pytest.approx(sigma / DT * np.sqrt(np.sum(g**2)), rel=0.15)


@pytest.mark.parametrize("delay", [1, 3])
def test_with_delay_n_the_torque_of_sample_k_is_the_law_on_the_measurement_of_k_minus_n(
        two_link, delay):
    res, _, ref = sensed_run(two_link, SensorModel(encoder_resolution=1e-4,
                                                   velocity="difference", delay_steps=delay),
                             duration=0.1)
    law = make_controller("pd-gravity", two_link.model, control_dt=DT)  # stateless: re-evaluate
    for k in range(len(res.t)):
        j = max(k - delay, 0)
        qd, vd, ad = ref.evaluate(res.t[j])
        expected = law.compute(res.t[j], res.q_measured[j], res.v_measured[j],
                               TrajectoryPoint(qd, vd, ad))
        np.testing.assert_allclose(res.tau[k], expected, rtol=1e-12, atol=1e-12)
    # and the delay is real: the undelayed law differs at some sample
    qd, vd, ad = ref.evaluate(res.t[50])
    assert not np.allclose(res.tau[50], law.compute(res.t[50], res.q_measured[50],
                                                     res.v_measured[50], TrajectoryPoint(qd, vd, ad)))


def test_continuous_joints_measure_in_the_tangent_space(pendulum_continuous):
    r = pendulum_continuous
    res, _, _ = sensed_run(r, SensorModel(encoder_resolution=1e-3, velocity="difference"),
                           controller="computed-torque", duration=0.3,
                           ref=Sinusoid(amplitude=[2.0, 1.0], omega=1.0, offset=[3.0, 0.0]),
                           q0=r.configuration(np.array([3.1, 0.1])))  # crosses ±π
    assert res.q_measured.shape == (len(res.t), 4) and res.v_measured.shape == (len(res.t), 2)
    model = r.model
    err = np.array([pin.difference(model, q, qm) for q, qm in zip(res.q, res.q_measured)])
    assert np.abs(err).max() <= 0.5e-3 + 1e-12
    steps = np.array([pin.difference(model, a, b) for a, b in
                      zip(res.q_measured[:-1], res.q_measured[1:])])
    np.testing.assert_allclose(res.v_measured[1:], steps / DT, atol=1e-9)
    assert np.abs(res.v_measured).max() < 10  # no 2π/dt jump where the angle wraps


def test_noise_is_seeded_and_has_the_stated_spread(two_link):
    model = SensorModel(position_noise=1e-3, seed=5)
    a, _, _ = sensed_run(two_link, model)
    b, _, _ = sensed_run(two_link, model)
    np.testing.assert_array_equal(a.q_measured, b.q_measured)
    std = np.std(a.q_measured - a.q)
    assert 0.9e-3 < std < 1.1e-3  # 1002 samples × 2 joints


def test_exact_sensing_logs_the_true_state_and_saved_results_round_trip(two_link, tmp_path):
    exact, _, _ = sensed_run(two_link, None, duration=0.05)
    assert exact.q_measured is exact.q and exact.sensors == "exact sensing"
    sensed, _, _ = sensed_run(two_link, SensorModel(encoder_resolution=1e-3), duration=0.05)
    back = SimulationResult.load(sensed.save(tmp_path / "s.npz"))
    np.testing.assert_array_equal(back.q_measured, sensed.q_measured)
    assert back.sensors == "encoder 0.001 rad, exact velocity, delay 0 periods"
    # A file written before these arrays existed still loads (measurement = true state).
    with np.load(tmp_path / "s.npz") as npz:
        old = {k: npz[k] for k in npz.files
               if k not in ("q_measured", "v_measured", "effort_limit", "meta_sensors")}
    np.savez(tmp_path / "old.npz", **old)
    legacy = SimulationResult.load(tmp_path / "old.npz")
    np.testing.assert_array_equal(legacy.q_measured, legacy.q)
    assert legacy.effort_limit is None and legacy.sensors == "exact sensing"


@pytest.mark.parametrize(("sensors", "words"), [
    ({"encoder_resolution": -1e-3}, "encoder_resolution must be finite and ≥ 0, got -0.001"),
    ({"velocity": "tacho"}, "velocity must be one of ['exact', 'difference', 'filtered'], "
                            "got 'tacho'"),
    ({"delay_steps": 1.5}, "delay_steps must be a whole number of control periods ≥ 0, got 1.5"),
    ({"velocity_cutoff": 0}, "velocity_cutoff must be finite and > 0, got 0"),
    ({"delay": 1}, "sensors: unknown key(s) ['delay']"),
])
def test_bad_sensor_keys_name_the_key_and_the_value(sensors, words):
    with pytest.raises(ParameterError) as info:
        Scenario.from_dict({"sensors": sensors})
    assert isinstance(info.value, ScenarioError) and words in str(info.value)


def test_cli_flags_set_the_scenario_sensors_and_the_json_carries_them(capsys, tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text('robot = "two_link_planar"\nduration = 0.2\n'
                    '[sensors]\nposition_noise = 1e-6\nvelocity = "filtered"\n')
    assert main(["run", "--scenario", str(toml), "--encoder-resolution", "1e-5",
                 "--velocity", "difference", "--delay-steps", "2", "--json",
                 "--save", str(tmp_path / "r.npz")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["metrics"]["sensors"] == ("encoder 1e-05 rad, noise σ 1e-06 rad, difference "
                                         "velocity, delay 2 periods")
    res = SimulationResult.load(tmp_path / "r.npz")
    assert np.abs(res.q_measured - res.q).max() > 0  # the file's noise kept, the flags added


def test_excess_by_hand():
    tau = np.array([[100.0, 1.0], [-120.0, 2.0], [50.0, 30.0], [500.0, 0.0]])  # last not applied
    rep = excess(tau, np.array([87.0, 0.0]), 0.01, ["a", "b"])  # b: the URDF gives no limit
    assert rep == [{"joint": "a", "limit": 87.0, "peak": 120.0, "time_beyond_s": 0.02}]


def test_a_command_beyond_the_urdf_limit_warns_once_listing_the_joints_and_the_json_says_so(
        capsys):
    # the step study at the rule's bandwidth (the default run blends in, within the limits)
    args = ["run", "--robot", "panda", "--controller", "computed-torque", "--perturb", "0.1",
            "--duration", "0.1", "--blend", "0", "--bandwidth", "100", "--json"]
    assert main(args) == 0
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    rep = out["metrics"]["effort_excess"]
    assert rep and all(r["peak"] > r["limit"] > 0 and r["time_beyond_s"] > 0 for r in rep)
    lines = [x for x in cap.err.splitlines() if "URDF effort limit" in x]
    assert len(lines) == 1 and len(rep) > 1  # one line for the run, listing every joint
    assert f"at {len(rep)} joints: " in lines[0]
    for r in rep:
        assert (f"{r['joint']} {r['peak']:.4g} N·m (limit {r['limit']:.4g} N·m, beyond it for "
                f"{r['time_beyond_s']:.4g} s)") in lines[0]
    assert all(line in out["warnings"] for line in (x.removeprefix("ftnn: warning: ")
                                                     for x in lines))
    # The same run clipped: no warning, and the applied torque stays within the limits.
    assert main([*args, "--saturate"]) == 0
    cap = capsys.readouterr()
    assert "URDF effort limit" not in cap.err
    assert json.loads(cap.out)["metrics"]["effort_excess"]  # the command still passed them


def test_the_controller_is_told_the_limits_only_when_the_plant_clips():
    s = Scenario(robot="two_link_planar", controller="nnftc", duration=0.01)
    assert build(s).controller.effort_limit is None
    setup = build(s.replace(saturate=True))
    np.testing.assert_array_equal(setup.controller.effort_limit, setup.robot.effort_limit)
    np.testing.assert_array_equal(setup.controller.unsaturated(setup.robot.effort_limit * [0.5, 2]),
                                  [True, False])


PANDA = dict(robot="panda", controller="nnftc", perturb=0.25, seed=3, friction="urdf",
             disturbance={"type": "sine"})


@pytest.mark.slow
def test_panda_nnftc_with_encoder_difference_velocity_and_one_period_delay_tracks():
    """Issue 13: 1e-5 rad encoder, difference velocity, one-period delay, 4 s: RMS after 1 s
    below 2e-2 rad on every joint (docs/sensors.md reports the chattering beside exact sensing).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EffortLimitWarning)  # the 0.1 rad start asks for more
        res = run(Scenario(**PANDA, duration=4.0, sensors={
            "encoder_resolution": 1e-5, "velocity": "difference", "delay_steps": 1}))
    rms = metrics.rms_error(res, settle=1.0)
    assert rms.max() < 2e-2
    assert np.abs(res.q_measured - res.q).max() <= 0.5e-5 + 1e-12


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::ftnn.errors.PositionLimitWarning")  # lost, as meant
def test_anti_windup_keeps_saturated_nnftc_on_track_where_the_unprotected_law_winds_up():
    """With --saturate on the Panda (87/12 N·m), the unprotected law keeps integrating z into
    θ̂ while the torque is clipped and loses the arm; pausing the clipped joints' adaptation
    keeps it within 0.1 mrad. Asserted: at least 5× (measured 5.2e-5 against 35.8 rad).
    """
    rms = {}
    for protect in (True, False):
        s = Scenario(**PANDA, duration=2.0, saturate=True, blend=0.0, bandwidth=100.0,  # the
                     controller_params={"anti_windup": protect})  # step, clipped for 50 ms
        try:
            res = run(s)
        except SimulationDiverged as exc:  # losing the arm entirely counts as winding up
            res = exc.result
        assert np.all(np.abs(res.tau_applied) <= res.effort_limit + 1e-9)
        rms[protect] = float(np.sqrt(np.mean(res.error[res.t >= 1.0] ** 2)))
    assert rms[False] >= 5 * rms[True]
    assert rms[True] < 1e-3


def test_section_5_2_runs_with_the_stated_sensing_and_exactly_at_2_and_1_ms(tmp_path):
    from ftnn import paper

    s = paper.scenario("nnftc", experiment=True)
    assert dict(s.sensors) == paper.EXPERIMENT_SENSORS
    assert s.sensor_model().describe() == ("encoder 4.79369e-05 rad, difference velocity, "
                                           "delay 1 period")
    assert paper.scenario("nnftc").sensor_model().exact  # Section 5.1: exact, as before
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EffortLimitWarning)
        warnings.simplefilter("ignore", PositionLimitWarning)  # stated sensing at 2 ms: lost
        study = paper.sensing_study(("fidc",), duration=0.3)
    assert list(study) == [(2e-3, "stated"), (2e-3, "exact"), (1e-3, "stated"), (1e-3, "exact")]
    for (dt, label), case in study.items():
        res = case.results["fidc"]
        assert res.control_dt == dt
        assert (res.sensors == "exact sensing") == (label == "exact")
    assert study[(1e-3, "exact")].results["fidc"].status == "ok"
    assert "fidc" in study[(2e-3, "exact")].diverged  # the documented 2 ms divergence
    table = paper.sensing_markdown(study, after=0.1, settle=0.1)
    rows = [line for line in table.splitlines() if line.startswith("| ") and "ms |" in line]
    assert len(rows) == 4 and rows[0].startswith("| 2 ms | stated | fidc | diverged at t =")
    path = paper.write_sensing(table, tmp_path)
    assert path.name == "experiment_sensing.md" and path.read_text() == table


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::ftnn.errors.PositionLimitWarning")  # lost, as meant
def test_anti_windup_keeps_slotine_li_on_track_with_a_weak_motor(two_link):
    """Slotine–Li, γ = 0.5, on the two-link arm whose joint-1 motor gives 2.6 N·m (1.5× what the
    reference needs once tracking), from a 0.5 rad offset: while the start is clipped, the
    unprotected law drives π̂ away and the arm is lost; paused, π̂ stays put and the arm tracks.
    """
    limit = np.array([2.6, 1e3])
    nominal = perturb(two_link.model, 0.25, seed=3)
    ref = default_reference(two_link.home(), two_link.joint_range())
    q0 = two_link.configuration(ref.evaluate(0.0)[0] + 0.5)
    late_rms = {}
    for protect in (True, False):
        plant = PinocchioPlant(two_link.model, friction=Friction.from_model(two_link.model),
                      effort_limit=limit)
        ctrl = make_controller("slotine-li", nominal, effort_limit=limit, gamma=0.5,
                               anti_windup=protect)
        try:
            res = simulate(plant, ctrl, ref, 3.0, q0=q0)
        except SimulationDiverged as exc:
            res = exc.result
        late = res.t >= 1.0
        late_rms[protect] = (float(np.sqrt(np.mean(res.error[late] ** 2))) if late.any()
                             and res.status == "ok" else np.inf)  # lost = wound up for good
    assert late_rms[True] < 1e-2
    assert late_rms[False] >= 5 * late_rms[True]
