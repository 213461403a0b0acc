import json
import re
from pathlib import Path

import numpy as np
import pytest

from ftnn.cli import main
from ftnn.simulation import ARRAYS


def test_run_json_on_panda(capsys, tmp_path):
    out_file = tmp_path / "r.npz"
    code = main(["run", "--robot", "panda", "--controller", "computed-torque", "--duration", "0.3",
                 "--perturb", "0.2", "--json", "--save", str(out_file)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "panda" and out["controller"] == "computed-torque"
    assert out["joints"] == [f"panda_joint{i}" for i in range(1, 8)]
    assert out["steps"] == 300 and out["sim_wall_s"] > 0
    for key in ("iae", "itae", "isv", "rms_error", "max_error"):
        assert len(out["metrics"][key]) == 7 and all(np.isfinite(out["metrics"][key]))
    data = np.load(out_file)
    assert set(ARRAYS) <= set(data.files)


def test_run_table_and_params(capsys):
    assert main(["run", "--robot", "two_link_planar", "--duration", "0.2", "--controller",
                 "computed-torque", "--param", "kp=50", "--coulomb", "0.1", "--disturbance",
                 "sine"]) == 0
    out = capsys.readouterr().out
    assert "joint1" in out and "IAE" in out


def test_robots_and_controllers_listing(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "two_link_planar" in out and "panda" in out
    assert main(["controllers"]) == 0
    assert "computed-torque" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, words",
    [
        (["run", "--controller", "nope"], "unknown controller 'nope'; valid:"),
        (["run", "--robot", "nope_robot"], "unknown robot 'nope_robot'"),
        (["run", "--control-dt", "0.0025", "--physics-dt", "0.001"], "integer multiple"),
        (["run", "--duration", "-1"], "duration must be finite and > 0"),
        (["run", "--param", "bogus=1"], "unknown parameter(s) ['bogus']"),
    ],
)
def test_errors_are_one_line_and_exit_2(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ftnn: error: ") and words in err and "Traceback" not in err


def test_run_reports_eq23_bound_next_to_measured_settling(capsys):
    # the step study (--blend 0): eq. (23) bounds the settling from the initial error
    assert main(["run", "--robot", "two_link_planar", "--controller", "ftc", "--friction", "none",
                 "--duration", "1", "--blend", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ft = out["finite_time"]
    assert ft["bound_s"] > 0 and len(ft["settling_e_s"]) == 2
    assert all(t < ft["bound_s"] for t in ft["settling_e_s"])  # exact model: the theorem applies


def test_compare_table_all_controllers(capsys):
    assert main(["compare", "--robot", "two_link_planar", "--duration", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    names = [r["controller"] for r in out["controllers"]]
    assert names == ["nnftc", "ftc", "fidc", "computed-torque", "pd-gravity", "slotine-li"]
    assert all(r["status"] == "ok" for r in out["controllers"])


# --------------------------------------------------------------------------- scenario files and flags

#: Two scenario files that, together, set every Scenario key to a value other than its default
#: (perturb and nominal_urdf exclude each other).
SCENARIO_FILES = (
    'robot = "two_link_planar"\nlock_grippers = false\ncontroller = "nnftc"\nduration = 0.5\n'
    'repair_inertia = true\n'
    'control_dt = 0.002\nphysics_dt = 0.001\nperturb = 0.1\nseed = 3\nfriction = "explicit"\n'
    'viscous = 0.2\ncoulomb = [0.1, 0.2]\nnominal_friction = "true"\ninitial_offset = 0.05\nblend = 0.2\n'
    'saturate = true\ninitial_velocity = [0.1, -0.1]\nbandwidth = 40.0\n'
    'beyond_limits = true\nposition_limits = "stop"\nlog_every = 5\n[controller_params]\n'
    'k3 = 2.0\n'
    '[disturbance]\ntype = "sine"\namplitude = 0.3\nomega = 5.0\n'
    '[reference]\ntype = "quintic"\nduration = 0.4\n',
    'robot = "two_link_planar"\nnominal_urdf = "two_link_planar_estimated"\n'
    'nominal_friction = "nominal_urdf"\ninitial_velocity = "reference"\nlock = ["joint2"]\n'
    'strict_urdf = true\nplant = "mujoco"\ncontroller = "fidc"\ninertia_from_geometry = 500.0\n'
    'package_dirs = ["/opt/ros_packages"]\nxacro_args = {use_gripper = "false"}\n'
    '[sensors]\nencoder_resolution = 1e-4\nvelocity = "filtered"\ndelay_steps = 1\n',
)


def cli_scenario(argv, controller=None, controllers=()):
    from ftnn.cli.main import parser
    from ftnn.cli.parsing import scenario

    return scenario(parser().parse_args(argv), controller, controllers)


def test_scenario_keys_win_over_the_flags_defaults(tmp_path):
    import dataclasses

    from ftnn.scenario import Scenario

    default, changed = Scenario(), set()
    for i, text in enumerate(SCENARIO_FILES):
        path = tmp_path / f"s{i}.toml"
        path.write_text(text)
        expected = Scenario.from_toml(path)
        for command in ("run", "compare"):
            assert cli_scenario([command, "--scenario", str(path)]) == expected, command
        changed |= {f.name for f in dataclasses.fields(Scenario)
                    if getattr(expected, f.name) != getattr(default, f.name)}
    missing = sorted({f.name for f in dataclasses.fields(Scenario)} - changed)
    assert not missing, f"SCENARIO_FILES must set these keys to a non-default value: {missing}"


def test_only_flags_given_override_the_file(tmp_path):
    from ftnn.scenario import Scenario

    path = tmp_path / "s.toml"
    path.write_text(SCENARIO_FILES[0])
    base = Scenario.from_toml(path)
    s = ["run", "--scenario", str(path)]
    assert cli_scenario([*s, "--duration", "0.3"]) == base.replace(duration=0.3)
    # one friction part given: the file's other part stays
    assert cli_scenario([*s, "--viscous", "0.7"]) == base.replace(viscous=0.7)
    # the amplitude applies to the file's disturbance; its other keys stay
    assert cli_scenario([*s, "--disturbance-amplitude", "0.9"]).disturbance == {
        "type": "sine", "amplitude": 0.9, "omega": 5.0}
    assert cli_scenario([*s, "--param", "k3=4"]).controller_params == {"k3": 4}
    # the file's controller_params are its controller's: another controller starts from none
    other = cli_scenario([*s, "--controller", "pd-gravity"])
    assert other.controller == "pd-gravity" and other.controller_params == {}


def test_compare_param_scoped_to_one_controller():
    names = ["nnftc", "ftc"]
    argv = ["compare", "--param", "nnftc.leakage=0.01", "--param", "k3=2"]
    assert cli_scenario(argv, "nnftc", names).controller_params == {"leakage": 0.01, "k3": 2}
    assert cli_scenario(argv, "ftc", names).controller_params == {"k3": 2}


def test_compare_with_scoped_param_runs_and_unscoped_fails_on_ftc(capsys):
    base = ["compare", "--robot", "two_link_planar", "--duration", "0.05",
            "--controllers", "nnftc,ftc"]
    assert main([*base, "--param", "nnftc.leakage=0.01", "--json"]) == 0
    assert [r["status"] for r in json.loads(capsys.readouterr().out)["controllers"]] == ["ok"] * 2
    assert main([*base, "--param", "leakage=0.01"]) == 2
    assert "unknown parameter(s) ['leakage'] for controller 'ftc'" in capsys.readouterr().err


def test_compare_checks_controller_names(capsys):
    assert main(["compare", "--controllers", "nnftc,fidcc"]) == 2
    assert "unknown controller 'fidcc'" in capsys.readouterr().err


def test_tables_have_units(capsys):
    assert main(["run", "--robot", "two_link_planar", "--duration", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "[rad·s]" in out and "[rad·s²]" in out and "[N²m²s]" in out
    assert main(["compare", "--robot", "two_link_planar", "--duration", "0.05",
                 "--controllers", "pd-gravity"]) == 0
    out = capsys.readouterr().out
    assert "| IAE [rad·s] | ITAE [rad·s²] | ISV [N²m²s] | RMS e after 0.025 s [rad] |" in out  # half the run


def test_help_is_for_users(capsys):
    from ftnn.controllers import CONTROLLERS

    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "Control any URDF manipulator" in out and "examples:" in out
    assert "in-process" not in out and "thin layer" not in out
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = " ".join(capsys.readouterr().out.split()).replace("- ", "-")  # undo hyphen wraps
    assert "--controller NAME one of " + ", ".join(sorted(CONTROLLERS)) in out
    assert "(default: the scenario's, else nnftc)" in out


# ------------------------------------------------------------------ URDF loading from the CLI

FIXTURES = Path(__file__).parent / "fixtures"
REPAIRED = ["all_repairs", "massless_flange", "massless_root", "mimic_gripper", "missing_meshes",
            "negative_moment", "triangle_breach"]


@pytest.mark.slow
@pytest.mark.parametrize("name", REPAIRED)
def test_default_nnftc_runs_on_every_loadable_fixture(name, capsys):
    path = FIXTURES / f"{name}.urdf"
    assert main(["run", "--robot", str(path), "--controller", "nnftc", "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["status"] == "ok" and out["steps"] == 5000
    assert all(np.isfinite(out["metrics"]["max_error"]))
    assert max(out["metrics"]["max_error"]) < 0.2  # tracks, does not merely survive
    warned = [line.removeprefix("ftnn: warning: ") for line in captured.err.splitlines()
              if line.startswith("ftnn: warning: ")]
    assert warned == out["warnings"]
    repairs = [w for w in warned if "URDF effort limit" not in w]  # effort: one line per run
    assert repairs == out["load_report"]["warnings"]
    assert len(repairs) == {"all_repairs": 4, "mimic_gripper": 0, "missing_meshes": 0}.get(name, 1)
    assert len(warned) - len(repairs) == (1 if out["metrics"]["effort_excess"] else 0)


def test_repair_warnings_once_on_stderr_and_in_compare_json(capsys):
    path = FIXTURES / "massless_flange.urdf"
    assert main(["compare", "--robot", str(path), "--controllers", "pd-gravity,computed-torque",
                 "--duration", "0.05", "--json"]) == 0
    captured = capsys.readouterr()
    lines = [x for x in captured.err.splitlines() if "URDF effort limit" not in x]
    assert len(lines) == 1 and lines[0].startswith(f"ftnn: warning: {path}: link 'flange': mass 0")
    assert json.loads(captured.out)["warnings"][0] == lines[0].removeprefix("ftnn: warning: ")


def test_strict_urdf_flag_and_scenario_key(tmp_path, capsys):
    path = FIXTURES / "triangle_breach.urdf"
    assert main(["run", "--robot", str(path), "--strict-urdf", "--duration", "0.01"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"ftnn: error: {path}: link 'link2': rotational inertia violates the "
                          "triangle inequality")
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'robot = "{path}"\nstrict_urdf = true\nduration = 0.01\n')
    assert main(["run", "--scenario", str(scenario)]) == 2
    assert "strict loading refuses it" in capsys.readouterr().err


def test_lock_flag_repeatable_and_scenario_key(tmp_path, capsys):
    path = FIXTURES / "mimic_gripper.urdf"
    assert main(["run", "--robot", str(path), "--lock", "joint3", "--lock", "joint2",
                 "--duration", "0.01", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["joints"] == ["joint1"]
    assert {"joint2", "joint3", "drive_joint"} <= set(out["locked_joints"])
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'robot = "{path}"\nlock = ["joint3"]\nduration = 0.01\n')
    assert main(["run", "--scenario", str(scenario), "--lock", "joint2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["joints"] == ["joint1"]
    # keeping the gripper needs its driver locked, and the error says how
    assert main(["run", "--robot", str(path), "--keep-grippers", "--duration", "0.01"]) == 2
    assert "--lock drive_joint" in capsys.readouterr().err
    assert main(["run", "--robot", str(path), "--lock", "nope", "--duration", "0.01"]) == 2
    assert "cannot lock joint 'nope': no such moving joint" in capsys.readouterr().err


def test_inspect_prints_the_load_report(capsys):
    path = FIXTURES / "missing_meshes.urdf"
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"urdf: {path}" in out and "controlled joints: 3" in out
    assert "repairs: 0 (none needed)" in out
    assert "total mass: 10.5 kg" in out
    assert "meshes: 4 (0 found, 4 not found)" in out
    assert ("link 'link1': package://acme_arm_description/meshes/link1.stl -> not found") in out
    hints = [line for line in out.splitlines() if line.startswith("  not found: ")]
    assert len(hints) == 1 and "--package-dir DIR" in hints[0] and "ROS_PACKAGE_PATH" in hints[0]
    # joints with limits, effort, velocity and <dynamics> friction
    assert re.search(r"joint1\s+revolute\s+-2.5\s+2.5\s+60\s+2.5\s+0.1\s+0.05", out), out


def test_inspect_json_repairs_and_found_meshes(capsys):
    path = FIXTURES / "all_repairs.urdf"
    assert main(["inspect", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert [r["link"] for r in report["repairs"]] == ["base_link", "link2", "link4", "flange"]
    assert report["warnings"] == [r["message"] for r in report["repairs"]]
    assert captured.err.count("ftnn: warning: ") == 4
    assert main(["inspect", "panda"]) == 0
    out = capsys.readouterr().out
    assert "locked joints: 2" in out
    assert "panda_finger_joint2 = 0 (mimics 'panda_finger_joint1')" in out
    assert re.search(r"meshes: (\d+) \(\1 found, 0 not found\)", out)  # example-robot-data ships them
    assert "not found: " not in out


def test_inspect_refused_file_is_one_line(capsys):
    path = FIXTURES / "refused_many.urdf"
    assert main(["inspect", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "5 defects" in err


def test_robots_lists_joint_counts_and_why_not(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("  ")}
    assert re.search(r"panda\s+7 joints\s+arm \(2 locked\)", lines["panda"])
    assert re.search(r"two_link_planar\s+2 joints\s+arm$", lines["two_link_planar"])
    assert re.search(r"solo12\s+12 joints\s+arm \(base held fixed: legs, floating in "
                     r"example-robot-data\)$", lines["solo12"])
    assert "not an arm: refused: no actuated joint left" in lines["finger_edu"]


def test_network_plot_and_residual_line_for_nnftc(tmp_path, capsys):
    png = tmp_path / "net.png"
    argv = ["--robot", "two_link_planar", "--duration", "0.4", "--perturb", "0.2"]
    assert main(["run", *argv, "--controller", "nnftc", "--network-plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "network: RMS(w − ŵ)/RMS(w) = " in out
    assert main(["run", *argv, "--controller", "nnftc", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["metrics"]
    assert 0.0 <= m["residual_ratio_all"] and len(m["residual_ratio"]) == 2
    png2 = tmp_path / "cmp.png"
    assert main(["compare", *argv, "--controllers", "nnftc,ftc", "--network-plot",
                 str(png2)]) == 0
    assert png2.is_file() and "nnftc network: RMS(w − ŵ)/RMS(w)" in capsys.readouterr().out
    assert main(["run", *argv, "--controller", "ftc", "--network-plot", str(png)]) == 2
    assert "--network-plot needs --controller nnftc" in capsys.readouterr().err


def test_closed_stdout_is_not_a_traceback():
    """``ftnn controllers | head -0``: the reader is gone before we print; exit quietly."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "ftnn", "controllers"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # before the interpreter has even imported ftnn
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 1
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
