"""Task columns of a sweep (ftnn.sweep.runs.TASK_METRICS): in runs.csv, the summary and the JSON,
in m and rad, equal in a lockstep batch and in single runs, and to the run's own task errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from ftnn.cli import main
from ftnn.references.task_metrics import task_summary
from ftnn.scenario import Scenario, build, simulate_setup
from ftnn.sweep.runs import TASK_METRICS, Job, job_rows

pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

LINE = {"type": "line", "offset": [0.0, 0.05, -0.03], "duration": 0.3}


def _specs(n: int) -> tuple:
    from ftnn.sweep import plan

    base = Scenario(robot="panda", controller="computed-torque", duration=0.4, reference=LINE)
    return tuple(plan({"computed-torque": base}, levels=[0.3], seeds=n))


def test_task_columns_are_the_runs_own_task_errors_batched_or_alone() -> None:
    specs = _specs(2)
    batched, _ = job_rows(Job(specs=specs, batch=True))
    alone, _ = job_rows(Job(specs=specs, batch=False))
    assert [r["mode"] for r in batched] == ["batched"] * 2 and alone[0]["mode"] == "single"
    for b, a, spec in zip(batched, alone, specs):
        result = simulate_setup(build(spec.scenario))
        want = task_summary(result, settle=0.2)  # the sweep's window: half the 0.4 s run
        assert want is not None
        assert a["task_position_error_rms"] == pytest.approx(want["position_error_rms"], rel=1e-12)
        assert a["task_position_error_max"] == pytest.approx(want["position_error_max"], rel=1e-12)
        assert a["task_orientation_error_max"] == pytest.approx(want["orientation_error_max"],
                                                                rel=1e-12)
        for column in TASK_METRICS:  # the batch's, from q_ref + e: the same to round-off
            assert b[column] == pytest.approx(a[column], rel=1e-6, abs=1e-12), column
        assert 0 < a["task_position_error_rms"] <= a["task_position_error_max"] < 0.01


def test_cli_sweep_on_a_task_reference_writes_task_columns_in_m_and_rad(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sw"
    status = main(["sweep", "--robot", "panda", "--controllers", "computed-torque",
                   "--seeds", "2", "--perturb", "0.3", "--duration", "0.4", "--reference", "line",
                   "--reference-param", "offset=[0.0, 0.05, -0.03]", "--reference-param",
                   "duration=0.3", "--workers", "1", "--no-bare", "--json", "--out", str(out)])
    assert status == 0, capsys.readouterr().err
    meta = json.loads(capsys.readouterr().out)
    assert meta["units"]["task_position_error_rms"] == "m"
    assert meta["units"]["task_orientation_error_max"] == "rad"
    header = next(csv.reader((out / "runs.csv").open()))
    for column in ("task_position_error_rms [m]", "task_position_error_max [m]",
                   "task_orientation_error_max [rad]"):
        assert column in header, header
    summary = next(csv.reader((out / "summary.csv").open()))
    assert "task_position_error_rms_mean [m]" in summary
    entry = meta["summary"][0]
    runs = json.loads((out / "sweep.json").read_text())["runs"]
    values = [r["task_position_error_rms"] for r in runs]
    assert entry["task_position_error_rms_mean"] == pytest.approx(np.mean(values), rel=1e-12)
    assert entry["task_position_error_max_worst"] == pytest.approx(
        max(r["task_position_error_max"] for r in runs), rel=1e-12)


def test_a_joint_space_sweep_has_no_task_columns(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sw"
    assert main(["sweep", "--robot", "two_link_planar", "--controllers", "computed-torque",
                 "--seeds", "1", "--duration", "0.05", "--workers", "1", "--no-bare",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    assert not any(c.startswith("task_") for c in next(csv.reader((out / "runs.csv").open())))
