import csv
from pathlib import Path

import numpy as np
import pytest

from ftnn import paper
from ftnn.analysis import metrics
from ftnn.cli import main

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")


def test_scenario_uses_the_papers_values():
    s = paper.scenario("nnftc")
    assert s.robot == "two_link_planar" and s.nominal_urdf == "two_link_planar_estimated"
    assert s.disturbance == {"type": "sine", "amplitude": (0.2, 0.1), "omega": 10.0}
    assert s.reference["omega"] == pytest.approx(2 * np.pi) and s.initial_offset == 0.2
    p = s.controller_params
    assert (p["gamma"], p["alpha"], p["k1"], p["k2"], p["delta"]) == (100.0, 0.8, 50.0, 50.0, 0.01)
    assert (p["network"], p["boundary"], p["k3"]) == ("paper", "paper", 1.0)  # printed reading
    st = paper.scenario("nnftc-state")
    assert st.controller == "nnftc" and st.controller_params == {**p, "network": "state-grid"}
    f = paper.scenario("fidc")
    assert f.controller_params == {"kp": 1000.0, "kd": 500.0, "alpha1": 0.7}
    assert f.nominal_friction == "nominal_urdf"  # F0 = the estimated arm's friction
    assert "gamma" not in paper.scenario("ftc").controller_params
    from ftnn.scenario import build

    ctrl = build(s.replace(duration=0.01)).controller
    assert (ctrl.input, ctrl.layout) == ("error", "diagonal")
    e = paper.scenario("nnftc", experiment=True)
    assert e.control_dt == 2e-3 and e.reference["omega"] == pytest.approx(np.pi)


def test_outputs_written(tmp_path):
    run = paper.run_paper(duration=0.2)
    files = paper.write_outputs(run, tmp_path)
    for key in ("fig3", "fig4", "table_md", "table_csv"):
        assert files[key].is_file() and files[key].stat().st_size > 0
    rows = list(csv.DictReader(files["table_csv"].open()))
    assert [(r["controller"], r["joint"]) for r in rows] == [
        ("nnftc", "1"), ("nnftc-state", "1"), ("fidc", "1"),
        ("nnftc", "2"), ("nnftc-state", "2"), ("fidc", "2")]
    assert rows[1]["paper_iae"] == rows[0]["paper_iae"] == "4.3674"  # both readings: NNFTC's
    res = run.results["nnftc"]
    assert float(rows[0]["iae"]) == pytest.approx(metrics.iae(res)[0])
    # Sample sums at 1 ms: every 10th sample of the 0.1 ms run.
    assert float(rows[0]["iae_sum"]) == pytest.approx(np.abs(res.error[::10, 0]).sum())
    assert "| nnftc | 1 | ok |" in files["table_md"].read_text()


def test_fidc_diverges_at_the_experiments_2ms_period_and_the_run_is_kept():
    run = paper.run_paper(("fidc",), experiment=True)
    assert "fidc" in run.diverged and run.results["fidc"].status == "diverged"
    rows = paper.table1(run.results)
    assert rows[0]["status"] == "diverged" and np.isnan(rows[0]["iae"])


@pytest.mark.slow
def test_reproduced_ordering_at_the_papers_settings():
    """Pins what we reproduce (docs/reproduction.md) at the paper's settings (Γ = 100): the
    state-input reading is below FIDC on all six indices; the printed reading has the lower IAE
    and ISV on both joints but the higher ITAE (its network on [e; ė] cannot tell where on the
    cycle the arm is, and keeps a periodic residual)."""
    run = paper.run_paper()
    assert not run.diverged
    rows = paper.table1(run.results)
    assert all(paper.ordering(rows, "nnftc-state").values())
    assert paper.ordering(rows, "nnftc") == {
        "iae_joint1": True, "itae_joint1": False, "isv_joint1": True,
        "iae_joint2": True, "itae_joint2": False, "isv_joint2": True}
    assert paper.ordering_line(rows, "nnftc-state") == (
        "nnftc-state below fidc on 6/6 indices (IAE, ITAE, ISV per joint)")


@pytest.mark.slow
def test_starting_on_the_reference_velocity_flips_the_isv_ordering():
    """With q̇(0) = q̇d(0) instead of 0 (the paper does not say), FIDC's initial torque peak is
    gone and its ISV falls below NNFTC's on both joints; the error indices keep their order."""
    run = paper.run_paper(("nnftc-state", "fidc"), initial_velocity="reference")
    wins = paper.ordering(paper.table1(run.results), "nnftc-state")
    assert wins == {"iae_joint1": True, "itae_joint1": True, "isv_joint1": False,
                    "iae_joint2": True, "itae_joint2": True, "isv_joint2": False}


def test_cli_paper_prints_table(tmp_path, capsys, monkeypatch):
    real = paper.scenario
    monkeypatch.setattr(paper.runner, "scenario", lambda c, **kw: real(c, **{"duration": 0.1, **kw}))
    assert main(["paper", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| controller | joint | status |" in out and "nnftc below fidc on" in out
    assert "nnftc-state below fidc on" in out
    assert (tmp_path / "fig3_simulation.png").is_file()


def test_sensitivity_progress_names_the_variation_and_run():
    from ftnn.paper.sensitivity import sensitivity

    labels, calls = [], []

    def task(label):
        labels.append(label)
        return lambda done, total: calls.append((done, total))

    rows = sensitivity({"short": ({"duration": 0.01}, {})}, progress=task)
    assert [r["variation"] for r in rows] == ["short"]
    assert labels == ["short: fidc", "short: nnftc"]
    assert calls and all(total == 100 for _, total in calls)  # 0.01 s at 0.1 ms


def test_table_says_why_its_magnitudes_differ_and_where_that_is_documented():
    row = {"controller": "nnftc", "joint": 1, "status": "ok", "iae": 0.052, "itae": 0.1,
           "isv": 60.0, "iae_sum": 52.0, "itae_sum": 119.0, "isv_sum": 6e4, "paper_iae": 4.3674,
           "paper_itae": 0.9415, "paper_isv_1e4": 1.958}
    text = paper.table1_markdown([row])
    table, note = text.rstrip("\n").split("\n\n")
    assert len(table.splitlines()) == 3 and "\n" not in note  # the table, then one line
    assert "eqs. (48)–(50)" in note and "docs/reproduction.md" in note
    section = note.split('"')[1]
    reproduction = (Path(__file__).resolve().parents[1] / "docs" / "reproduction.md").read_text()
    assert f"**{section}.**" in reproduction  # the section it names is there
