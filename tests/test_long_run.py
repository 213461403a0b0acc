"""A long closed-loop run stays bounded (60 s simulated on the Panda, marked slow, run in CI)."""

import numpy as np
import pytest

from ftnn.scenario import Scenario, run


def long_run(leakage):
    return run(Scenario(
        robot="panda", controller="nnftc", duration=60.0, perturb=0.3, seed=0,
        friction="explicit", viscous=0.1, coulomb=0.5,
        disturbance={"type": "sine", "amplitude": 0.5, "omega": 10.0},
        controller_params={"leakage": leakage},
    ))


def window_max(result, signal, a, b):
    m = (result.t >= a) & (result.t < b)
    return float(np.abs(signal[m]).max())


@pytest.mark.slow
def test_sixty_seconds_with_leakage_nothing_drifts():
    r = long_run(leakage=0.01)
    assert r.status == "ok" and r.duration == pytest.approx(60.0)
    theta = r.diagnostics["theta_norm"]
    for signal, slack in ((r.error, 1.2), (theta, 1.1), (r.tau, 1.2)):
        early, late = window_max(r, signal, 10, 20), window_max(r, signal, 50, 60)
        assert late <= slack * early, (early, late)
    assert window_max(r, r.error, 50, 60) < 0.1  # rad
    assert np.sqrt(np.mean(r.error[r.t >= 50] ** 2)) < 0.01  # rad


@pytest.mark.slow
def test_sixty_seconds_pure_law_error_and_torque_bounded_but_weights_drift():
    """Eq. (47) as printed has no robustness term: error and torque stay bounded, but ‖θ̂‖ keeps
    growing (the classic parameter drift of gradient adaptation under disturbances). This pins
    the finding that motivates the ``leakage`` option (docs/reproduction.md)."""
    r = long_run(leakage=0.0)
    theta = r.diagnostics["theta_norm"]
    assert window_max(r, r.error, 50, 60) <= 1.2 * window_max(r, r.error, 10, 20)
    assert window_max(r, r.tau, 50, 60) <= 1.2 * window_max(r, r.tau, 10, 20)
    assert window_max(r, theta, 50, 60) > 1.2 * window_max(r, theta, 10, 20)
