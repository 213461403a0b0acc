import numpy as np
import pytest

from ftnn.analysis import metrics
from ftnn.simulation import ARRAYS, SimulationResult


def synthetic(error, tau, dt):
    n, nv = error.shape
    arrays = {name: np.zeros((n, nv)) for name in ARRAYS}
    arrays["t"] = np.arange(n) * dt
    arrays["error"], arrays["tau"], arrays["tau_applied"] = error, tau, tau
    return SimulationResult(robot="x", controller="y", joint_names=("a", "b"), control_dt=dt,
                            physics_dt=dt, **arrays)


def test_integrals_against_closed_forms():
    dt, n = 1e-3, 2001  # 2 s
    t = np.arange(n) * dt
    e = np.stack([np.full(n, 0.5), -t], axis=1)  # constant, and a ramp
    tau = np.stack([np.full(n, 2.0), np.full(n, -3.0)], axis=1)
    r = synthetic(e, tau, dt)
    np.testing.assert_allclose(metrics.iae(r), [0.5 * 2, 2.0**2 / 2], rtol=1e-9)
    np.testing.assert_allclose(metrics.itae(r), [0.5 * 2.0**2 / 2, 2.0**3 / 3], rtol=1e-6)
    np.testing.assert_allclose(metrics.isv(r), [4 * 2, 9 * 2], rtol=1e-12)
    sums = metrics.sample_sums(r)
    np.testing.assert_allclose(sums["iae_sum"], np.abs(e).sum(0))
    assert sums["iae_sum"][0] == pytest.approx(metrics.iae(r)[0] / dt, rel=1e-3)


def test_rms_max_settling_chattering():
    dt, n = 1e-2, 301
    t = np.arange(n) * dt
    e = np.stack([np.exp(-5 * t), np.where(t < 1.5, 0.1, 0.0)], axis=1)
    tau = np.stack([np.where(np.arange(n) % 2 == 0, 1.0, -1.0), np.zeros(n)], axis=1)
    r = synthetic(e, tau, dt)
    mask = t >= 1.0
    np.testing.assert_allclose(metrics.rms_error(r, 1.0)[0], np.sqrt(np.mean(e[mask, 0] ** 2)))
    np.testing.assert_allclose(metrics.max_error(r, 1.0), [np.exp(-5.0), 0.1])
    st = metrics.settling_time(e, t, 1e-3)
    assert st[0] == pytest.approx(np.log(1e3) / 5, abs=dt)
    assert st[1] == pytest.approx(1.5, abs=dt)
    assert metrics.settling_time(np.ones((5, 1)), np.arange(5.0), 0.5)[0] == np.inf
    np.testing.assert_allclose(metrics.chattering(r), [2.0 * (n - 1) / 3.0, 0.0])
    s = metrics.summary(r, settle=1.0)
    assert set(s) >= {"iae", "itae", "isv", "rms_error", "max_error", "settling_time", "chattering"}


def test_summary_is_a_typed_record_and_the_mapping_of_its_json():
    import json
    from collections.abc import Mapping

    from ftnn.io.files import json_ready

    dt, n = 1e-2, 201
    t = np.arange(n) * dt
    e = np.stack([0.2 * np.exp(-5 * t), np.full(n, 0.01)], axis=1)
    r = synthetic(e, np.ones((n, 2)), dt)
    s = metrics.summary(r, settle=1.0)
    assert isinstance(s, Mapping) and isinstance(s, metrics.Summary)
    np.testing.assert_allclose(s.iae, metrics.iae(r))  # attributes are the indices
    assert s["rms_error"] is s.rms_error
    # Not NNFTC: the network's keys are absent (the JSON has always omitted them)
    assert s.residual_ratio is None and "residual_ratio" not in s
    assert list(s) == [*list(metrics.SUMMARY_UNITS)[:-1], "sensors", "effort_excess"]
    assert "joints" not in s and s.joints == ("a", "b")  # a label for the repr, not an index
    as_json = json.loads(json.dumps(json_ready(s)))
    assert as_json == json.loads(json.dumps(json_ready(dict(s))))
    assert as_json["settling_time"][1] is None  # never settles: inf, written as null
    text = repr(s)
    assert "iae [rad·s]" in text and "settling_time [s]" in text
    head = text.splitlines()[1].split()
    assert head[-2:] == ["a", "b"]  # one column per joint, by name
    assert f"{s.iae[0]:.4g}" in text
