"""Decimated logging (``log_every``) and streamed runs: the recorder's running indices against a
hand computation, metrics that do not change with the logging period, saved and streamed files.
"""

import re

import numpy as np
import pytest

from ftnn.analysis import metrics
from ftnn.controllers import make_controller
from ftnn.controllers.nnftc import NNFTC
from ftnn.errors import ParameterError
from ftnn.model.friction import Friction
from ftnn.model.uncertainty import perturb
from ftnn.plants import PinocchioPlant
from ftnn.plants.disturbances import SinusoidalDisturbance
from ftnn.references.trajectories import Trajectory, TrajectoryPoint, default_reference
from ftnn.simulation import SimulationResult, recorder, simulate, simulate_batch
from ftnn.simulation.recorder import FIELDS, INDICES, MemorySink, Recorder

pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

#: Every per-joint index of a summary that sees every control instant (not the settling time
#: and residual ratio, which a decimated run takes from its logged rows).
EXACT = ("iae", "itae", "isv", "iae_sum", "itae_sum", "isv_sum", "rms_error", "max_error",
         "chattering", "max_torque")


def _run(robot, log_every=1, duration=2.0, **kw):
    nv = robot.nv
    plant = PinocchioPlant(robot.model, friction=Friction.create(nv, viscous=0.1, coulomb=0.3),
                           disturbance=SinusoidalDisturbance(amplitude=np.full(nv, 0.5), omega=10.0))
    ctrl = make_controller("nnftc", perturb(robot.model, 0.2, seed=0))
    ref = default_reference(robot.home(), robot.joint_range())
    q0 = robot.configuration(ref.evaluate(0.0)[0] + 0.1)
    return simulate(plant, ctrl, ref, duration, q0=q0, log_every=log_every, **kw)


@pytest.fixture(scope="module")
def runs(two_link):
    return {n: _run(two_link, n) for n in (1, 10, 100)}


def test_every_nth_instant_is_kept_exactly(runs):
    full = runs[1]
    for n in (10, 100):
        r = runs[n]
        assert r.log_every == n and r.log_dt == pytest.approx(n * 1e-3)
        assert r.steps == full.steps == 2000 and len(r.t) == 2000 // n + 1
        np.testing.assert_array_equal(r.t, full.t[::n])
        for name in ("q", "v", "a", "error", "tau", "tau_applied", "tau_friction",
                     "tau_disturbance"):
            np.testing.assert_array_equal(getattr(r, name), getattr(full, name)[::n], err_msg=name)
        for key, arr in full.diagnostics.items():
            np.testing.assert_array_equal(r.diagnostics[key], arr[::n], err_msg=key)
        assert set(r.indices) == set(INDICES)
    assert not full.indices  # every instant logged: the metrics read the arrays


def test_metrics_do_not_change_with_the_logging_period(runs):
    settle = metrics.settle_window(runs[1].duration)
    base = metrics.summary(runs[1], settle=settle)
    for n in (10, 100):
        m = metrics.summary(runs[n], settle=settle)
        for key in EXACT:
            np.testing.assert_allclose(m[key], base[key], rtol=1e-12, atol=0, err_msg=f"{key} N={n}")
        assert m["effort_excess"] == base["effort_excess"]
        # a window starting on a logged instant (0.5 s) is as exact
        np.testing.assert_allclose(metrics.rms_error(runs[n], 0.5), metrics.rms_error(runs[1], 0.5),
                                   rtol=1e-12)
        np.testing.assert_allclose(metrics.max_error(runs[n], 0.5), metrics.max_error(runs[1], 0.5),
                                   rtol=0)


def test_recorder_indices_by_hand(monkeypatch):
    """Chunks of 4 instants, every 3rd kept: each index row covers the instants since the
    previous kept one, across chunk boundaries.
    """
    monkeypatch.setattr(recorder, "CHUNK", 4)
    n, every, dt = 10, 3, 0.5
    rng = np.random.default_rng(1)
    e = rng.standard_normal((n, 2))
    tau, applied = rng.standard_normal((n, 2)) * 3, rng.standard_normal((n, 2))
    limit = np.array([1.0, np.inf])
    sink = MemorySink(4)
    rec = Recorder(n, every, dt, dict.fromkeys(FIELDS, (2,)), ("error",),
                   lambda q_ref, q: q - q_ref, sink, limit=limit)
    ref = rng.standard_normal((n, 2))  # q_ref, given a chunk at a time: e = q − q_ref
    for k in range(n):
        if k % rec.chunk == 0:
            block = ref[k:k + rec.chunk]
            rec.put_reference(block, 0 * block, 0 * block)
        rec.put(k, e[k] + ref[k], np.zeros(2), tau[k], applied[k])
    rec.reduce(n)
    out = sink.arrays()
    np.testing.assert_array_equal(out["t"], [0.0, 1.5, 3.0, 4.5])
    t = np.arange(n)[:, None] * dt
    var = np.abs(np.diff(tau, axis=0, prepend=tau[:1]))
    held = np.arange(n)[:, None] < n - 1
    for i, k in enumerate((0, 3, 6, 9)):
        lo = 0 if i == 0 else k - every + 1
        block = slice(lo, k + 1)
        expect = {"sum_abs_error": np.abs(e[block]).sum(0),
                  "sum_t_abs_error": (t[block] * np.abs(e[block])).sum(0),
                  "sum_error_sq": (e[block] ** 2).sum(0),
                  "sum_tau_applied_sq": (applied[block] ** 2).sum(0),
                  "sum_tau_variation": var[block].sum(0),
                  "sum_beyond_limit": ((np.abs(tau[block]) > limit) & held[block]).sum(0),
                  "max_abs_error": np.abs(e[block]).max(0),
                  "max_abs_tau_applied": np.abs(applied[block]).max(0),
                  "max_abs_tau": np.where(held[block], np.abs(tau[block]), 0).max(0)}
        for name, value in expect.items():
            np.testing.assert_allclose(out[f"index_{name}"][i], value, rtol=1e-14, err_msg=name)


def test_batch_traces_see_every_instant(two_link):
    ref = default_reference(two_link.home(), two_link.joint_range())
    q0 = np.stack([two_link.configuration(ref.evaluate(0.0)[0] + d) for d in (0.05, 0.1)])

    def traces(n):
        plants = [PinocchioPlant(two_link.model) for _ in range(2)]
        ctrls = [make_controller("computed-torque", perturb(two_link.model, 0.2, seed=s))
                 for s in range(2)]
        return simulate_batch(plants, ctrls, ref, 1.0, q0=q0, log_every=n)

    full, every = traces(1), traces(20)
    for a, b in zip(full, every):
        assert len(b.t) == 51 and b.steps == a.steps == 1000
        np.testing.assert_array_equal(b.error, a.error[::20])
        for f in (metrics.iae, metrics.itae, metrics.isv, metrics.chattering):
            np.testing.assert_allclose(f(b), f(a), rtol=1e-12)
        np.testing.assert_allclose(metrics.rms_error(b, 0.5), metrics.rms_error(a, 0.5), rtol=1e-12)


def test_log_every_is_checked(two_link):
    with pytest.raises(ParameterError, match=r"^log_every must be an integer ≥ 1, got 0$"):
        _run(two_link, 0, duration=0.01)
    msg = ("log_every = 3: the duration (0.01 s, 10 control periods) must be a whole number of "
           "logging periods (3 × 0.001 s = 0.003 s)")
    with pytest.raises(ParameterError, match=f"^{re.escape(msg)}$"):
        _run(two_link, 3, duration=0.01)


def test_a_decimated_run_saves_its_logging_period(runs, tmp_path):
    r = runs[10]
    back = SimulationResult.load(r.save(tmp_path / "run.npz"))
    assert back.log_every == 10 and set(back.indices) == set(INDICES)
    for key in EXACT:
        np.testing.assert_array_equal(metrics.summary(back)[key], metrics.summary(r)[key])
    assert "log_every=10" in repr(back)


def test_a_streamed_run_writes_its_file_as_it_goes(two_link, tmp_path):
    path = tmp_path / "run.npz"
    r = _run(two_link, 10, duration=1.0, stream=path)
    assert path.is_file() and not (tmp_path / "run.npz.partial").exists()
    back = SimulationResult.load(path)
    ref = _run(two_link, 10, duration=1.0)
    assert back.status == r.status == "ok"
    for name in ("t", "q", "a", "tau"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ref, name))
        np.testing.assert_array_equal(getattr(r, name), getattr(ref, name))
    np.testing.assert_array_equal(back.indices["sum_abs_error"], ref.indices["sum_abs_error"])


def test_an_interrupted_streamed_run_keeps_what_it_computed(two_link, tmp_path, monkeypatch):
    monkeypatch.setattr(recorder, "CHUNK", 100)
    path = tmp_path / "run.npz"

    def stop(k, total):
        if k >= 512:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _run(two_link, 10, duration=1.0, stream=path, progress=stop)
    assert not path.exists() and (tmp_path / "run.npz.partial").is_dir()
    back = SimulationResult.load(path)
    full = _run(two_link, 10, duration=1.0)
    assert back.status == "interrupted"
    assert len(back.t) == 50  # the five chunks of 100 instants reduced before instant 512
    assert back.message == "interrupted: the samples streamed up to t = 0.4900 s were kept"
    np.testing.assert_array_equal(back.q, full.q[:50])
    np.testing.assert_array_equal(back.indices["max_abs_error"], full.indices["max_abs_error"][:50])


def test_the_scenario_key_is_checked_and_reaches_the_run():
    from ftnn.scenario import build, simulate_setup
    from ftnn.scenario.record import Scenario

    with pytest.raises(ParameterError, match=r"^log_every must be an integer ≥ 1, got 2.5$"):
        Scenario(log_every=2.5)
    s = Scenario.from_dict({"robot": "two_link_planar", "duration": 0.1, "log_every": 20})
    r = simulate_setup(build(s))
    assert r.log_every == 20 and len(r.t) == 6


def test_a_run_too_big_for_memory_streams_to_its_save_file(tmp_path, monkeypatch):
    from ftnn.errors import LogTooLargeError
    from ftnn.scenario import build, simulate_setup
    from ftnn.scenario.record import Scenario
    from ftnn.simulation import loop

    monkeypatch.setattr(loop, "available_memory", lambda: 10**5)  # 0.1 MB
    s = Scenario(robot="two_link_planar", controller="pd-gravity", duration=1.0)
    with pytest.raises(LogTooLargeError, match=r"--log-every N, log_every; now 1\), stream the "
                                               r"run to its file \(--save FILE\.npz\)"):
        simulate_setup(build(s))
    path = tmp_path / "big.npz"
    r = simulate_setup(build(s), save=path)  # streamed: nothing of the log held in memory
    assert isinstance(r.q.base, np.memmap) and path.is_file()
    assert not (tmp_path / "big.npz.partial").exists()
    back = SimulationResult.load(path)
    assert len(back.t) == 1001 and back.provenance["scenario"] == r.provenance["scenario"]
    np.testing.assert_array_equal(back.q, r.q)


def test_a_diverged_streamed_run_is_saved_up_to_its_last_logged_instant(two_link, tmp_path):
    from ftnn.errors import SimulationDiverged
    from ftnn.references.trajectories import Sinusoid

    class Exploding:
        name = "exploding"

        def reset(self):
            pass

        def compute(self, t, q, v, ref):
            return np.array([0.0, np.nan if t >= 0.2555 else 0.1])

        def diagnostics(self):
            return {}

    path = tmp_path / "run.npz"
    with pytest.raises(SimulationDiverged) as info:
        simulate(PinocchioPlant(two_link.model), Exploding(), Sinusoid(amplitude=[1.0, 1.0]),
                 1.0, log_every=10, stream=path)
    part = info.value.result
    back = SimulationResult.load(path)
    assert back.status == part.status == "diverged"
    assert back.divergence[:3] == part.divergence[:3] == (pytest.approx(0.256), "joint2", "tau")
    assert np.isnan(back.divergence.value)
    # τ is NaN from instant 256 on: the kept ones before it are 0, 10, …, 250
    assert len(back.t) == 26 and back.t[-1] == pytest.approx(0.25)
    np.testing.assert_array_equal(back.q, part.q)
    assert not (tmp_path / "run.npz.partial").exists()


class _PerInstant(Trajectory):
    """The default reference through ``evaluate`` alone (the base ``sample``: one evaluate per
    instant, as the loop took the reference before it sampled a chunk at a time).
    """

    def __init__(self, inner):
        self.inner = inner

    @property
    def nv(self):
        return self.inner.nv

    def evaluate(self, t):
        return self.inner.evaluate(t)


class _NoRows(NNFTC):
    """NNFTC logged through its diagnostics() mapping (its rows not copied)."""

    def diagnostic_rows(self):
        return None


class _MoreDiagnostics(NNFTC):
    """A subclass that adds a diagnostic but keeps NNFTC's rows: the mapping must be logged."""

    def diagnostics(self):
        return {**super().diagnostics(), "extra": np.full(self.nv, 7.0)}


def _arrays(result):
    out = {name: getattr(result, name) for name in ("t", "q", "v", "q_ref", "v_ref", "a_ref",
                                                    "tau", "tau_applied", "error", "a")}
    out.update({f"diag_{k}": x for k, x in result.diagnostics.items()})
    out.update({f"index_{k}": x for k, x in result.indices.items()})
    return out


def _assert_same(a, b):
    assert list(a) == list(b)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.parametrize("every", [1, 10])
def test_chunked_reference_and_diagnostic_rows_change_nothing(two_link, monkeypatch, every):
    """Chunks of 64 instants over a 0.5 s run (several chunks, the last one short): the reference
    sampled a chunk at a time and NNFTC's diagnostic rows copied by the recorder give the run
    bit for bit that the reference evaluated per instant and the diagnostics mapping give.
    """
    monkeypatch.setattr(recorder, "CHUNK", 64)
    nv = two_link.nv
    ref = default_reference(two_link.home(), two_link.joint_range())
    q0 = two_link.configuration(ref.evaluate(0.0)[0] + 0.1)
    nominal = perturb(two_link.model, 0.2, seed=0)

    def run(cls, reference):
        plant = PinocchioPlant(two_link.model, friction=Friction.create(nv, viscous=0.1, coulomb=0.3),
                               disturbance=SinusoidalDisturbance(amplitude=np.full(nv, 0.5),
                                                                 omega=10.0))
        return simulate(plant, cls(nominal), reference, 0.5, q0=q0, log_every=every)

    with monkeypatch.context() as m:  # NNFTC's rows are copied: no mapping read
        m.setattr(Recorder, "put_diagnostics", lambda self, d: pytest.fail("mapping copied"))
        fast = run(NNFTC, ref)
    assert NNFTC(nominal).diagnostic_rows() is not None
    _assert_same(_arrays(fast), _arrays(run(_NoRows, _PerInstant(ref))))
    for t, q_ref, v_ref, a_ref in zip(fast.t, fast.q_ref, fast.v_ref, fast.a_ref):
        for logged, value in zip((q_ref, v_ref, a_ref), ref.evaluate(t)):
            np.testing.assert_array_equal(logged, value)
    more = run(_MoreDiagnostics, ref)  # its own diagnostics(): logged as the mapping says
    np.testing.assert_array_equal(more.diagnostics["extra"], np.full((len(more.t), nv), 7.0))
    _assert_same({k: x for k, x in _arrays(more).items() if k != "diag_extra"}, _arrays(fast))


@pytest.mark.parametrize("name", ["ftc", "nnftc"])
def test_diagnostic_rows_are_the_diagnostics_mapping(two_link, name):
    """After each step ``rows[index]`` is each value of diagnostics(), in its order, and the
    rows are the same array from step to step (the recorder keeps a reference to them).
    """
    ctrl = make_controller(name, perturb(two_link.model, 0.2, seed=0))
    ref = default_reference(two_link.home(), two_link.joint_range())
    ctrl.plan(ref, 1.0)
    ctrl.reset()
    rows, index = ctrl.diagnostic_rows()
    for k in range(3):
        qd, vd, ad = ref.evaluate(k * 1e-3)
        ctrl.compute(k * 1e-3, qd + 0.01 * (k + 1), vd - 0.1, TrajectoryPoint(qd, vd, ad))
        assert ctrl.diagnostic_rows()[0] is rows
        diag = ctrl.diagnostics()
        assert list(index) == list(diag)
        for key, value in diag.items():
            np.testing.assert_array_equal(rows[index[key]], value, err_msg=key)


@pytest.mark.parametrize("name", ["ftc", "nnftc"])
def test_what_compute_and_diagnostics_return_is_the_callers(two_link, name):
    """The law writes each step into the controller's rows in place: the τ and the
    diagnostics a caller got from step k must not change with step k + 1.
    """
    ctrl = make_controller(name, perturb(two_link.model, 0.2, seed=0))
    ref = default_reference(two_link.home(), two_link.joint_range())
    ctrl.plan(ref, 1.0)
    ctrl.reset()
    assert ctrl.diagnostics() == {}
    kept = []
    for k in range(3):
        qd, vd, ad = ref.evaluate(k * 1e-3)
        tau = ctrl.compute(k * 1e-3, qd + 0.01 * (k + 1), vd - 0.1 * k, TrajectoryPoint(qd, vd, ad))
        kept.append((tau, tau.copy(), ctrl.diagnostics(),
                     {key: np.copy(x) for key, x in ctrl.diagnostics().items()}))
    assert not np.array_equal(kept[0][1], kept[2][1])  # the steps differ
    for tau, tau_then, diag, diag_then in kept:
        np.testing.assert_array_equal(tau, tau_then)
        for key, value in diag_then.items():
            np.testing.assert_array_equal(diag[key], value, err_msg=key)
