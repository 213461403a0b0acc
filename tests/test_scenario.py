import numpy as np
import pytest

from ftnn.errors import ParameterError, ScenarioError
from ftnn.scenario import Scenario, build, run

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")


def test_unknown_keys_rejected():
    with pytest.raises(ScenarioError, match=r"unknown key\(s\) \['durration'\]"):
        Scenario.from_dict({"durration": 3})


def test_toml_round_trip(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('robot = "two_link_planar"\nduration = 0.2\nperturb = 0.1\n'
                    '[disturbance]\ntype = "sine"\namplitude = 0.2\nomega = 10.0\n')
    s = Scenario.from_toml(path)
    assert s.robot == "two_link_planar" and s.disturbance["omega"] == 10.0
    r = run(s)
    np.testing.assert_allclose(r.tau_disturbance[10], 0.2 * np.sin(10 * r.t[10]) * np.ones(2))
    bad = tmp_path / "bad.toml"
    bad.write_text("robot = \n")
    with pytest.raises(ScenarioError, match="invalid TOML"):
        Scenario.from_toml(bad)
    with pytest.raises(ScenarioError, match="unknown key"):
        bad.write_text('[disturbance]\ntype = "sine"\namplitud = 1\n')
        build(Scenario.from_toml(bad))


def test_nominal_urdf_and_friction_wiring():
    s = Scenario(robot="two_link_planar", nominal_urdf="two_link_planar_estimated",
                 controller="computed-torque", nominal_friction="nominal_urdf")
    setup = build(s)
    np.testing.assert_allclose(setup.plant.friction.viscous, [0.534684, 0.001])
    np.testing.assert_allclose(setup.controller.friction.viscous, [0.634384, 0.01196])
    assert setup.nominal_model.inertias[2].mass != setup.robot.model.inertias[2].mass


def test_conflicting_options():
    with pytest.raises(ParameterError, match="friction must be one of"):
        Scenario(friction="lots")


def test_friction_values_never_silently_ignored():
    with pytest.raises(ParameterError, match="only used with friction = 'explicit'"):
        Scenario(friction="urdf", coulomb=0.5)
    setup = build(Scenario(robot="two_link_planar", friction="explicit", coulomb=0.3))
    np.testing.assert_allclose(setup.plant.friction.coulomb, [0.3, 0.3])
    np.testing.assert_allclose(setup.plant.friction.viscous, [0.534684, 0.001])  # the URDF's


def test_duration_must_be_whole_periods():
    with pytest.raises(ParameterError, match="whole number"):
        run(Scenario(robot="two_link_planar", duration=0.0015, control_dt=1e-3))


def test_scenario_is_deeply_frozen_and_hashable():
    a = Scenario(controller="nnftc", controller_params={"span": [1.0, 2.0]},
                 disturbance={"type": "sine", "amplitude": [0.2, 0.1]}, coulomb=[0.1, 0.2],
                 friction="explicit")
    b = Scenario.from_dict({"controller": "nnftc", "controller_params": {"span": (1.0, 2.0)},
                            "disturbance": {"type": "sine", "amplitude": (0.2, 0.1)},
                            "coulomb": (0.1, 0.2), "friction": "explicit"})
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert a.disturbance["amplitude"] == (0.2, 0.1) and a.coulomb == (0.1, 0.2)
    with pytest.raises(TypeError):
        a.controller_params["span"] = 1  # type: ignore[index]
    with pytest.raises(TypeError):
        a.disturbance["amplitude"][0] = 1.0  # type: ignore[index]
    assert a.replace(duration=1.0) != a and hash(a.replace(duration=1.0)) != hash(a)


def test_cli_choices_come_from_the_registries():
    from ftnn.cli.main import parser as _parser
    from ftnn.plants.disturbances import DISTURBANCES
    from ftnn.scenario import FRICTIONS

    run = next(a for a in _parser()._actions if a.dest == "command").choices["run"]
    choices = {a.dest: a.choices for a in run._actions if a.choices}
    assert choices["disturbance"] == list(DISTURBANCES)
    assert choices["friction"] == [f for f in FRICTIONS if f != "explicit"]


def test_registries_build_by_name_with_per_joint_keys():
    from ftnn.errors import DimensionError, UnknownNameError
    from ftnn.plants.disturbances import SinusoidalDisturbance, make_disturbance
    from ftnn.references.trajectories import Quintic, make_reference

    d = make_disturbance("sine", 2, amplitude=0.3)
    assert isinstance(d, SinusoidalDisturbance) and d.amplitude.tolist() == [0.3, 0.3]
    with pytest.raises(DimensionError, match=r"disturbance amplitude must be a scalar or have "
                                             r"shape \(2,\), got \(3,\)"):
        make_disturbance("step", 2, amplitude=[1, 2, 3])
    with pytest.raises(UnknownNameError, match=r"unknown disturbance type 'nois'; valid: \['noise', "
                                               r"'none', 'sine', 'step'\]; did you mean 'noise'\?"):
        make_disturbance("nois", 2)
    r = make_reference("quintic", np.array([0.1, 0.2]), np.ones(2))
    assert isinstance(r, Quintic) and r.goal.tolist() == pytest.approx([0.4, 0.5])


def test_initial_velocity_zero_value_or_the_references():
    from ftnn.scenario import build

    base = Scenario(robot="two_link_planar", duration=0.01,
                    reference={"type": "sinusoid", "amplitude": 0.5, "omega": 2.0})
    np.testing.assert_array_equal(build(base).v0, [0.0, 0.0])
    np.testing.assert_allclose(build(base.replace(initial_velocity=(0.1, -0.2))).v0, [0.1, -0.2])
    setup = build(base.replace(initial_velocity="reference"))
    np.testing.assert_allclose(setup.v0, [1.0, 1.0])  # q̇d(0) = amplitude · ω
    from ftnn.scenario import simulate_setup

    np.testing.assert_allclose(simulate_setup(setup).v[0], [1.0, 1.0])
    with pytest.raises(ParameterError, match="initial_velocity must be a number, one per joint, "
                                             "or 'reference', got 'ref'"):
        base.replace(initial_velocity="ref")



def test_perturb_refines_a_nominal_urdf():
    """perturb > 0 with nominal_urdf perturbs the nominal URDF's model (not the robot's);
    perturb = 0 keeps it exactly, and its <dynamics> friction stays the nominal URDF's."""
    s = Scenario(robot="two_link_planar", nominal_urdf="two_link_planar_estimated",
                 controller="fidc", nominal_friction="nominal_urdf")
    exact = build(s).nominal_model
    moved = build(s.replace(perturb=0.3, seed=4)).nominal_model
    assert moved.inertias[2].mass != exact.inertias[2].mass
    assert abs(moved.inertias[2].mass / exact.inertias[2].mass - 1) <= 0.3
    np.testing.assert_array_equal(np.array(moved.damping), np.array(exact.damping))
    again = build(s.replace(perturb=0.3, seed=4)).nominal_model
    assert again.inertias[2].mass == moved.inertias[2].mass


def test_a_non_numeric_disturbance_or_reference_value_names_the_file_and_key(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('robot = "two_link_planar"\n[disturbance]\ntype = "sine"\nomega = "fast"\n')
    with pytest.raises(ScenarioError, match=r"s\.toml: disturbance 'sine': omega must be a finite "
                                            r"number or one per joint, got 'fast'"):
        Scenario.from_toml(path)
    path.write_text('[reference]\ntype = "sinusoid"\namplitude = [0.1, nan]\n')
    with pytest.raises(ScenarioError, match=r"reference 'sinusoid': amplitude"):
        Scenario.from_toml(path)
    ok = Scenario(reference={"type": "quintic", "start": None, "goal": np.zeros(2)})
    assert ok.reference["start"] is None
