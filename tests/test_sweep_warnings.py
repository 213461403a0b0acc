"""A sweep says each kind of warning once, counted over all its runs: not once per worker, per
lockstep batch or per run, and never two on one line (the workers' warnings are collected in
their jobs and said by the parent: ftnn.sweep.runs.Said).

Fixture: tests/fixtures/sweepfix_slider.urdf, a slide (0 to 0.1 m, 5 N) and a hinge; the
waypoints below take the slide to 0.14 m, so every run is beyond a range (run with
--beyond-limits), passes it, and commands more than 5 N.
"""

import csv
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from ftnn.errors import BeyondLimitsWarning, EffortLimitWarning, PositionLimitWarning
from ftnn.scenario import Scenario
from ftnn.sweep import run_sweep

SLIDER = Path(__file__).parent / "fixtures" / "sweepfix_slider.urdf"
SEEDS = 4


def _scenario(tmp_path):
    path = tmp_path / "slider.toml"
    path.write_text(f'robot = "{SLIDER}"\nduration = 0.3\ncontroller = "pd-gravity"\n'
                    '[reference]\ntype = "waypoints"\ntimes = [0.0, 0.15, 0.3]\n'
                    'positions = [[0.05, 0.0], [0.14, 0.3], [0.05, 0.0]]\n')
    return path


def _said_once(lines):
    """The three warnings of the fixture's sweep, each on exactly one line, counted over all
    its runs."""
    beyond = [w for w in lines if "reference leaves joint 'slide' range: 0.14 m > upper limit "
              "0.1 m" in w]
    effort = [w for w in lines if "commanded beyond the URDF effort limit" in w]
    passed = [w for w in lines if "passed joint position limits" in w]
    assert len(beyond) == len(effort) == len(passed) == 1, lines
    assert beyond[0].endswith("(run anyway: beyond_limits)")
    assert effort[0].startswith(f"pd-gravity (in {SEEDS} of {SEEDS} runs; the worst of them per "
                                "joint) commanded beyond the URDF effort limit at 1 joint: slide ")
    assert passed[0].startswith(f"under pd-gravity, {SEEDS} of {SEEDS} runs passed joint position "
                                "limits")
    assert "'slide' up to " in passed[0] and f"in {SEEDS} runs)" in passed[0]
    return effort[0]


@pytest.mark.parametrize("mode", [[], ["--no-batch"]])
def test_a_sweep_on_two_workers_says_each_warning_once_for_all_runs(tmp_path, mode):
    out = tmp_path / "sweep"
    proc = subprocess.run(
        [sys.executable, "-m", "ftnn", "sweep", "--scenario", str(_scenario(tmp_path)),
         "--seeds", str(SEEDS), "--perturb", "0.1", "--controllers", "pd-gravity",
         "--workers", "2", "--beyond-limits", "--out", str(out), *mode],
        capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert all(line.count("ftnn: ") <= 1 for line in lines), lines  # never two on one line
    warned = [line.removeprefix("ftnn: warning: ") for line in lines
              if line.startswith("ftnn: warning: ")]
    effort = _said_once(warned)
    # the slide's peak is the worst run's (each run's own is in runs.csv)
    with open(out / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == SEEDS and {r["mode"] for r in rows} == {
        "single" if mode else "batched"}
    peak = float(re.search(r"slide ([0-9.]+) N", effort).group(1))
    assert peak == pytest.approx(max(float(r["max_torque_prismatic [N]"]) for r in rows), rel=1e-3)
    assert len({r["max_torque_prismatic [N]"] for r in rows}) == SEEDS  # the runs differ


def test_the_dask_engine_collects_them_too(tmp_path):
    pytest.importorskip("distributed")
    base = Scenario.from_toml(_scenario(tmp_path)).replace(beyond_limits=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run_sweep({"pd-gravity": base}, SEEDS, [0.1], engine="dask", workers=2)
    assert len(result.rows) == SEEDS
    ours = [w for w in caught if issubclass(w.category, (BeyondLimitsWarning, EffortLimitWarning,
                                                          PositionLimitWarning))]
    _said_once([str(w.message) for w in ours])
    assert [w.category for w in ours] == [BeyondLimitsWarning, EffortLimitWarning,
                                          PositionLimitWarning]
