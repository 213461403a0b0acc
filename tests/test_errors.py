"""Every bad input reaches the user as one clear line naming the culprit (through the CLI).

Each case: what the user passes, the exception class the library raises, and the words the
message must contain (the file, link, joint or parameter, and the offending value).
"""

import re
from pathlib import Path

import numpy as np
import pytest
from test_urdf_check import INERTIAL, arm, joint, link, robot

from ftnn import errors
from ftnn.cli import main
from ftnn.robot import load_robot
from ftnn.scenario import Scenario, build

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")


def one_link(old: str, new: str) -> str:
    """A one-joint arm whose link's <inertial> has ``old`` replaced by ``new``."""
    return robot(link("base"), link("l1", INERTIAL.replace(old, new)), joint("j1", "base", "l1"))


URDF_CASES = {
    "malformed XML": ("<robot name='x'><link name='a'></robot>",
                      "malformed XML at line 1, column 34: mismatched tag"),
    "not a URDF": ("<html><body/></html>", "not a URDF"),
    "missing link": (robot(link("base"), link("l1"), joint("j1", "base", "nope")),
                     "joint 'j1'"),
    "two roots": (robot(link("a"), link("b"), link("c"), joint("j", "a", "c")), "root"),
    "duplicate link": (robot(link("a"), link("a")), "duplicate link name 'a'"),
    "unknown joint type": (arm(jtype="hinge"),
                           "joint 'j2': unknown joint type 'hinge'; ftnn takes revolute"),
    "revolute without limit": (arm(limit=None), "type='continuous'"),
    "NaN mass": (one_link('value="1.0"', 'value="nan"'), "link 'l1': <mass>: value='nan'"),
    "non-numeric inertia": (one_link('ixx="0.01"', 'ixx="abc"'), "ixx='abc'"),
    "infinite inertia": (one_link('izz="0.01"', 'izz="inf"'), "link 'l1': <inertia>: izz='inf'"),
    "negative mass": (one_link('value="1.0"', 'value="-2"'), "link 'l1': mass -2.0 must be > 0"),
    "triangle inequality": (one_link('izz="0.01"', 'izz="0.05"'), "link 'l1': rotational inertia "
                            "violates the triangle inequality"),
    "zero axis": (arm(axis="0 0 0"), "joint 'j2'"),
    "lower > upper": (arm(limit='<limit lower="1" upper="-1" effort="1" velocity="1"/>'),
                      "lower limit 1.0 > upper limit -1.0"),
    "floating joint": (arm(jtype="floating", axis=None, limit=None), "floating base"),
    "massless moving link": (robot(link("base"), link("l1", None), joint("j1", "base", "l1")),
                             "joint 'j1'"),
    "several defects, all in one line": (
        (Path(__file__).parent / "fixtures" / "refused_many.urdf").read_text(),
        "5 defects: link 'link1': mass -3.0 must be > 0 (or 0 for a massless link); link 'link2'"),
}


@pytest.mark.parametrize("case", sorted(URDF_CASES))
def test_bad_urdf_one_line_through_cli(case, tmp_path, capsys):
    text, words = URDF_CASES[case]
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(errors.UrdfError, match="bad.urdf"):
        load_robot(path)
    assert main(["run", "--robot", str(path), "--duration", "0.01"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("ftnn: error: ")
    assert str(path) in err and words in err, err


CLI_CASES = {
    "missing file": (["--robot", "/nope/arm.urdf"], "URDF file not found: /nope/arm.urdf"),
    "directory": (["--robot", "/tmp/"], "is a directory"),
    "unknown robot": (["--robot", "pandaa"], "unknown robot 'pandaa'"),
    "strict and repair": (["--strict-urdf", "--repair-inertia"],
                          "(--strict-urdf) refuses every repair and repair_inertia "
                          "(--repair-inertia) asks for more of them"),
    "unknown controller": (["--controller", "lqr"], "unknown controller 'lqr'; valid: ["),
    "gain shape": (["--controller", "nnftc", "--param", "k1=[1, 2, 3]"], "k1 must be a scalar or "
                   "have shape (7,), got (3,)"),
    "gain sign": (["--controller", "nnftc", "--param", "k2=-1"], "k2 must be > 0"),
    "alpha": (["--controller", "nnftc", "--param", "alpha=1.0"], "alpha = 1.0"),
    "control period": (["--control-dt", "0.0025", "--physics-dt", "0.001"],
                       "control_dt (0.0025 s) must be an integer multiple of physics_dt"),
    "duration": (["--duration", "0"], "duration must be finite and > 0, got 0.0"),
    "unknown parameter": (["--param", "kq=1"], "unknown parameter(s) ['kq']"),
    "perturbation level": (["--perturb", "1.5"], "perturbation level must lie in [0, 1), got 1.5"),
    "missing scenario": (["--scenario", "/nope/s.toml"], "scenario file not found: /nope/s.toml"),
    "amplitude without disturbance": (["--disturbance-amplitude", "0.3"],
                                      "--disturbance-amplitude needs --disturbance"),
    "duration not whole periods": (["--duration", "0.0105"], "whole number (≥ 1) of control"),
    "gain not a number": (["--controller", "computed-torque", "--param", "kp=5O"],
                          "kp must be a number or one number per joint, got '5O'"),
    "near-miss controller": (["--controller", "nnftcc"], "; did you mean 'nnftc'?"),
    "near-miss robot": (["--robot", "pandaa"], "; did you mean 'panda'?"),
    "near-miss parameter": (["--controller", "computed-torque", "--param", "kpp=1"],
                            "unknown parameter(s) ['kpp'] for controller "
                            "'computed-torque'; valid: ['kp', 'kd', 'friction_feedforward']; "
                            "did you mean 'kp'?"),
    "near-miss option": (["--contoller", "nnftc"],
                         "unrecognized argument(s) ['--contoller', 'nnftc']; valid options of "
                         "'ftnn run': --allow-mesh-path --bandwidth --beyond-limits --blend "
                         "--control-dt --controller"),
    "scope of --param": (["--controller", "computed-torque", "--param", "ftc.k3=2"],
                         "--param 'ftc.k3=2': 'ftc' is not a "
                         "controller of this command; they are ['computed-torque']"),
    "option value": (["--seed", "x"], "argument --seed: invalid int value: 'x'"),
}


@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_bad_option_one_line(case, capsys):
    argv, words = CLI_CASES[case]
    assert main(["run", "--duration", "0.01", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err


def test_unknown_scenario_key_names_file_and_key(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('robot = "two_link_planar"\ngains = 3\n')
    assert main(["run", "--scenario", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: unknown key(s) ['gains']" in err


def test_traceback_only_when_asked(capsys):
    with pytest.raises(errors.UnknownNameError):
        main(["--traceback", "run", "--controller", "lqr"])


def test_traceback_also_after_the_command(capsys):
    with pytest.raises(errors.UnknownNameError, match="unknown controller 'lqr'"):
        main(["run", "--controller", "lqr", "--traceback"])


def test_noise_without_components_in_a_scenario_file(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('robot = "two_link_planar"\nduration = 0.01\n'
                    '[disturbance]\ntype = "noise"\nn_components = 0\n')
    assert main(["run", "--scenario", str(path)]) == 2
    assert capsys.readouterr().err == "ftnn: error: noise n_components must be ≥ 1, got 0\n"


def test_save_into_a_folder_that_cannot_be_made(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    target = blocker / "sub" / "run.npz"  # a folder inside a file: never writable, even as root
    assert main(["run", "--robot", "two_link_planar", "--duration", "100", "--save",
                 str(target)]) == 2
    out, err = capsys.readouterr()
    assert out == ""  # refused before the (100 s) run, not after it
    assert err == f"ftnn: error: cannot write {target}: {blocker} is not a folder\n"


def test_atomic_write_into_an_impossible_folder_is_an_output_error(tmp_path):
    from ftnn.io.files import atomic_write

    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(errors.OutputError, match=r"^cannot write .*file/x/y\.txt: ") as info:
        atomic_write(blocker / "x" / "y.txt", lambda f: f.write(b"1"))
    assert isinstance(info.value, OSError)


def test_paper_out_must_be_writable(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["paper", "--out", str(blocker)]) == 2
    assert capsys.readouterr().err == f"ftnn: error: cannot write {blocker}: it is a file\n"


def test_log_too_large_is_one_line(monkeypatch, capsys):
    from ftnn.simulation import loop as simulation

    monkeypatch.setattr(simulation, "available_memory", lambda: 1000)
    assert main(["run", "--robot", "two_link_planar", "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ftnn: error: the run's log needs ") and err.count("\n") == 1
    assert "shorten the duration or lengthen control_dt" in err


@pytest.mark.parametrize(("data", "message"), [
    ({"controller": "nope"}, "s.toml: unknown controller 'nope'; valid: ['computed-torque', "
                             "'fidc', 'ftc', 'nnftc', 'pd-gravity', 'slotine-li']"),
    ({"controller": "nnftc", "controller_params": {"gama": 1}},
     "s.toml: unknown parameter(s) ['gama'] for controller 'nnftc'; valid: ['k1', "),
    ({"disturbance": {"type": "sine", "amplitud": 1}},
     "s.toml: disturbance 'sine': unknown key(s) ['amplitud']; valid: ['amplitude', 'omega', "
     "'phase']; did you mean 'amplitude'?"),
    ({"disturbance": {"type": "sinus"}}, "s.toml: unknown disturbance type 'sinus'; valid: "
                                         "['noise', 'none', 'sine', 'step']; did you mean 'sine'?"),
    ({"reference": {"type": "quintic", "goals": 1}}, "s.toml: reference 'quintic': unknown "
     "key(s) ['goals']; valid: ['start', 'goal', 'duration', 't0']; did you mean 'goal'?"),
    ({"durration": 1}, "s.toml: unknown key(s) ['durration']; valid: ['robot', "),
])
def test_scenario_is_validated_when_read_with_the_files_name(data, message):
    import re

    with pytest.raises(errors.ScenarioError, match="^" + re.escape(message)):
        Scenario.from_dict(data, source="s.toml")


def test_mimic_joint_never_silently_independent():
    with pytest.raises(errors.UrdfError, match="mimics 'panda_finger_joint1'"):
        load_robot("panda", lock_grippers=False)
    r = load_robot("panda")
    assert "panda_finger_joint2" in dict(r.locked_joints)


def test_divergence_saves_partial_result_and_exits_3(tmp_path, capsys):
    out = tmp_path / "partial.npz"
    code = main(["run", "--robot", "two_link_planar", "--nominal", "two_link_planar_estimated",
                 "--controller", "fidc", "--control-dt", "0.002", "--duration", "2",
                 "--param", "kp=1000", "--param", "kd=500",  # the paper's gains (unstable at 2 ms)
                 "--save", str(out)])
    assert code == 3
    err = capsys.readouterr().err
    assert "simulation diverged at t = " in err and "of joint 'joint" in err
    assert "is kept;" in err and "exception.result" not in err  # Python's pointer, not the CLI's
    data = np.load(out)
    assert str(data["meta_status"]) == "diverged"
    assert 0 < data["t"][-1] < 2.0 and np.isfinite(data["q"]).all()


def test_same_inputs_bit_identical():
    s = Scenario(robot="panda", controller="nnftc", duration=0.3, perturb=0.3, seed=5,
                 coulomb=0.2, friction="explicit", disturbance={"type": "noise", "std": 0.3})
    from ftnn.scenario import simulate_setup

    a, b = simulate_setup(build(s)), simulate_setup(build(s))
    for name in ("q", "v", "tau", "tau_disturbance"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.diagnostics["w_hat"], b.diagnostics["w_hat"])


# --------------------------------------------------------------------------- unknown keywords
# In the style of python-control's kwargs_test: every public constructor, every function taking
# **kwargs, every scenario section and every CLI command rejects an unknown keyword or key with a
# message naming it and the valid ones. New public classes and **kwargs functions are found by
# walking the package, so they cannot escape the test.


def _public_classes():
    import importlib
    import inspect
    import pkgutil

    import ftnn

    found = {}
    for info in pkgutil.walk_packages(ftnn.__path__, "ftnn."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if (inspect.isclass(obj) and obj.__module__ == module.__name__
                    and not name.startswith("_") and not issubclass(obj, BaseException)
                    and not inspect.isabstract(obj)):
                found[f"{module.__name__}.{name}"] = obj
    return found


#: Classes whose owner has yet to decorate them with ftnn.validation.strict_keywords: expected
#: failures, strict, so each must leave this set once fixed. Empty: every public class complies.
ELSEWHERE: set[str] = set()


def _constructor_cases():

    cases = []
    for name, cls in sorted(_public_classes().items()):
        if cls.__init__ is object.__init__ and not issubclass(cls, tuple):
            continue  # a base class without a constructor of its own takes no arguments at all
        if getattr(cls, "_is_protocol", False):
            continue  # a typing.Protocol (metrics.Trace) is a type to check against, never built
        marks = [pytest.mark.xfail(strict=True, reason="controllers/: decorate with "
                                   "strict_keywords")] if name in ELSEWHERE else []
        cases.append(pytest.param(cls, id=name, marks=marks))
    return cases


@pytest.mark.parametrize("cls", _constructor_cases())
def test_every_public_constructor_rejects_an_unknown_keyword(cls, two_link):
    from ftnn.controllers import Controller

    args = (two_link.model,) if issubclass(cls, Controller) else ()
    with pytest.raises(errors.ParameterError, match="bogus_keyword") as info:
        cls(*args, bogus_keyword=1)
    assert "valid: [" in str(info.value), str(info.value)
    assert isinstance(info.value, TypeError) or issubclass(cls, Controller)


def test_the_decorator_names_the_class_the_keyword_and_the_valid_ones():
    from ftnn import Sinusoid

    with pytest.raises(errors.UnknownKeywordError, match=re.escape(
            "Sinusoid: unknown keyword argument(s) ['omga']; valid: ['amplitude', 'omega', "
            "'offset', 'phase']; did you mean 'omega'?")):
        Sinusoid([1.0], omga=1.0)


def _kwargs_functions(two_link):
    """Every public function or method taking **kwargs, with the arguments it needs."""
    from ftnn import Scenario, bench, paper
    from ftnn.controllers import make_controller
    from ftnn.plants import disturbances
    from ftnn.plants.disturbances import DISTURBANCES
    from ftnn.references import trajectories
    from ftnn.references.task_space import task_reference
    from ftnn.registry import BuildContext

    return {
        "ftnn.controllers.make_controller": lambda **kw: make_controller("nnftc", two_link.model,
                                                                          **kw),
        "ftnn.plants.disturbances.make_disturbance": lambda **kw: disturbances.make_disturbance(
            "sine", 2, **kw),
        "ftnn.references.trajectories.make_reference": lambda **kw: trajectories.make_reference(
            "sinusoid", np.zeros(2), np.ones(2), **kw),
        "ftnn.scenario.record.Scenario.replace": lambda **kw: Scenario().replace(**kw),
        "ftnn.paper.presets.scenario": lambda **kw: paper.scenario("nnftc", **kw),
        "ftnn.paper.runner.run_paper": lambda **kw: paper.run_paper(("nnftc",), **kw),
        "ftnn.bench.measure.bench_scenario": lambda **kw: bench.bench_scenario(
            "two_link_planar", "nnftc", 0.1, **kw),
        "ftnn.bench.suite.bench_settings": lambda **kw: bench.suite.bench_settings(True, **kw),
        "ftnn.paper.experiment.sensing_study": lambda **kw: paper.sensing_study(("nnftc",), **kw),
        "ftnn.registry.BuildContext.of_robot": lambda **kw: BuildContext.of_robot(two_link, **kw),
        "ftnn.registry.BuildContext.of_joints": lambda **kw: BuildContext.of_joints([0.0], **kw),
        "ftnn.registry.BuildContext.with_": lambda **kw: BuildContext().with_(**kw),
        "ftnn.registry.Registry.make": lambda **kw: DISTURBANCES.make("sine", BuildContext(nv=2),
                                                                      **kw),
        "ftnn.references.task_space.task_reference": lambda **kw: task_reference(
            "circle", two_link.model, np.array([0.3, 1.2]), 0.1, orientation="free", **kw),
    }


def test_every_kwargs_function_rejects_an_unknown_keyword(two_link):
    import importlib
    import inspect
    import pkgutil

    import ftnn

    calls = _kwargs_functions(two_link)
    found = set()
    for info in pkgutil.walk_packages(ftnn.__path__, "ftnn."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            members = ([(f"{name}.{k}", v) for k, v in vars(obj).items() if not k.startswith("_")]
                       if inspect.isclass(obj) else [(name, obj)])
            for qualname, f in members:
                f = getattr(f, "__func__", f)
                if inspect.isfunction(f) and any(p.kind is p.VAR_KEYWORD for p in
                                                 inspect.signature(f).parameters.values()):
                    found.add(f"{module.__name__}.{qualname}")
    assert found == set(calls), f"add these to _kwargs_functions: {sorted(found - set(calls))}"
    for name, call in calls.items():
        with pytest.raises(errors.ParameterError, match="bogus_keyword") as info:
            call(bogus_keyword=1)
        assert "valid: [" in str(info.value), (name, str(info.value))


def _scenario_sections():
    from ftnn.controllers import CONTROLLERS
    from ftnn.plants.disturbances import DISTURBANCES
    from ftnn.references.trajectories import REFERENCES

    yield pytest.param({"bogus_key": 1}, id="top level")
    for kind in DISTURBANCES:
        yield pytest.param({"disturbance": {"type": kind, "bogus_key": 1}}, id=f"disturbance {kind}")
    for kind in REFERENCES:
        yield pytest.param({"reference": {"type": kind, "bogus_key": 1}}, id=f"reference {kind}")
    for name in CONTROLLERS:
        yield pytest.param({"controller": name, "controller_params": {"bogus_key": 1}},
                           id=f"controller_params {name}")


@pytest.mark.parametrize("data", list(_scenario_sections()))
def test_every_scenario_section_rejects_an_unknown_key(data):
    with pytest.raises(errors.ScenarioError, match=r"^s\.toml: .*\['bogus_key'\].*; valid: \["):
        Scenario.from_dict(data, source="s.toml")


def _commands():
    from ftnn.cli.main import parser as _parser

    parser = _parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return sorted(sub.choices)


#: Required positional arguments of the commands that have them.
POSITIONAL = {"inspect": ["two_link_planar"], "replay": ["run.npz"]}


@pytest.mark.parametrize("command", _commands())
def test_every_cli_command_rejects_an_unknown_option(command, capsys):
    assert main([command, *POSITIONAL.get(command, []), "--bogus-option"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ftnn: error: unrecognized argument(s) ['--bogus-option']; valid "
                          f"options of 'ftnn {command}': ") and "--help" in err, err
    assert err.count("\n") == 1


def test_integer_names_the_parameter_for_any_bad_value():
    from ftnn.validation import integer

    assert integer("seeds", 3) == 3 and integer("nodes", 4.0, minimum=2) == 4
    for bad in (0, 2.5, True, "three", None):
        with pytest.raises(errors.ParameterError, match=r"seeds must be an integer ≥ 1, got "):
            integer("seeds", bad)


@pytest.mark.parametrize(("argv", "says"), [
    (["--reference", "waypoints"], "reference type 'waypoints' needs 'times', 'positions'"),
    (["--reference", "waypoints", "--reference-param", "times=[0,1]"],
     "reference type 'waypoints' needs 'positions'"),
    (["--reference", "file"], "reference type 'file' needs 'path'"),
])
def test_a_reference_without_its_required_keys_is_one_line(argv, says, capsys):
    assert main(["run", "--robot", "two_link_planar", "--duration", "0.01", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err, err


def test_a_registry_names_the_missing_keys_of_any_entry():
    from ftnn.registry import BuildContext, Registry

    reg: Registry[int] = Registry("thing")

    @reg.register("x")
    def _x(ctx: BuildContext, *, a: int, b: int = 2) -> int:
        return a + b

    with pytest.raises(errors.ParameterError, match=re.escape("thing 'x' needs 'a' (its keys: a, b)")):
        reg.make("x", BuildContext())
    assert reg.make("x", BuildContext(), a=1) == 3
