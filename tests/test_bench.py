"""``ftnn bench``: structure and sanity of its output (never absolute timings)."""

import json

import numpy as np
import pytest

from ftnn.bench import bare_loop, bare_scenario, bench_scenario, format_bench, interleaved, run_bench
from ftnn.bench.suite import (
    ACCELERATIONS,
    DIAGNOSTICS,
    NNFTC_LOOP,
    PAPER_NET,
    PINOCCHIO,
    PUT,
    QUICK,
    REFERENCE,
    REST,
    bench_settings,
    decimated_loop,
)
from ftnn.cli import main
from ftnn.controllers import CONTROLLERS
from ftnn.errors import ParameterError
from ftnn.scenario import build, simulate_setup

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")


@pytest.fixture(scope="module")
def quick():
    return run_bench(**QUICK)


def test_quick_bench_has_every_row(quick):
    names = [r.name for r in quick.steps]
    controllers = sorted(CONTROLLERS)
    at = controllers.index("nnftc") + 1
    assert names == [PINOCCHIO, *controllers[:at], DIAGNOSTICS, *controllers[at:], PAPER_NET]
    assert {r.robot for r in quick.steps} == {"two_link_planar"} and quick.steps[0].nv == 2
    for r in (*quick.steps, *quick.nodes):
        assert 0 < r.p10_us <= r.median_us <= r.p90_us
    nnftc = quick.step("two_link_planar", "nnftc")
    assert nnftc.nodes == 2 * 25 and quick.step("two_link_planar", PAPER_NET).nodes == 5
    assert [r.nodes for r in quick.nodes] == [0, 2 * 9]  # Pinocchio's row, then 3 x 3 per joint
    assert quick.step("two_link_planar", "computed-torque").nodes == 0


def test_quick_bench_loops_are_sane(quick):
    row = quick.loop("two_link_planar")
    assert row.repeats == 1 and row.duration == QUICK["duration"]
    assert row.bare > 0 and all(x > 0 for x in row.loops.values())
    assert all(r > 0 and np.isfinite(r) for r in row.ratios.values())
    # the bare loop and simulate() with computed-torque on the same frictionless plant: same physics
    assert row.final_error["bare"] == pytest.approx(
        row.final_error["computed-torque, no friction (simulate)"], rel=1e-12, abs=1e-15)
    assert row.final_error["nnftc, friction + disturbance (simulate)"] < 0.1  # it tracks
    # the run logged every 10th instant is the same run (its last instant is logged)
    assert row.final_error[decimated_loop(10)] == row.final_error[NNFTC_LOOP]
    assert quick.machine["cores"] >= 1 and quick.machine["pinocchio"].startswith("4.")


def test_parts_of_a_loop_step(quick):
    names = [r.name for r in quick.parts]
    assert names[:8] == [REFERENCE, "controller.compute", "controller.diagnostics", PUT,
                         "divergence checks (τ; q and v)", ACCELERATIONS,
                         "plant.step (RK4 + implicit friction)", REST]
    part = {r.name: r.median_us for r in quick.parts}
    assert PINOCCHIO in names and all(r.median_us > 0 for r in quick.parts if r.name != REST)
    # the rest is the loop's µs per step (its row in the same run) less what the parts made
    loop_us = 1e6 * quick.loop("two_link_planar").loops[NNFTC_LOOP] * 1e-3
    made = sum(part[n] for n in names[:7] if n != "controller.diagnostics")
    assert part[REST] == pytest.approx(loop_us - made, rel=1e-9, abs=1e-9)
    # a step makes four ABA calls and more: never cheaper than one (medians of the same run)
    assert part["plant.step (RK4 + implicit friction)"] > part["one pin.aba"]


def test_bare_loop_is_computed_torque_physics():
    setup = build(bare_scenario(bench_scenario("two_link_planar", "computed-torque", 0.2)))
    e, wall = bare_loop(setup)
    result = simulate_setup(setup)
    np.testing.assert_allclose(e, result.error[-1], rtol=0, atol=1e-12)
    assert wall > 0 and np.abs(e).max() > 1e-6  # a real error (q(0) is 0.1 rad off), matched


def test_the_bench_plant_has_friction_and_disturbance():
    plant = build(bench_scenario("two_link_planar", "nnftc", 0.1)).plant
    np.testing.assert_array_equal(plant.friction.viscous, 0.1)
    np.testing.assert_array_equal(plant.friction.coulomb, 0.3)
    assert plant.disturbance(np.pi / 20) == pytest.approx(0.5)  # 0.5 sin(10 t) at 10 t = π/2
    bare = build(bare_scenario(bench_scenario("two_link_planar", "nnftc", 0.1))).plant
    assert not bare.friction.has_coulomb and not np.any(bare.friction.viscous)


def test_interleaved_times_each_call_in_turn():
    order = []
    times = interleaved([lambda k: order.append(("a", k)), lambda k: order.append(("b", k))], 2)
    assert order == [("a", 0), ("b", 0), ("a", 1), ("b", 1)] and times.shape == (2, 2)
    assert (times >= 0).all()


def test_settings_and_bad_values():
    assert bench_settings(False, calls=None) == {}
    assert bench_settings(True, calls=7)["calls"] == 7
    assert bench_settings(True, robots=["panda"])["main_robot"] == "panda"
    with pytest.raises(ParameterError, match="calls must be an integer ≥ 1, got 0"):
        run_bench(calls=0)
    with pytest.raises(ParameterError, match="repeats must be an integer ≥ 1, got 1.5"):
        run_bench(repeats=1.5)


def test_steps_only():
    result = run_bench(**{**QUICK, "nodes": ()}, loops=False)
    assert result.loops == () and result.nodes == () and len(result.steps) == 9
    assert "closed loop" not in format_bench(result)


def test_format_names_every_table(quick):
    text = format_bench(quick)
    for part in ("control step [µs]", "closed loop [wall s per simulated s]", "bare loop",
                 "NNFTC control step against RBF nodes", "pinocchio 4."):
        assert part in text


def test_cli_bench_quick_json(capsys):
    assert main(["bench", "--quick", "--json", "--nodes", ""]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["settings"]["calls"] == QUICK["calls"] and out["nodes"] == []
    assert out["loops"][0]["robot"] == "two_link_planar" and len(out["steps"]) == 9
    assert main(["bench", "--nodes", "3,x"]) == 2
    assert "--nodes takes comma-separated integers, got '3,x'" in capsys.readouterr().err


def test_progress_between_robots():
    seen = []
    run_bench(**{**QUICK, "robots": ("two_link_planar", "ur5"), "nodes": ()}, loops=False,
              progress=lambda done, total: seen.append((done, total)))
    assert seen == [(0, 2), (1, 2), (2, 2)]


def test_the_compiled_hot_path_keeps_its_ratios_on_the_panda():
    """Issue 11 item 2 and issue 9, as ratios in one run (never absolute times): NNFTC's control
    step within a few times Pinocchio's own two calls, its whole loop within 2× the bare loop.
    Measured on an idle machine: 2.7× and 1.2–1.4× (NumPy's law and plant before: 11.7× and
    3.7×); the bounds leave room for a loaded CI machine, not for losing the kernels.
    """
    result = run_bench(robots=("panda",), calls=600, duration=0.3, repeats=3, nodes=())
    step = result.step("panda", "nnftc").median_us
    assert step < 5.0 * result.step("panda", PINOCCHIO).median_us
    assert result.loop("panda").ratios["nnftc, friction + disturbance (simulate)"] < 2.0
