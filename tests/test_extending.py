"""docs/extending.md runs as written: its ```python blocks, top to bottom as one script, register
a reference and a disturbance type, which a Scenario, a TOML scenario and the command line then
use. (A ```{code-block} python listing is shown, not run.)"""

import copy
import re
from pathlib import Path

import numpy as np
import pytest

import ftnn
from ftnn.sweep.engines import ENGINES

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "extending.md"


def _blocks(language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", GUIDE.read_text(encoding="utf-8"),
                      flags=re.S | re.M)


@pytest.fixture
def guide(monkeypatch, capsys):
    """The guide's namespace after running it (``_out``: what it printed), its registrations
    undone after the test (each registry's own containers are copied, then restored)."""
    for registry in (ftnn.REFERENCES, ftnn.DISTURBANCES, ftnn.PLANTS, ftnn.CONTROLLERS, ENGINES):
        for name, value in vars(registry).items():
            monkeypatch.setattr(registry, name, copy.copy(value))
    code = _blocks("python")
    assert len(code) >= 4, "docs/extending.md lost its examples"
    namespace: dict[str, object] = {"__name__": "extending"}
    exec(compile("\n".join(code), str(GUIDE), "exec"), namespace)
    namespace["_out"] = capsys.readouterr().out
    return namespace


def test_the_guide_runs_and_its_types_are_registered(guide):
    assert "swing" in ftnn.REFERENCES and "pulse" in ftnn.DISTURBANCES
    assert ftnn.REFERENCES.keys_of("swing") == ("amplitude", "omega", "centre")
    out = guide["_out"]
    assert "reference swing" in out  # the scenario's provenance names the type it ran
    # its own trajectory, simulated directly, was tracked (NNFTC on a 20 % perturbed model)
    result = guide["result"]
    assert isinstance(result, ftnn.SimulationResult) and result.status == "ok"


def test_a_registered_reference_is_built_by_a_scenario(guide):
    swing = guide["Swing"]
    scenario = ftnn.Scenario(robot="two_link_planar", duration=0.2, saturate=True, blend=0.0,
                             reference={"type": "swing", "amplitude": [0.1, 0.2], "omega": 3.0})
    setup = ftnn.build(scenario)  # blend 0: the path itself from the start (default: blended in)
    assert isinstance(setup.reference, swing)
    assert isinstance(ftnn.build(scenario.replace(blend=None)).reference.path, swing)
    t = 0.37  # the closed form, about the robot's home
    q, v, a = setup.reference.evaluate(t)
    amp = np.array([0.1, 0.2])
    np.testing.assert_allclose(q, setup.robot.home() + amp * (1 - np.cos(3.0 * t)))
    np.testing.assert_allclose(v, amp * 3.0 * np.sin(3.0 * t))
    np.testing.assert_allclose(a, amp * 9.0 * np.cos(3.0 * t))
    # sample() agrees with evaluate() row by row
    qs, vs, as_ = setup.reference.sample(np.array([0.0, t]))
    np.testing.assert_allclose(qs[1], q)
    np.testing.assert_allclose(vs[1], v)
    np.testing.assert_allclose(as_[1], a)
    result = ftnn.run(scenario)  # q(0) is 0.1 rad off the reference, as for the demonstrations
    np.testing.assert_allclose(result.error[0], 0.1)
    np.testing.assert_allclose(result.q_ref[-1], setup.reference.evaluate(result.t[-1])[0])


def test_unknown_keys_of_a_registered_type_are_refused_by_name(guide):
    with pytest.raises(ftnn.ParameterError, match=r"amplitud.*valid.*amplitude"):
        ftnn.Scenario(robot="two_link_planar", reference={"type": "swing", "amplitud": 0.1})
    with pytest.raises(ftnn.DimensionError, match="swing amplitude"):
        ftnn.build(ftnn.Scenario(robot="two_link_planar",
                                 reference={"type": "swing", "amplitude": [0.1, 0.2, 0.3]}))


def test_the_guides_toml_is_a_scenario_of_the_registered_type(guide):
    (text,) = _blocks("toml")
    scenario = ftnn.Scenario.from_dict(tomllib.loads(text))
    assert scenario.reference["type"] == "swing"
    setup = ftnn.build(scenario)
    assert isinstance(setup.reference.path, guide["Swing"])  # blended in from the start
    np.testing.assert_allclose(setup.reference.path.amplitude, 0.4)


def test_the_registrations_do_not_outlive_the_guide():
    assert "swing" not in ftnn.REFERENCES and "pulse" not in ftnn.DISTURBANCES
