"""Ctrl-C and SIGTERM on ``ftnn run`` and ``ftnn compare``: no traceback, exit 130 / 143, the
steps computed so far kept (``--save`` writes them, status ``interrupted``, and they load), and
``--json`` one object with status ``interrupted``.

The signals are raised in-process at a known step (from the progress callback), so the steps
kept are known exactly and compared with an uninterrupted run; one test sends a real SIGINT to
a subprocess.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import ftnn.cli.compare
import ftnn.cli.run
import ftnn.scenario
from ftnn.cli.main import main
from ftnn.errors import SimulationInterrupted
from ftnn.scenario import Scenario, build, simulate_setup
from ftnn.simulation import SimulationResult
from ftnn.simulation.loop import PROGRESS_EVERY

ROOT = Path(__file__).resolve().parents[1]
RUN = ["--robot", "two_link_planar", "--controller", "pd-gravity", "--duration", "2", "--saturate"]
#: The same run as a scenario (saturated: the effort-limit warning would fail the tests).
SCENARIO = Scenario(robot="two_link_planar", controller="pd-gravity", duration=2.0, saturate=True)


def test_simulate_stops_when_asked_keeping_the_samples_before(tmp_path):
    s = SCENARIO
    full = simulate_setup(build(s))
    asked = []

    def stop():
        asked.append(len(asked))
        return len(asked) == 3  # the third question, at k = 2 * PROGRESS_EVERY

    with pytest.raises(SimulationInterrupted) as info:
        simulate_setup(build(s), stop=stop)
    part = info.value.result
    k = 2 * PROGRESS_EVERY
    assert len(asked) == 3 and part.steps == k and part.status == "interrupted"
    assert part.message == f"interrupted at t = {k * s.control_dt:.4f} s"
    assert isinstance(info.value, KeyboardInterrupt)
    for name in ("t", "q", "v", "a", "tau", "tau_applied", "error"):
        np.testing.assert_array_equal(getattr(part, name), getattr(full, name)[:k + 1])
    assert part.provenance["robot_source"] == "two_link_planar"  # replay can rebuild it
    loaded = SimulationResult.load(part.save(tmp_path / "part.npz"))
    assert (loaded.status, loaded.steps, loaded.message) == ("interrupted", k, part.message)
    np.testing.assert_array_equal(loaded.q, part.q)


class _SignalAt:
    """Progress bars that raise ``signum`` in-process when ``label``'s run reaches ``step``."""

    def __init__(self, signum: int, step: int, label: str | None = None) -> None:
        self.signum, self.step, self.label = signum, step, label

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def task(self, label, unit="step"):
        def update(done, total):
            if done >= self.step and (self.label in (None, label)):
                self.step = 10**12  # once
                signal.raise_signal(self.signum)
        return update


@pytest.mark.parametrize(("signum", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_run_keeps_the_steps_saves_them_and_says_so_in_json(tmp_path, capsys, monkeypatch,
                                                            signum, status):
    k = 3 * PROGRESS_EVERY
    monkeypatch.setattr(ftnn.cli.run, "bars", lambda args: _SignalAt(signum, k))
    saved = tmp_path / "part.npz"
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    assert main(["run", *RUN, "--save", str(saved), "--json"]) == status
    assert {s: signal.getsignal(s) for s in before} == before  # the handlers are put back
    cap = capsys.readouterr()
    out = json.loads(cap.out)  # one object
    name = signal.Signals(signum).name
    assert out["status"] == "interrupted" and out["signal"] == name
    assert (out["steps"], out["saved"], out["controller"]) == (k, str(saved), "pd-gravity")
    assert out["duration"] == pytest.approx(k * 1e-3)
    assert cap.err.splitlines() == [
        f"ftnn: wrote {saved} (status interrupted)",
        f"ftnn: run interrupted by {name} at t = {k * 1e-3:g} s of 2 s ({k} control steps)"]
    loaded = SimulationResult.load(saved)
    full = simulate_setup(build(SCENARIO))
    assert loaded.status == "interrupted" and loaded.steps == k
    np.testing.assert_array_equal(loaded.q, full.q[:k + 1])


def test_run_interrupted_while_loading_has_nothing_to_keep(tmp_path, capsys, monkeypatch):
    real = ftnn.scenario.build

    def build_then_ctrl_c(s):
        signal.raise_signal(signal.SIGINT)
        return real(s)

    monkeypatch.setattr(ftnn.scenario, "build", build_then_ctrl_c)
    saved = tmp_path / "none.npz"
    assert main(["run", *RUN, "--save", str(saved), "--json"]) == 130
    cap = capsys.readouterr()
    assert json.loads(cap.out) == {"status": "interrupted", "signal": "SIGINT", "steps": 0,
                                   "saved": None, "warnings": []}
    assert cap.err == "ftnn: run interrupted by SIGINT\n" and not saved.exists()


def test_compare_keeps_the_rows_so_far_and_names_those_not_run(capsys, monkeypatch):
    k = 2 * PROGRESS_EVERY
    monkeypatch.setattr(ftnn.cli.compare, "bars",
                        lambda args: _SignalAt(signal.SIGINT, k, label="computed-torque"))
    argv = ["compare", "--robot", "two_link_planar", "--duration", "1", "--controllers",
            "pd-gravity,computed-torque,fidc", "--saturate"]
    assert main([*argv, "--json"]) == 130
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert (out["status"], out["signal"], out["not_run"]) == ("interrupted", "SIGINT", ["fidc"])
    assert [r["controller"] for r in out["controllers"]] == ["pd-gravity", "computed-torque"]
    assert out["controllers"][0]["status"] == "ok"
    assert out["controllers"][1]["status"] == f"interrupted at t = {k * 1e-3:.3f} s"
    assert cap.err == ("ftnn: compare interrupted by SIGINT during computed-torque; not run: "
                       "fidc\n")
    monkeypatch.setattr(ftnn.cli.compare, "bars",
                        lambda args: _SignalAt(signal.SIGTERM, k, label="computed-torque"))
    assert main(argv) == 143
    cap = capsys.readouterr()
    assert "| computed-torque | interrupted at t = 0.512 s |" in cap.out
    assert "Traceback" not in cap.err


@pytest.mark.slow
def test_a_real_ctrl_c_leaves_a_file_that_loads(tmp_path):
    """A real SIGINT to ``ftnn run --save`` in a subprocess, once its loop has run a while
    (a run of 10 min of simulated time at 100 physics steps per period would take minutes).
    """
    saved = tmp_path / "part.npz"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    child = subprocess.Popen(
        [sys.executable, "-m", "ftnn", "run", "--robot", "two_link_planar", "--controller",
         "pd-gravity", "--duration", "600", "--physics-dt", "1e-5", "--saturate", "--save",
         str(saved)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(12)
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=120)
    assert child.returncode == 130 and "Traceback" not in err, err
    assert err.splitlines()[-1].startswith("ftnn: run interrupted by SIGINT")
    if "ftnn: wrote" in err:  # the loop had started (else it was still loading: steps 0)
        loaded = SimulationResult.load(saved)
        assert loaded.status == "interrupted" and 0 < loaded.steps < 600_000
