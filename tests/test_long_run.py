"""A long closed-loop run stays bounded (60 s simulated on the Panda, marked slow, run in CI).

Eq. (47) as printed has no robustness term, so its weights may drift under a persistent
disturbance (the classic parameter drift of gradient adaptation). With ftnn's default network
(per-joint, on the reference's state) the weights settle and nothing drifts. With a network that
cannot represent w, seven Gaussians on the diagonal of the normalised [e; ė] with the paper's
gains (ftnn's earlier default), they drift, and ``leakage`` (σ-modification) stops it
(docs/reproduction.md).
"""

import numpy as np
import pytest

from ftnn.scenario import Scenario, run

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

#: The paper's gains with 7 Gaussians on the diagonal of [e; ė] normalised by (0.5 rad, 5 rad/s),
#: and the paper's law: no friction feed-forward, the friction is part of what the network sees
#: (with the feed-forward, ‖θ̂‖ grows less: 36 → 38 between the same windows).
DIAGONAL = dict(k1=50.0, k2=50.0, k3=1.0, delta=0.01, gamma=100.0, boundary="paper",
                input="error", layout="diagonal", nodes=7, span=(0.5, 5.0),
                friction_feedforward=False)


def long_run(**params):
    return run(Scenario(
        robot="panda", controller="nnftc", duration=60.0, perturb=0.3, seed=0,
        friction="explicit", viscous=0.1, coulomb=0.5,
        disturbance={"type": "sine", "amplitude": 0.5, "omega": 10.0},
        controller_params=params,
    ))


def window_max(result, signal, a, b):
    m = (result.t >= a) & (result.t < b)
    return float(np.abs(signal[m]).max())


def assert_nothing_drifts(r):
    assert r.status == "ok" and r.duration == pytest.approx(60.0)
    theta = r.diagnostics["theta_norm"]
    for signal, slack in ((r.error, 1.2), (theta, 1.1), (r.tau, 1.2)):
        early, late = window_max(r, signal, 10, 20), window_max(r, signal, 50, 60)
        assert late <= slack * early, (early, late)
    assert window_max(r, r.error, 50, 60) < 0.1  # rad
    assert np.sqrt(np.mean(r.error[r.t >= 50] ** 2)) < 0.01  # rad


@pytest.mark.slow
def test_sixty_seconds_default_network_pure_law_nothing_drifts():
    assert_nothing_drifts(long_run())


@pytest.mark.slow
def test_sixty_seconds_diagonal_network_with_leakage_nothing_drifts():
    assert_nothing_drifts(long_run(**DIAGONAL, leakage=1.0))


@pytest.mark.slow
def test_sixty_seconds_diagonal_network_pure_law_bounded_but_weights_drift():
    """Error and torque stay bounded, but ‖θ̂‖ keeps growing (measured 94 → 128): the finding
    that motivates the ``leakage`` option."""
    r = long_run(**DIAGONAL)
    theta = r.diagnostics["theta_norm"]
    assert window_max(r, r.error, 50, 60) <= 1.2 * window_max(r, r.error, 10, 20)
    assert window_max(r, r.tau, 50, 60) <= 1.2 * window_max(r, r.tau, 10, 20)
    assert window_max(r, theta, 50, 60) > 1.2 * window_max(r, theta, 10, 20)
