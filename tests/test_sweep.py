"""ftnn sweep: the plan, the engines (process pool and Dask give the same metrics, in any order),
the batched lockstep runs (equal to single runs to round-off), the tables and the command.

Tolerance of batched against single runs: the two differ only in the order of floating-point
operations (RNEA for M0 a + C0 q̇ + G0 instead of CRBA·a + NLE, ABA on unit torques for (M + h Fv)⁻¹
instead of computeMinverse, a batched hypot), so every metric agrees to a relative 1e-9 and the
error signal to 1e-12 rad.
"""

import json
import math

import numpy as np
import pytest

from ftnn import paper
from ftnn.cli import main
from ftnn.controllers import CONTROLLERS
from ftnn.errors import EngineUnavailableError, ParameterError, SimulationDiverged
from ftnn.kernels import plant as plant_kernels
from ftnn.plants import PinocchioBatch
from ftnn.scenario import Scenario, build, simulate_setup
from ftnn.simulation import DivergenceLimits, simulate, simulate_batch
from ftnn.sweep import METRICS, jobs, map_jobs, plan, run_job, summarize, with_amplitude
from ftnn.sweep.runs import Job, lockstep_obstacle, run_single, trace_metrics

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

#: Relative agreement of a batched run's metrics with the same run alone, and of its error [rad].
METRIC_RTOL, ERROR_ATOL = 1e-9, 1e-12


def small_bases():
    """Two controllers on the two-link arm at 1 kHz, 0.05 s: runs of a few ms each."""
    base = Scenario(robot="two_link_planar", duration=0.05, control_dt=1e-3,
                    disturbance={"type": "sine", "amplitude": 0.1})
    return {"computed-torque": base, "fidc": base.replace(controller="fidc")}


def comparable(rows):
    """The rows without what legitimately differs between engines (wall and CPU time)."""
    return [{k: v for k, v in r.items() if k not in ("wall_s", "cpu_s")} for r in rows]


def test_plan_covers_every_combination_seeded_by_its_own_parameters():
    runs = plan(small_bases(), seeds=3, levels=[0.0, 0.2], amplitudes=[0.1, 0.5])
    assert len(runs) == 2 * 2 * 2 * 3
    assert [r.index for r in runs] == list(range(24))
    keys = {(r.label, r.perturb, r.amplitude, r.seed) for r in runs}
    assert len(keys) == 24
    r = runs[-1]
    assert (r.scenario.perturb, r.scenario.seed, r.scenario.disturbance["amplitude"]) == (
        0.2, 2, 0.5)
    # the same seed perturbs the same way whatever the controller: one nominal model per seed
    a = build(runs[3].scenario).nominal_model  # computed-torque, level 0, amplitude 0.5, seed 0
    b = build(runs[15].scenario).nominal_model  # fidc, the same
    assert a.inertias[1].mass == b.inertias[1].mass


def test_plan_errors_name_the_value():
    with pytest.raises(ParameterError, match=r"seeds must be an integer ≥ 1, got 0"):
        plan(small_bases(), seeds=0, levels=[0.1])
    with pytest.raises(ParameterError, match=r"\[0, 1\), got 1.5"):
        plan(small_bases(), seeds=1, levels=[1.5])
    with pytest.raises(ParameterError, match="needs a disturbance"):
        with_amplitude(Scenario(), 0.3)
    noise = with_amplitude(Scenario(disturbance={"type": "noise"}), 0.3)
    assert noise.disturbance["std"] == 0.3


def test_process_pool_and_dask_give_identical_metrics_in_any_order():
    specs = plan(small_bases(), seeds=2, levels=[0.0, 0.3])
    work = jobs(specs, workers=2)
    assert [len(j.specs) for j in work] == [4, 4]  # one batch per label, one per worker
    assert [len(j.specs) for j in jobs(specs, workers=3, max_batch=3)] == [2, 2, 2, 2]
    on_pool = [r for part in map_jobs(run_job, work, "process", workers=2) for r in part]
    on_dask = [r for part in map_jobs(run_job, work[::-1], "dask", workers=2) for r in part]
    on_dask.sort(key=lambda r: r["index"])
    assert comparable(on_pool) == comparable(on_dask)
    assert all(r["status"] == "ok" and r["mode"] == "batched" for r in on_pool)
    perturbed = [r["rms_error"] for r in on_pool if r["perturb"] > 0]
    assert len(set(perturbed)) == len(perturbed)  # each seed its own nominal model
    exact = [(r["controller"], r["rms_error"]) for r in on_pool if r["perturb"] == 0]
    assert len(set(exact)) == 2  # at level 0 the seed changes nothing (no noise)


def test_dask_missing_names_the_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(EngineUnavailableError, match=r"ftnn\[dask\]"):
        map_jobs(abs, [1, 2], "dask")
    with pytest.raises(ParameterError, match=r"unknown sweep engine .threads.; valid: \[.dask., .process.\]"):
        map_jobs(abs, [1], "threads")


def _batch(setups, limits=None):
    s0 = setups[0].scenario
    return simulate_batch([s.plant for s in setups], [s.controller for s in setups],
                          setups[0].reference, s0.duration, control_dt=s0.control_dt,
                          physics_dt=s0.physics_dt, q0=np.stack([s.q0 for s in setups]),
                          v0=np.stack([s.v0 for s in setups]),
                          **({} if limits is None else {"limits": limits}))


def _compare(scenarios, vectorised=True):
    setups = [build(s) for s in scenarios]
    assert lockstep_obstacle(setups) is None
    controller_type = type(setups[0].controller)
    form = type(controller_type.batch([s.controller for s in setups]))
    assert (form is controller_type.vectorised) == vectorised, form
    traces = _batch(setups)
    for s, out in zip(scenarios, traces):
        single = simulate_setup(build(s))
        assert out.status == "ok"
        np.testing.assert_allclose(out.error, single.error, rtol=0, atol=ERROR_ATOL)
        got, want = trace_metrics(out), trace_metrics(single)
        for name in METRICS:
            assert got[name] == pytest.approx(want[name], rel=METRIC_RTOL), name


@pytest.mark.parametrize("label", ["nnftc", "fidc", "nnftc-state"])
def test_batched_runs_equal_single_runs_on_the_paper_arm(label, monkeypatch):
    """The paper's scenario (Coulomb friction, sine disturbance, 10 kHz) through a velocity
    reversal at t = 0.25 s, where joints stick: the per-run box solve is exercised too."""
    stuck = []
    rows = plant_kernels.friction_rows

    def counting(*args):
        out = rows(*args)
        stuck.append(bool((out[:, 1] == 0.0).any()))  # a joint held at exactly v = 0
        return out

    monkeypatch.setattr(plant_kernels, "friction_rows", counting)
    scenarios = [paper.scenario(label, duration=0.3, perturb=level, seed=seed,
                                disturbance={"type": "sine", "amplitude": amp, "omega": 10.0})
                 for level, seed, amp in ((0.0, 0, 0.2), (0.3, 1, 0.5), (0.3, 2, 0.0))]
    _compare(scenarios)
    assert any(stuck), "no run stuck: the sticking branch was not compared"


@pytest.mark.parametrize("controller, friction", [
    ("computed-torque", {}),  # the URDF's: viscous only (one damped ABA per step)
    ("nnftc", {"friction": "explicit", "viscous": 0.2, "coulomb": 0.5}),
])
def test_batched_runs_equal_single_runs_on_the_panda(controller, friction):
    """Seven joints, the default per-joint network, with and without Coulomb friction, 1 kHz."""
    base = Scenario(robot="panda", controller=controller, duration=0.1, saturate=True,
                    **friction)
    _compare([base.replace(perturb=0.2, seed=s) for s in range(3)])


def test_batched_runs_of_per_joint_networks_on_the_error_input():
    """The compiled batched law forms [e; ė] per run, as a single run does."""
    base = Scenario(robot="panda", controller="nnftc", controller_params={"input": "error"},
                    duration=0.1, friction="explicit", viscous=0.2, coulomb=0.5)
    _compare([base.replace(perturb=0.2, seed=s) for s in range(3)])


# perturb 0.2 of this one-link fixture moves its centre of mass so that M0 = 11-13 M: beyond the
# tuning rule's sampled margin at 1 kHz, which the scenario says before the run (issue 30); the
# test is about the batched arrays' shapes over 50 ms
@pytest.mark.filterwarnings("ignore::ftnn.errors.SampledLoopWarning")
def test_batched_runs_of_a_one_joint_arm():
    """One joint: Pinocchio's batched ABA hands back 1-D arrays (once broadcast to (B, B))."""
    from pathlib import Path

    urdf = str(Path(__file__).parent / "fixtures" / "mimic_gripper.urdf")
    base = Scenario(robot=urdf, lock=["joint2", "joint3"], controller="nnftc", duration=0.05)
    _compare([base.replace(perturb=0.2, seed=s) for s in range(2)])


def test_batched_divergence_at_the_same_time_as_single_runs(monkeypatch):
    limits = DivergenceLimits(velocity=3.0)  # the reference reaches 2π rad/s at t = 0
    scenarios = [paper.scenario("fidc", duration=0.2, perturb=0.2, seed=s) for s in range(2)]
    outcomes = _batch([build(s) for s in scenarios], limits)
    for s, out in zip(scenarios, outcomes):
        setup = build(s)
        with pytest.raises(SimulationDiverged) as exc:
            simulate(setup.plant, setup.controller, setup.reference, s.duration,
                     control_dt=s.control_dt, physics_dt=s.physics_dt, q0=setup.q0, v0=setup.v0,
                     limits=limits)
        assert out.status == "diverged"
        assert out.divergence.time == pytest.approx(exc.value.time, abs=1e-12)
        mine, alone = out.divergence, exc.value.divergence  # the same record, to round-off
        assert (mine.joint, mine.quantity) == (alone.joint, alone.quantity)
        assert mine.value == pytest.approx(alone.value, rel=METRIC_RTOL)


@pytest.mark.parametrize("controller", sorted(CONTROLLERS))
def test_every_controller_runs_in_lockstep_equal_to_single_runs(controller):
    """All six controllers batch: their vectorised form where they have one, else stacked
    (each computing its own run) over the lockstep plant; rows equal single runs to round-off."""
    base = Scenario(robot="two_link_planar", controller=controller, duration=0.05,
                    friction="explicit", viscous=0.1, coulomb=0.2,
                    disturbance={"type": "sine", "amplitude": 0.3})
    specs = plan({controller: base}, seeds=2, levels=[0.1])
    rows = run_job(Job(specs=tuple(specs)))
    assert [r["mode"] for r in rows] == ["batched", "batched"]
    for r, spec in zip(rows, specs):
        alone = run_single(spec)
        for k in METRICS:
            assert r[k] == pytest.approx(alone[k], rel=METRIC_RTOL), (controller, k)


def test_the_pinocchio_plant_batches_with_abas_over_the_batch():
    setups = [build(Scenario(robot="two_link_planar", perturb=0.1, seed=s)) for s in range(2)]
    assert isinstance(type(setups[0].plant).batch([s.plant for s in setups]), PinocchioBatch)


def test_summary_mean_spread_and_worst_by_hand():
    rows = [{"controller": "a", "perturb": 0.1, "amplitude": None, "status": s,
             **dict.fromkeys(METRICS, x)} for s, x in (("ok", 1.0), ("ok", 3.0),
                                                          ("diverged", math.nan))]
    (entry,) = summarize(rows)
    assert (entry["runs"], entry["diverged"]) == (3, 1)
    assert (entry["rms_error_mean"], entry["rms_error_std"], entry["rms_error_worst"]) == (
        2.0, 1.0, 3.0)


def test_cli_sweep_writes_tables_and_figure(tmp_path, capsys):
    out = tmp_path / "sw"
    status = main(["sweep", "--robot", "two_link_planar", "--controllers", "computed-torque,fidc",
                   "--seeds", "2", "--perturb", "0,0.2", "--duration", "0.05", "--control-dt",
                   "0.001", "--disturbance", "sine", "--disturbance-amplitude", "0.1,0.4",
                   "--workers", "1", "--no-bare", "--json", "--out", str(out)])
    assert status == 0
    meta = json.loads(capsys.readouterr().out)
    assert meta["runs"] == 16 and len(meta["summary"]) == 8
    assert meta["modes"] == {"batched": 16}
    table = (out / "runs.csv").read_text().splitlines()
    assert len(table) == 17 and table[0].startswith("index,controller,perturb,amplitude [N·m],seed")
    assert "rms_error [rad]" in table[0].split(",") and "isv [N²m²s]" in table[0].split(",")
    saved = json.loads((out / "sweep.json").read_text())
    assert [r["index"] for r in saved["runs"]] == list(range(16))
    assert (out / "robustness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, message", [
    (["--seed", "3"], "use --seeds N"),
    (["--disturbance-amplitude", "0.1"], "needs a disturbance"),
    (["--perturb", "0,x"], "--perturb expects comma-separated numbers"),
    (["--paper", "--robot", "panda"], "--paper fixes the scenario; it cannot be combined with "
                                      "--robot"),
])
def test_cli_sweep_errors_are_one_line(argv, message, tmp_path, capsys):
    status = main(["sweep", "--robot", "two_link_planar", "--controllers", "computed-torque",
                   "--seeds", "1", "--duration", "0.01", "--out", str(tmp_path), *argv])
    err = capsys.readouterr().err
    assert status == 2 and message in err and err.count("\n") == 1


def test_dask_scheduler_address_gives_the_same_rows():
    """``--dask ADDRESS``: a running scheduler (here an in-process cluster of threads)."""
    from dask.distributed import LocalCluster

    specs = plan(small_bases(), seeds=1, levels=[0.2])
    work = jobs(specs, workers=1)
    local = [r for part in map_jobs(run_job, work, "process", workers=1) for r in part]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        remote = [r for part in map_jobs(run_job, work, "dask", address=cluster.scheduler_address)
                  for r in part]
    assert comparable(local) == comparable(remote)
    with pytest.raises(ParameterError, match="needs engine 'dask'"):
        map_jobs(run_job, work, "process", address=cluster.scheduler_address)


def test_cli_save_runs_writes_complete_results_run_alone(tmp_path, capsys):
    from ftnn.simulation import SimulationResult

    out = tmp_path / "sw"
    status = main(["sweep", "--robot", "two_link_planar", "--controllers", "computed-torque",
                   "--seeds", "2", "--perturb", "0.1", "--duration", "0.02", "--control-dt",
                   "0.001", "--workers", "1", "--no-bare", "--save-runs", "--out", str(out)])
    assert status == 0
    text = capsys.readouterr().out
    assert ("runs: 2 run one at a time (why: --save-runs writes each run's full result)"
            in text)
    assert "sweep of two_link_planar: 2 runs (1 controller × 1 level × the scenario's " \
           "disturbance × 2 seeds), 0.02 s each, engine process with 1 worker" in text
    saved = sorted((out / "runs").glob("run*.npz"))
    assert [p.name for p in saved] == ["run00000.npz", "run00001.npz"]
    result = SimulationResult.load(saved[1])
    row = json.loads((out / "sweep.json").read_text())["runs"][1]
    assert row["rms_error"] == pytest.approx(trace_metrics(result)["rms_error"], rel=1e-15)


@pytest.mark.parametrize("engine", ["process", "dask"])
def test_progress_counts_every_control_step_once(engine):
    """The progress callback ends at the sweep's total control steps, never goes back, and on the
    process pool hears from the workers while their jobs run (not only when a job ends)."""
    from ftnn.sweep import run_sweep

    bases = {name: s.replace(duration=0.6) for name, s in small_bases().items()}
    seen: list[tuple[int, int]] = []
    result = run_sweep(bases, 2, [0.0, 0.2], engine=engine, workers=2,
                       progress=lambda done, total: seen.append((done, total)))
    total = 2 * 2 * 2 * 600  # controllers × levels × seeds × control steps
    assert len(result.rows) == 8 and seen[0] == (0, total) and seen[-1] == (total, total)
    assert all(t == total for _, t in seen)
    assert all(a[0] <= b[0] for a, b in zip(seen, seen[1:]))
    jobs_ = len(jobs(plan(bases, 2, [0.0, 0.2]), workers=2))
    if engine == "process":
        assert len(seen) > 1 + jobs_  # reports every 256 steps within a job
    else:
        assert len(seen) == 1 + jobs_  # one report per completed job


def test_a_failing_progress_callback_stops_the_sweep_with_its_error():
    """The listener keeps draining the workers' reports (else they block on a full pipe), and the
    callback's error is raised once the pool is done, instead of a hang."""
    from ftnn.sweep import run_sweep

    def progress(done, total):
        if done:
            raise RuntimeError("bar broke")

    with pytest.raises(RuntimeError, match="bar broke"):
        run_sweep(small_bases(), 2, [0.0], engine="process", workers=2, progress=progress)


def test_sensors_are_not_batched():
    """A batched sweep would feed the law the true state: runs with a sensor model run alone."""
    base = Scenario(robot="two_link_planar", controller="nnftc", duration=0.05,
                    sensors={"encoder_resolution": 1e-3, "velocity": "difference"})
    setups = [build(base.replace(perturb=0.2, seed=s)) for s in range(2)]
    assert "sensors" in lockstep_obstacle(setups)
