"""The command line of the user references: --reference, --reference-param, the task results."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from ftnn.analysis.report import COLUMNS, table_csv, table_markdown, table_rows
from ftnn.analysis.task_report import TASK_COLUMNS
from ftnn.cli import main
from ftnn.cli.references import parse_value, reference_spec
from ftnn.simulation import SimulationResult

LINE = ["--robot", "panda", "--duration", "1.2", "--reference", "line",
        "--reference-param", "end=[0.55, 0.05, 0.5]", "--reference-param", "duration=1.0"]


def test_values_are_read_as_toml_then_json_then_text() -> None:
    assert parse_value("0.05") == 0.05 and parse_value("[[0, 1], [2, 3]]") == [[0, 1], [2, 3]]
    assert parse_value("panda_hand") == "panda_hand" and parse_value('"x y"') == "x y"
    base = {"type": "circle", "radius": 0.1}
    assert reference_spec(base, None, ["period=2"]) == {"type": "circle", "radius": 0.1,
                                                        "period": 2}
    assert reference_spec(base, "line", ["end=[1, 0, 0]"]) == {"type": "line", "end": [1, 0, 0]}
    assert reference_spec(base, None, []) is None


def _task_cells(markdown: str, label: str) -> list[float]:
    """The three numbers [mm, mm, mrad] of ``label``'s row in the task section of ``markdown``."""
    section = markdown[markdown.index("Task space, frame panda_hand_tcp, after 0.6 s:"):]
    row = next(line for line in section.splitlines() if line.startswith(f"| {label} |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[:2] == [label, "panda_hand_tcp"], cells
    return [float(c) for c in cells[2:]]


def _in_mm(task: dict[str, float]) -> list[float]:
    return [1e3 * task[k] for k in ("position_error_rms", "position_error_max",
                                    "orientation_error_max")]


def _csv_task_row(path: Path, label: str) -> list[float]:
    """``label``'s task row of a ``table.csv`` [mm, mm, mrad], its joint columns empty."""
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    row = next(r for r in rows if r["controller"] == label and r["joint"].startswith("task"))
    assert row["joint"] == "task: panda_hand_tcp" and row["settle [s]"] == "0.6"
    assert all(row[h] == "" for h, _ in COLUMNS)  # no joint values on a task row
    assert all(all(r[h] == "" for h, _, _ in TASK_COLUMNS) for r in rows if r is not row
               and r["controller"] == label)  # and no task values on its joint rows
    return [float(row[h]) for h, _, _ in TASK_COLUMNS]


def test_run_reports_the_task_in_the_terminal_the_tables_and_json(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["run", *LINE, "--controller", "computed-torque", "--json", "--out",
                 str(tmp_path)]) == 0
    task = json.loads(capsys.readouterr().out)["metrics"]["task"]
    assert task["frame"] == "panda_hand_tcp" and task["settle_s"] == 0.6  # half of 1.2 s
    assert 0 <= task["position_error_rms"] <= task["position_error_max"] < 0.01  # metres
    assert np.isfinite(task["orientation_error_max"])
    mm = _in_mm(task)
    assert (tmp_path / "task.png").stat().st_size > 10_000 and (tmp_path / "task.md").is_file()
    # the files of the same run: table.md to its 4 digits, table.csv to round-off
    assert _task_cells((tmp_path / "table.md").read_text(), "computed-torque") == [
        float(f"{x:.4g}") for x in mm]
    assert _csv_task_row(tmp_path / "table.csv", "computed-torque") == pytest.approx(mm, rel=1e-12)
    # the terminal (a second run of the same scenario): the joint table, then the task section
    assert main(["run", *LINE, "--controller", "computed-torque"]) == 0
    out = capsys.readouterr().out
    assert out.index("panda_joint7") < out.index("Task space, frame panda_hand_tcp, after 0.6 s:")
    assert "RMS position error after settle [mm]" in out
    assert "max orientation error after settle [mrad]" in out
    assert _task_cells(out, "computed-torque") == pytest.approx(mm, rel=1e-3)


def test_compare_puts_the_task_rows_beside_the_joint_ones(capsys: pytest.CaptureFixture[str],
                                                          tmp_path: Path) -> None:
    assert main(["compare", *LINE, "--controllers", "ftc,computed-torque", "--json"]) == 0
    tasks = {r["controller"]: r["metrics"]["task"]
             for r in json.loads(capsys.readouterr().out)["controllers"]}
    assert main(["compare", *LINE, "--controllers", "ftc,computed-torque", "--out",
                 str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.index("| computed-torque | ok |") < out.index("Task space") < out.index(
        "Effective gains")
    md = (tmp_path / "table.md").read_text()
    assert md.index("| computed-torque | panda_joint7 |") < md.index("Task space")
    for label, task in tasks.items():
        mm = _in_mm(task)
        assert _task_cells(out, label) == pytest.approx(mm, rel=1e-3)
        assert _task_cells(md, label) == _task_cells(out, label)  # one run, one formatting
        assert _csv_task_row(tmp_path / "table.csv", label) == pytest.approx(mm, rel=1e-6)
    assert (tmp_path / "summary.md").read_text().strip() in out


def test_a_joint_space_run_has_no_task_rows(capsys: pytest.CaptureFixture[str],
                                            tmp_path: Path) -> None:
    npz = tmp_path / "run.npz"
    assert main(["run", "--robot", "two_link_planar", "--duration", "0.2", "--controller",
                 "computed-torque", "--save", str(npz), "--out", str(tmp_path)]) == 0
    assert "task" not in capsys.readouterr().out.lower()
    rows = table_rows({"computed-torque": SimulationResult.load(npz)}, 0.1)
    assert (tmp_path / "table.md").read_text() == table_markdown(rows)
    assert (tmp_path / "table.csv").read_text() == table_csv(rows)
    header = (tmp_path / "table.csv").read_text().splitlines()[0].split(",")
    assert header == ["controller", "joint", "settle [s]", *(h for h, _ in COLUMNS)]
    assert not (tmp_path / "task.md").exists()


@pytest.mark.parametrize(("argv", "words"), [
    (["--reference", "circle", "--reference-param", "frame=panda_hnd"], ["did you mean 'panda_hand'"]),
    (["--reference", "circle", "--reference-param", "radius"], ["KEY=VALUE"]),
    (["--reference", "pose", "--reference-param", "position=[3, 0, 0.5]", "--duration", "2.5"],
     ["out of reach"]),
    (["--reference", "circle", "--reference-param", "radius=0.1", "--reference-param", "period=4",
      "--duration", "5"],  # the 20 cm circle: beyond the reach, a start that solves it
     ["panda_joint4", "solved from the nearby start=[0, 0, 0, -1.97, 0, 1.8675, 0]"]),
    (["--reference", "file", "--reference-param", "path=missing.csv"], ["not found: missing.csv"]),
])
def test_bad_task_references_exit_2_with_one_line(capsys: pytest.CaptureFixture[str],
                                                  argv: list[str], words: list[str]) -> None:
    assert main(["run", "--robot", "panda", "--duration", "0.5", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]


def test_inspect_prints_a_frames_pose_at_home_and_json_carries_it(
        capsys: pytest.CaptureFixture[str]) -> None:
    import pinocchio as pin

    import ftnn

    assert main(["inspect", "ur10", "--frame", "tool0"]) == 0
    out = capsys.readouterr().out
    robot = ftnn.load_robot("ur10")
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(robot.home()))
    oMf = data.oMf[robot.model.getFrameId("tool0")]
    p = ", ".join(f"{x:.4f}" for x in oMf.translation)
    assert f"  position [m]: [{p}]" in out  # the UR10's stretched-out home: x ≈ 1.18 m
    assert "rpy [rad]:" in out and "rotation:" in out
    assert "singular here" in out and "start=[" in out  # the suggestion for its singular home
    assert main(["inspect", "ur10", "--frame", "tool0", "--json"]) == 0
    frame = json.loads(capsys.readouterr().out)["frame"]
    assert np.allclose(frame["position"], oMf.translation, atol=1e-15)
    assert np.allclose(frame["rotation"], oMf.rotation, atol=1e-15)
    assert np.allclose(pin.rpy.rpyToMatrix(*frame["rpy"]), oMf.rotation, atol=1e-12)
    assert frame["suggested_start"] is not None and frame["smallest_singular_value"] < 1e-12
    assert main(["inspect", "panda", "--frame", "panda_hand_tcp", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frame"]["suggested_start"] is None
    assert main(["inspect", "panda", "--frame", "panda_hnd"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean 'panda_hand'" in err[0]
