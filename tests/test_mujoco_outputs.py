"""A MuJoCo run through the user-facing outputs, as a user makes them: ``ftnn run --plant mujoco``
with --save, --html, --out and --json, ``ftnn replay`` of the saved run and ``ftnn compare`` of
it beside a run on ftnn's own plant; each output says which plant ran."""

import contextlib
import io
import json
import re
from pathlib import Path

import pytest

from ftnn import scenario
from ftnn.analysis import report
from ftnn.cli import main
from ftnn.plants import DEFAULT_PLANT
from ftnn.scenario import Scenario
from ftnn.simulation import SimulationResult, simulate

pytest.importorskip("mujoco", reason="the optional extra ftnn[mujoco] is not installed")
pytest.importorskip("meshcat", reason="the HTML export needs meshcat (the viewer extra)")

ROBOT = "two_link_planar"
FLAGS = ["--robot", ROBOT, "--controller", "nnftc", "--perturb", "0.25", "--duration", "0.2"]


def _caption(page: Path) -> str:
    """The caption's first line (``<b>...</b>`` in the page's caption box)."""
    found = re.search(r'id="ftnn-caption".*?<b>(.*?)</b>', page.read_text(), re.S)
    assert found, f"{page} has no caption"
    return found.group(1)


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    """Run on each plant (the MuJoCo one with every output), replay the MuJoCo run: the folder,
    the MuJoCo run's JSON and the figure titles ``--out`` asked for."""
    folder = tmp_path_factory.mktemp("mujoco_outputs")
    titles = []
    original = report.write_report

    def spy(*args, **kw):
        titles.append(kw.get("title"))
        return original(*args, **kw)

    mp = pytest.MonkeyPatch()
    mp.setattr(report, "write_report", spy)
    printed = io.StringIO()
    try:
        with contextlib.redirect_stdout(printed):
            assert main(["run", *FLAGS, "--plant", "mujoco", "--save", str(folder / "run.npz"),
                         "--html", str(folder / "run.html"), "--out", str(folder / "out"),
                         "--json"]) == 0
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["run", *FLAGS, "--save", str(folder / "native.npz")]) == 0
            assert main(["replay", str(folder / "run.npz"), "--html",
                         str(folder / "again.html")]) == 0
    finally:
        mp.undo()
    return folder, json.loads(printed.getvalue()), titles


def test_the_json_and_the_saved_run_name_the_plant(outputs):
    folder, out, _ = outputs
    assert out["plant"] == "mujoco" and out["status"] == "ok"
    saved = SimulationResult.load(folder / "run.npz")  # strict validation of the file
    assert saved.provenance["plant"] == "mujoco" and saved.steps == out["steps"] > 0
    assert SimulationResult.load(folder / "native.npz").provenance["plant"] == DEFAULT_PLANT


def test_the_html_of_the_run_and_of_its_replay_name_the_plant_once(outputs):
    folder, _, _ = outputs
    for page in ("run.html", "again.html"):
        text = _caption(folder / page)
        assert text.startswith(f"robot {ROBOT} · controller nnftc · plant mujoco · scenario ")
        assert text.count("mujoco") == 1, text


def test_out_writes_tables_and_figures_titled_with_the_plant(outputs):
    folder, _, titles = outputs
    for name in ("table.md", "table.csv", "error.png", "torque.png", "network_nnftc.png"):
        assert (folder / "out" / name).stat().st_size > 0, name
    assert titles == [f"{ROBOT}, mujoco plant"]


def test_compare_of_the_saved_runs_labels_each_by_its_plant(outputs, capsys):
    folder, _, _ = outputs
    assert main(["compare", str(folder / "run.npz"), str(folder / "native.npz"), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["runs"]
    assert {(r["controller"], r["plant"]) for r in rows} == {
        ("nnftc (plant mujoco)", "mujoco"), (f"nnftc (plant {DEFAULT_PLANT})", DEFAULT_PLANT)}


@pytest.mark.parametrize("plant", ["mujoco", DEFAULT_PLANT])
def test_simulate_from_python_records_the_plant(plant):
    """Without a scenario's provenance, :func:`ftnn.simulate` still says which plant ran."""
    setup = scenario.build(Scenario(robot=ROBOT, controller="nnftc", duration=0.05, plant=plant))
    result = simulate(setup.plant, setup.controller, setup.reference, 0.05)
    assert dict(result.provenance) == {"plant": plant,
                                       "joint_units": ["rad"] * setup.robot.nv}
