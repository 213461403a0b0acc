"""The command line of the user references: --reference, --reference-param, the task results."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ftnn.cli import main
from ftnn.cli.references import parse_value, reference_spec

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


def test_run_reports_the_task_in_the_terminal_and_in_json(capsys: pytest.CaptureFixture[str],
                                                          tmp_path: Path) -> None:
    assert main(["run", *LINE, "--controller", "computed-torque", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "task (frame panda_hand_tcp, after" in out and " mm" in out
    assert (tmp_path / "task.png").stat().st_size > 10_000 and (tmp_path / "task.md").is_file()
    assert main(["run", *LINE, "--controller", "computed-torque", "--json"]) == 0
    task = json.loads(capsys.readouterr().out)["metrics"]["task"]
    assert task["frame"] == "panda_hand_tcp"
    assert 0 <= task["position_error_rms"] <= task["position_error_max"] < 0.01  # metres
    assert np.isfinite(task["orientation_error_max"])


def test_compare_puts_the_task_table_beside_the_joint_one(capsys: pytest.CaptureFixture[str]
                                                          ) -> None:
    assert main(["compare", *LINE, "--controllers", "ftc,computed-torque"]) == 0
    out = capsys.readouterr().out
    assert "Task space, frame panda_hand_tcp" in out
    assert "| ftc |" in out and "RMS position error [mm]" in out


@pytest.mark.parametrize(("argv", "words"), [
    (["--reference", "circle", "--reference-param", "frame=panda_hnd"], ["did you mean 'panda_hand'"]),
    (["--reference", "circle", "--reference-param", "radius"], ["KEY=VALUE"]),
    (["--reference", "pose", "--reference-param", "position=[3, 0, 0.5]", "--duration", "2.5"],
     ["out of reach"]),
    (["--reference", "file", "--reference-param", "path=missing.csv"], ["not found: missing.csv"]),
])
def test_bad_task_references_exit_2_with_one_line(capsys: pytest.CaptureFixture[str],
                                                  argv: list[str], words: list[str]) -> None:
    assert main(["run", "--robot", "panda", "--duration", "0.5", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]
