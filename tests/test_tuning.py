"""The tuning rule (docs/tuning.md): bandwidth, gains by hand for each law, the sampled limit."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ftnn.controllers import CONTROLLERS, make_controller, tuning
from ftnn.errors import DimensionError, ParameterError
from ftnn.model.dynamics import Dynamics
from ftnn.references.trajectories import TrajectoryPoint
from ftnn.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures"
BASELINES = ("computed-torque", "pd-gravity", "slotine-li", "fidc")


@pytest.fixture(scope="module")
def chain():
    return load_robot(FIXTURES / "light_chain5.urdf")


def test_default_bandwidth_is_a_tenth_of_the_rate():
    assert tuning.default_bandwidth(1e-3) == pytest.approx(100.0)
    assert tuning.default_bandwidth(1e-4) == pytest.approx(1000.0)
    assert tuning.default_bandwidth(2e-3) == pytest.approx(50.0)
    with pytest.raises(ParameterError, match="control_dt must be finite and > 0"):
        tuning.default_bandwidth(0.0)


def test_linear_and_finite_time_gains_by_hand():
    assert tuning.linear_gains(100.0) == (1e4, 200.0)
    assert tuning.linear_gains(7.0) == (49.0, 14.0)
    # k |x|^α = g |x| at |x| = s: k = g s^(1−α); 1e4 · 0.01^0.3 = 2511.886
    assert tuning.finite_time_gain(1e4, 0.7, 0.01) == pytest.approx(2511.886431509580, rel=1e-12)
    assert tuning.finite_time_gain(5.0, 0.5, 4.0) == pytest.approx(10.0)
    with pytest.raises(ParameterError, match="bandwidth must be finite and > 0"):
        tuning.linear_gains(-1.0)


def _radius(lam, omega_dt):
    kp, kd = lam * omega_dt**2, 2 * lam * omega_dt
    a = np.array([[1 - kp / 2, 1 - kd / 2], [-kp, 1 - kd]])
    return np.abs(np.linalg.eigvals(a)).max()


@pytest.mark.parametrize("omega_dt", [0.02, 0.05, 0.1, 0.3])
def test_sampled_gain_margin_is_where_the_held_loop_loses_stability(omega_dt):
    """Bisection on the spectral radius of the ZOH double integrator agrees with 1/(ω dt)."""
    lo, hi = 0.0, 10.0 / omega_dt
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _radius(mid, omega_dt) < 1 - 1e-12 else (lo, mid)
    margin = tuning.sampled_gain_margin(omega_dt)
    assert margin == pytest.approx(1 / omega_dt)
    assert lo == pytest.approx(margin, rel=1e-6)
    assert _radius(0.99 * margin, omega_dt) < 1 < _radius(1.01 * margin, omega_dt)


def test_nominal_configuration_is_the_robots_home(panda, chain):
    for robot in (panda, chain):
        np.testing.assert_allclose(tuning.nominal_configuration(robot.model),
                                   robot.configuration(robot.home()), atol=1e-15)


@pytest.mark.parametrize("dt", [1e-3, 2e-3])
def test_computed_torque_gains_by_hand(two_link, dt):
    ctrl = make_controller("computed-torque", two_link.model, control_dt=dt)
    omega = 0.1 / dt  # 100 or 50 rad/s
    np.testing.assert_allclose(ctrl.kp, [omega**2] * 2)
    np.testing.assert_allclose(ctrl.kd, [2 * omega] * 2)
    assert ctrl.gains() == {"kp": ctrl.kp, "kd": ctrl.kd}


def test_bandwidth_option_and_explicit_gains(two_link):
    ctrl = make_controller("computed-torque", two_link.model, bandwidth=30.0)
    np.testing.assert_allclose(ctrl.kp, [900.0, 900.0])
    np.testing.assert_allclose(ctrl.kd, [60.0, 60.0])
    ctrl = make_controller("computed-torque", two_link.model, bandwidth=30.0, kp=(5.0, 6.0))
    np.testing.assert_array_equal(ctrl.kp, [5.0, 6.0])
    np.testing.assert_allclose(ctrl.kd, [60.0, 60.0])
    with pytest.raises(ParameterError, match="bandwidth must be finite and > 0"):
        make_controller("pd-gravity", two_link.model, bandwidth=0.0)


def test_pd_gravity_gains_and_torque_by_hand(panda):
    """Kp = ω² M0(q̄) constant, Kd(q) = 2ω M0(q): τ = −Kp e − 2ω M0(q) ė + G0(q)."""
    ctrl = make_controller("pd-gravity", panda.model)
    dyn = Dynamics(panda.model)
    m_mid = dyn.mass_matrix(panda.configuration(panda.home()))
    np.testing.assert_allclose(ctrl.kp, 1e4 * m_mid, rtol=1e-14)
    np.testing.assert_allclose(ctrl.kd, 200.0 * m_mid, rtol=1e-14)
    assert ctrl.gains()["damping_rate"] == 200.0
    rng = np.random.default_rng(0)
    coords = panda.home() + rng.uniform(-1, 1, 7)
    e, de = rng.uniform(-0.05, 0.05, 7), rng.normal(size=7)
    q, v = panda.configuration(coords), rng.normal(size=7)
    ref = TrajectoryPoint(panda.configuration(coords - e), v - de, rng.normal(size=7))
    tau = ctrl.compute(0.0, q, v, ref)
    by_hand = -1e4 * m_mid @ e - 200.0 * dyn.mass_matrix(q) @ de + dyn.gravity(q)
    np.testing.assert_allclose(tau, by_hand, rtol=1e-9, atol=1e-9)


def test_pd_gravity_explicit_gains_are_constant(panda):
    ctrl = make_controller("pd-gravity", panda.model, kp=50.0, kd=(1, 2, 3, 4, 5, 6, 7))
    np.testing.assert_array_equal(ctrl.kp, 50.0 * np.eye(7))
    np.testing.assert_array_equal(ctrl.kd, np.diag([1.0, 2, 3, 4, 5, 6, 7]))
    assert "damping_rate" not in ctrl.gains()
    q = panda.configuration(panda.home())
    e = np.full(7, 0.01)
    v = np.full(7, 0.1)
    tau = ctrl.compute(0.0, q, v, TrajectoryPoint(panda.configuration(panda.home() - e), np.zeros(7),
                                            np.zeros(7)))
    np.testing.assert_allclose(tau, -0.5 - 0.1 * np.arange(1, 8) + ctrl.dynamics.gravity(q),
                               rtol=1e-12)


@pytest.mark.parametrize(("value", "error", "match"), [
    ((1.0, 2.0), DimensionError, r"kp must be a scalar or have shape \(7,\) or \(7, 7\)"),
    (np.ones((7, 6)), DimensionError, r"kp must be a scalar or have shape \(7,\) or \(7, 7\)"),
    (-1.0, ParameterError, r"kp must be > 0"),
    (np.diag([1.0] * 6 + [-1.0]), ParameterError, r"kp must be positive definite"),
    (np.triu(np.ones((7, 7))), ParameterError, r"kp must be symmetric"),
    (np.full((7, 7), np.nan), ParameterError, r"kp must be finite"),
])
def test_torque_gain_validation(panda, value, error, match):
    with pytest.raises(error, match=match):
        make_controller("pd-gravity", panda.model, kp=value)


def test_diag_inertia_would_overdrive_a_coupled_chain(panda, chain):
    """Why the full M0: with Kd = 2ω diag M0 the velocity loop is 2ω M⁻¹ diag M0, whose largest
    eigenvalue times dt passes the sampled limit 2 (stable only below 1/(ω dt) = 10); with the
    full M0 it is exactly 2ω dt = 0.2 at q̄."""
    for robot, expected in ((panda, 77.5), (chain, 364.4)):
        m = Dynamics(robot.model).mass_matrix(robot.configuration(robot.home()))
        lam_diag = np.linalg.eigvals(np.linalg.solve(m, np.diag(np.diag(m)))).real.max()
        assert lam_diag == pytest.approx(expected, abs=0.1)
        assert lam_diag > tuning.sampled_gain_margin(0.1)
        lam_full = np.linalg.eigvals(np.linalg.solve(m, tuning.nominal_inertia(Dynamics(
            robot.model)))).real
        np.testing.assert_allclose(lam_full, 1.0, rtol=1e-9)


def test_every_baseline_takes_the_bandwidth_and_reports_gains(panda):
    """One option sets every default; ``gains()`` says what each law ended up with."""
    for name in BASELINES:
        slow = make_controller(name, panda.model, bandwidth=10.0).gains()
        fast = make_controller(name, panda.model, bandwidth=100.0).gains()
        assert set(slow) == set(fast) and slow
        for key, value in fast.items():
            assert np.all(np.isfinite(np.asarray(value, float))), (name, key)
        changed = [k for k in fast if not np.array_equal(np.asarray(fast[k]), np.asarray(slow[k]))]
        assert changed, name
    # Per law, the gain that scales as ω² (stiffness) grows by 100 from ω = 10 to ω = 100.
    ratios = {"computed-torque": "kp", "pd-gravity": "kp", "fidc": "kp"}
    for name, key in ratios.items():
        slow = np.asarray(make_controller(name, panda.model, bandwidth=10.0).gains()[key])
        fast = np.asarray(make_controller(name, panda.model, bandwidth=100.0).gains()[key])
        expected = 100.0 if name != "fidc" else 100.0  # e0 fixed: Kp ∝ ω² for FIDC too
        np.testing.assert_allclose(fast, expected * slow, rtol=1e-12)


def test_every_registered_controller_accepts_bandwidth(two_link):
    for name in CONTROLLERS:
        ctrl = make_controller(name, two_link.model, bandwidth=42.0)
        assert ctrl.bandwidth == 42.0


def test_chain_generator_reproduces_the_fixtures(tmp_path):
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_chain_urdfs.py"), "--out",
                    str(tmp_path)], check=True, capture_output=True)
    for path in sorted(tmp_path.glob("*.urdf")):
        assert path.read_text() == (FIXTURES / path.name).read_text(), path.name
    assert {p.name for p in tmp_path.glob("*.urdf")} == {"light_chain5.urdf", "heavy_chain3.urdf"}


def test_light_chain_is_what_it_claims(chain):
    assert (chain.nv, chain.nq) == (5, 10)  # continuous joints
    m = Dynamics(chain.model).mass_matrix(pin.neutral(chain.model))
    assert m[4, 4] == pytest.approx(0.05 * 0.1**2 / 3)  # a rod about its end: m l²/3


# -- the one option: scenario key and CLI flag; the comparison says how each was tuned ------------

def test_scenario_bandwidth_reaches_the_controller_and_explicit_gains_win(tmp_path):
    from ftnn.errors import ScenarioError
    from ftnn.scenario import Scenario, build

    path = tmp_path / "s.toml"
    path.write_text('robot = "two_link_planar"\ncontroller = "computed-torque"\nbandwidth = 30.0\n'
                    "[controller_params]\nkd = 7.0\n")
    ctrl = build(Scenario.from_toml(path)).controller
    assert ctrl.bandwidth == 30.0
    np.testing.assert_allclose(ctrl.kp, [900.0, 900.0])
    np.testing.assert_allclose(ctrl.kd, [7.0, 7.0])
    default = build(Scenario(robot="two_link_planar", control_dt=2e-3)).controller
    assert default.bandwidth == pytest.approx(50.0)
    with pytest.raises(ScenarioError, match="bandwidth must be finite and > 0"):
        Scenario.from_dict({"bandwidth": 0.0})


def test_compare_prints_writes_and_jsons_the_effective_gains(tmp_path, capsys):
    import json

    from ftnn.cli import main

    out = tmp_path / "compare.md"
    argv = ["compare", "--robot", "two_link_planar", "--duration", "0.05", "--friction", "none",
            "--controllers", "computed-torque,pd-gravity,fidc", "--bandwidth", "40"]
    assert main([*argv, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| computed-torque | 40 | kp = 1600; kd = 80 |" in text
    # FIDC: Kp = 1600 · 0.001^0.3 = 201.4, Kd = 80 · (40 · 0.001)^(0.3/1.7) = 80 · 0.56665 = 45.33
    assert "| fidc | 40 | kp = 201.4; kd = 45.33; alpha1 = 0.7; alpha2 = 0.8235 |" in text
    assert "| pd-gravity | 40 | kp = M: diag [" in text and "damping_rate = 80" in text
    assert out.read_text().strip() == text.split("wrote:")[0].strip()
    assert main([*argv, "--json"]) == 0
    rows = {r["controller"]: r for r in json.loads(capsys.readouterr().out)["controllers"]}
    assert rows["computed-torque"]["gains"] == {"kp": [1600.0, 1600.0], "kd": [80.0, 80.0]}
    assert rows["computed-torque"]["bandwidth"] == 40.0
    kp = np.array(rows["pd-gravity"]["gains"]["kp"])
    assert kp.shape == (2, 2) and kp[0, 1] != 0.0  # the full nominal inertia, coupled
    assert rows["fidc"]["gains"]["kp"] == pytest.approx([1600 * 0.001**0.3] * 2)
    assert rows["fidc"]["gains"]["kd"] == pytest.approx([80 * 0.04 ** (0.3 / 1.7)] * 2)


def test_run_json_has_the_gains(capsys):
    import json

    from ftnn.cli import main

    assert main(["run", "--robot", "two_link_planar", "--controller", "computed-torque",
                 "--duration", "0.02", "--control-dt", "0.002", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["bandwidth"] == pytest.approx(50.0)
    assert out["gains"] == {"kp": [2500.0, 2500.0], "kd": [100.0, 100.0]}


def test_format_gain():
    from ftnn.analysis.tables import format_gain

    assert format_gain(2.0) == "2"
    assert format_gain(np.array([3.0, 3.0])) == "3"
    assert format_gain(np.array([1.0, 2.5])) == "[1, 2.5]"
    assert format_gain(np.array([[1.0, 0.5], [0.5, 2.0]])) == "M: diag [1, 2]"
    assert format_gain(np.arange(20.0)) == "20 values in [0, 19]"


# -- issue 30: what the settings let the rule do; defaults the actuators can deliver ----------


def _scaled(model: pin.Model, factor: float) -> pin.Model:
    """A copy of ``model`` with every link's inertia (mass, first and second moments) × factor:
    M(q) × factor exactly (M is linear in the inertial parameters)."""
    out = model.copy()
    for j in range(1, out.njoints):
        i = out.inertias[j]
        out.inertias[j] = pin.Inertia(factor * i.mass, i.lever, factor * i.inertia)
    return out


def test_plant_gain_and_the_warning_before_a_run(two_link):
    model = two_link.model
    assert tuning.plant_gain(model, model) == pytest.approx(1.0, rel=1e-12)
    assert tuning.plant_gain(model, _scaled(model, 3.0)) == pytest.approx(3.0, rel=1e-9)
    assert tuning.sampled_loop_warning(100.0, 1e-3, 9.9) is None  # λ ω dt = 0.99 < 1
    said = tuning.sampled_loop_warning(3000.0, 1e-3, 2.0)  # λ ω dt = 6
    assert said is not None and "λ ω dt = 6 ≥ 1" in said
    # the suggested period and bandwidth each bring λ ω dt to at most 0.5
    dt = float(said.split("--control-dt ")[1].split(" ")[0])
    omega = float(said.split("--bandwidth ")[1])
    assert 2.0 * 3000.0 * dt <= 0.5 and 2.0 * omega * 1e-3 <= 0.5
    assert 2.0 * omega * 1e-3 > 0.45  # the bandwidth rounded down, not far
    assert 2.0 * 3000.0 * dt > 0.5 / 2.5  # the period down to 1, 2 or 5 × 10^k s


def test_a_scenario_beyond_the_rule_warns_before_it_starts():
    from ftnn.errors import SampledLoopWarning
    from ftnn.scenario import Scenario, build

    with pytest.warns(SampledLoopWarning, match=r"bandwidth 2000 rad/s .* use --control-dt"):
        build(Scenario(robot="two_link_planar", bandwidth=2000.0, perturb=0.0, duration=0.1))


def test_a_divergence_names_the_likely_cause():
    from ftnn.errors import SimulationDiverged
    from ftnn.scenario import Scenario, run

    with pytest.raises(SimulationDiverged, match=r"likely cause: the sampled loop at ω = 100 "
                       r"rad/s and dt = 0\.001 s .* try --control-dt 0\.0001 or --bandwidth 50"):
        run(Scenario(robot="two_link_planar", controller="pd-gravity", duration=0.1,
                     controller_params={"kp": 1e30}))


def test_effort_bandwidth_by_hand():
    # one joint, M0 = 2, a 0.1 step at rest, 10 N·m of limit of which the feedforward takes 2:
    # 2·0.1 ω² = 8 → ω = √40
    inertia = np.array([[2.0]])
    omega, joint = tuning.effort_bandwidth(100.0, np.array([2.0]), inertia, np.array([0.1]),
                                           np.array([0.0]), np.array([10.0]))
    assert omega == pytest.approx(np.sqrt(40.0), rel=1e-12) and joint == 0
    # with a velocity step too: 0.2 ω² + 2·2·0.5 ω = 8
    omega, _ = tuning.effort_bandwidth(100.0, np.array([2.0]), inertia, np.array([0.1]),
                                       np.array([0.5]), np.array([10.0]))
    assert 0.2 * omega**2 + 2.0 * omega == pytest.approx(8.0, rel=1e-12)
    # no step (a blended start), no limit, or room enough: the rule's bandwidth
    for e0, limit in ((0.0, 10.0), (0.1, np.inf), (1e-6, 10.0)):
        assert tuning.effort_bandwidth(100.0, np.array([2.0]), inertia, np.array([e0]),
                                       np.array([0.0]), np.array([limit])) == (100.0, None)
    assert tuning.feedforward_excess(np.array([5.0, 11.0, 3.0]),
                                     np.array([10.0, 10.0, np.inf])).tolist() == [1]


def test_the_default_run_meets_the_effort_limits_and_the_step_lowers_the_bandwidth(panda):
    """A bare run on the Panda (the issue's 516 N·m on an 87 N·m joint) starts blended; the step
    study lowers the default bandwidth to what joint 1 can take, by the rule of effort_bandwidth,
    and says so; an explicit bandwidth is kept."""
    from ftnn.references import Blend
    from ftnn.scenario import Scenario, build
    from ftnn.scenario.defaults import feedforward_peak

    setup = build(Scenario(robot="panda", duration=1.0))
    assert isinstance(setup.reference, Blend) and setup.controller.bandwidth == 100.0
    assert setup.notes == ()
    step = build(Scenario(robot="panda", duration=1.0, blend=0.0))
    omega = step.controller.bandwidth
    assert omega < 100.0 and "lowered from the rule's 100" in step.notes[0]
    ff = feedforward_peak(step.nominal_model, step.robot, step.reference, 1.0, 1e-3)
    m0 = pin.crba(step.nominal_model, step.nominal_model.createData(), step.q0)
    qd0, vd0, _ = step.reference.evaluate(0.0)
    e0, de0 = step.robot.coordinates(step.q0) - qd0, step.v0 - vd0
    need = ff + np.abs(m0 @ e0) * omega**2 + 2 * np.abs(m0 @ de0) * omega
    limit = step.robot.effort_limit
    assert np.all(need <= limit * (1 + 1e-9)) and np.max(need / limit) > 0.98  # the largest
    kept = build(Scenario(robot="panda", duration=1.0, blend=0.0, bandwidth=100.0))
    assert kept.controller.bandwidth == 100.0 and kept.notes == ()


@pytest.mark.parametrize(("x", "expected"), [(1.4e-4, 1e-4), (3.3e-5, 2e-5), (1e-3, 1e-3),
                                             (9.99e-4, 5e-4), (6e-4, 5e-4), (2.5e-5, 2e-5)])
def test_a_suggested_control_period_is_1_2_or_5_times_a_power_of_ten(x, expected):
    got = tuning.period_down(x)
    assert got == pytest.approx(expected, rel=1e-12) and got <= x * (1 + 1e-12)
    for duration in (0.5, 5.0, 0.37):  # it divides durations written in as many decimals
        steps = duration / got
        assert abs(steps - round(steps)) < 1e-6


def test_the_sampled_loop_hints_suggest_periods_a_run_accepts():
    warned = tuning.sampled_loop_warning(3000.0, 1e-3, 2.4)
    hint = tuning.divergence_hint(3000.0, 1e-3)
    for text in (warned, hint):
        assert text is not None
        dt = float(text.split("--control-dt ")[1].split()[0])
        assert tuning.period_down(dt) == dt  # already a 1-2-5 period
        assert abs(0.5 / dt - round(0.5 / dt)) < 1e-6
