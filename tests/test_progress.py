"""Progress: the simulation's callback hook and the bars (silent unless a terminal is watching)."""

import io

import pytest

from ftnn import progress
from ftnn.scenario import Scenario, build, simulate_setup
from ftnn.simulation import PROGRESS_EVERY

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_simulate_reports_progress_every_n_steps():
    calls = []
    setup = build(Scenario(robot="two_link_planar", duration=0.6, controller="pd-gravity"))
    result = simulate_setup(setup, progress=lambda done, total: calls.append((done, total)))
    assert result.steps == 600 and PROGRESS_EVERY == 256
    assert calls == [(0, 600), (256, 600), (512, 600)]


def test_bars_only_for_a_terminal_and_not_for_json(monkeypatch):
    assert not progress.wanted(False, io.StringIO())  # a pipe or a file: silent
    assert not progress.wanted(True, _Terminal())  # --json: silent
    assert progress.wanted(False, _Terminal())
    assert progress.Bars(False).task("run") is None  # nothing for the loop to call
    term = _Terminal()
    monkeypatch.setattr("sys.stderr", term)
    with progress.Bars(True) as bars:
        update = bars.task("nnftc")
        for k in range(0, 1001, 250):
            update(k, 1000)
    assert "nnftc: 0step" in term.getvalue()  # shown on stderr, counting control steps
