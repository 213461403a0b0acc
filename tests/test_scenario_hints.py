"""Scenario messages that lead somewhere: synonyms of a key answered with the key (not with
the nearest spelling), a list of the wrong length named with where it was given and the joints,
and the defaults of a bare `ftnn run` (NNFTC against an uncertain model).
"""

import dataclasses
import json
import re

import numpy as np
import pytest

from ftnn.cli.main import main
from ftnn.errors import ParameterError, ScenarioError
from ftnn.paper.presets import scenario as paper_scenario
from ftnn.scenario import Scenario, build
from ftnn.validation import SYNONYMS, did_you_mean

pytestmark = pytest.mark.filterwarnings(
    "ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")


@pytest.mark.parametrize(("given", "meant"), [
    ("start_time", "t0"), ("t_start", "t0"), ("end_time", "duration"), ("T", "duration"),
    ("target", "goal"), ("end", "goal")])
def test_a_quintic_synonym_gets_its_key(tmp_path, capsys, given, meant):
    hint = f"did you mean {meant!r}?"
    path = tmp_path / "s.toml"
    path.write_text(f'robot = "two_link_planar"\n[reference]\ntype = "quintic"\n{given} = 1.0\n')
    with pytest.raises(ScenarioError, match=f"{path}.*{given!r}.*{hint}"):
        Scenario.from_toml(path)
    with pytest.raises(ParameterError, match=hint):  # from Python
        Scenario(reference={"type": "quintic", given: 1.0})
    assert main(["run", "--robot", "two_link_planar", "--reference", "quintic",
                 "--reference-param", f"{given}=1"]) == 2
    assert capsys.readouterr().err.strip().endswith(hint)


def test_top_level_synonyms_and_spelling_still_work(tmp_path):
    path = tmp_path / "s.toml"
    for given, meant in (("end_time", "duration"), ("dt", "control_dt"), ("urdf", "robot"),
                         ("perturbation", "perturb"), ("durration", "duration")):
        path.write_text(f"{given} = 1\n")
        with pytest.raises(ScenarioError, match=f"did you mean {meant!r}"):
            Scenario.from_toml(path)
    # a synonym of a key the table does not have is not suggested: the step disturbance's
    # start is t_start, the quintic's t0
    assert did_you_mean("start_time", ["amplitude", "t_start"]) == "; did you mean 't_start'?"
    assert did_you_mean("start_time", ["amplitude", "omega"]) == ""
    for key, words in SYNONYMS.items():  # no synonym shadows a real key
        assert key not in words


def test_a_wrong_length_goal_names_the_file_the_option_or_the_key(tmp_path, capsys):
    path = tmp_path / "scenario.toml"
    path.write_text('robot = "panda"\nduration = 0.1\n[reference]\ntype = "quintic"\n'
                    'goal = [0.1, 0.2, 0.3]\n')
    joints = "panda has 7 joints (panda_joint1..panda_joint7)"
    with pytest.raises(ParameterError, match="^" + re.escape(
            f"{path}: reference.goal has 3 values; {joints}")):
        build(Scenario.from_toml(path))
    assert main(["run", "--scenario", str(path)]) == 2
    assert f"ftnn: error: {path}: reference.goal has 3 values; {joints}" in capsys.readouterr().err
    # the option given over the file's key is named instead of the file
    assert main(["run", "--scenario", str(path), "--reference-param", "goal=[1, 2]"]) == 2
    assert (f"ftnn: error: reference.goal (--reference-param) has 2 values; {joints}"
            in capsys.readouterr().err)
    # a key the option did not touch still names the file
    path.write_text('robot = "panda"\n[reference]\ntype = "quintic"\nstart = [0, 0]\n')
    assert main(["run", "--scenario", str(path), "--reference-param", "goal=0.3"]) == 2
    assert f"{path}: reference.start has 2 values" in capsys.readouterr().err
    # from Python: the key alone; a scalar is one value for every joint
    with pytest.raises(ParameterError, match="^" + re.escape(
            f"reference.goal has 3 values; {joints}")):
        build(Scenario(robot="panda", reference={"type": "quintic", "goal": [1, 2, 3]}))
    setup = build(Scenario(robot="panda", reference={"type": "quintic", "goal": 0.3,
                                                     "duration": 1.0}))
    np.testing.assert_allclose(setup.reference.evaluate(5.0)[0], 0.3)
    # the disturbance's lists too
    with pytest.raises(ParameterError, match="^disturbance.amplitude has 3 values; two_link"):
        build(Scenario(robot="two_link_planar", disturbance={"type": "sine",
                                                             "amplitude": [1, 2, 3]}))


def test_origins_do_not_change_what_a_scenario_is(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('robot = "two_link_planar"\nduration = 0.5\n')
    from_file = Scenario.from_toml(path)
    assert from_file == Scenario(robot="two_link_planar", duration=0.5)
    assert hash(from_file) == hash(Scenario(robot="two_link_planar", duration=0.5))
    assert from_file.origin("duration") == str(path)
    assert from_file.replace(duration=0.4).origin("duration") == ""  # changed: not the file's
    assert from_file.replace(duration=0.4).origin("robot") == str(path)


def test_a_bare_run_is_nnftc_against_a_model_20_percent_off(capsys):
    default = Scenario()
    assert (default.controller, default.perturb) == ("nnftc", 0.2)
    setup = build(Scenario(robot="two_link_planar", duration=0.1))
    true_mass = [i.mass for i in setup.robot.model.inertias]
    assert [i.mass for i in setup.nominal_model.inertias] != true_mass
    assert main(["run", "--robot", "two_link_planar", "--duration", "0.1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["controller"], out["perturb"]) == ("nnftc", 0.2)
    assert np.all(np.isfinite(out["metrics"]["residual_ratio"]))  # an uncertainty to learn


def test_the_paper_scenarios_keep_their_nominal_model():
    # the paper's nominal model is the estimated URDF itself: never perturbed by the default
    for controller in ("nnftc", "fidc", "ftc"):
        assert paper_scenario(controller).perturb == 0.0
    assert {f.name for f in dataclasses.fields(Scenario)} >= {"perturb", "controller"}


def test_a_wrong_length_waypoint_names_the_file_the_key_and_the_row(tmp_path, capsys):
    path = tmp_path / "wp.toml"
    path.write_text('robot = "two_link_planar"\nduration = 0.1\n[reference]\ntype = "waypoints"\n'
                    'times = [0.0, 1.0]\npositions = [[0.1, 0.2], [0.1, 0.2, 0.3]]\n')
    said = (f"{path}: reference.positions row 2 of 2 has 3 values; two_link_planar has 2 joints "
            "(")
    with pytest.raises(ParameterError, match="^" + re.escape(said)):
        build(Scenario.from_toml(path))
    assert main(["run", "--scenario", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ftnn: error: {said}") and err.count("\n") == 1, err
    assert "give each waypoint one value per joint" in err
    # given by the option, the option is named; from Python, the key alone
    assert main(["run", "--scenario", str(path), "--reference-param",
                 "positions=[[0.1], [0.2, 0.3]]"]) == 2
    assert ("ftnn: error: reference.positions (--reference-param) row 1 of 2 has 1 value; "
            "two_link_planar has 2 joints (") in capsys.readouterr().err
    with pytest.raises(ParameterError, match=r"^reference\.positions row 1 of 2 has 3 values; "):
        build(Scenario(robot="two_link_planar", reference={
            "type": "waypoints", "times": [0.0, 1.0], "positions": [[0, 0, 0], [0, 0]]}))
    setup = build(Scenario(robot="two_link_planar", reference={  # the right length builds
        "type": "waypoints", "times": [0.0, 1.0], "positions": [[0.1, 0.2], [0.3, 0.4]]}))
    np.testing.assert_allclose(setup.reference.evaluate(1.0)[0], [0.3, 0.4])
