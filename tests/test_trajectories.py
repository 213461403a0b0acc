import numpy as np
import pytest

from ftnn.errors import DimensionError, ParameterError
from ftnn.references.trajectories import MultiSine, Quintic, Sinusoid, default_reference

TRAJECTORIES = [
    Sinusoid(amplitude=[1.0, 0.5], omega=2 * np.pi, offset=[0.1, -0.2], phase=[0.0, 0.3]),
    MultiSine(amplitudes=[[0.3, 0.1], [0.05, 0.2]], omegas=[1.0, 7.0], phases=[[0, 1], [2, 3]],
              offset=[0.0, 1.0]),
    Quintic(start=[0.0, 1.0], goal=[1.0, -1.0], duration=2.0, t0=0.5),
]


@pytest.mark.parametrize("traj", TRAJECTORIES, ids=lambda t: type(t).__name__)
def test_derivatives_match_finite_differences(traj):
    h = 1e-6
    for t in np.linspace(0.01, 3.0, 17):
        q, v, a = traj.evaluate(t)
        qp, vp, _ = traj.evaluate(t + h)
        qm, vm, _ = traj.evaluate(t - h)
        np.testing.assert_allclose(v, (qp - qm) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-5)


def test_paper_reference_values():
    s = Sinusoid(amplitude=[1.0, 1.0])
    q, v, a = s.evaluate(0.125)
    np.testing.assert_allclose(q, np.sin(np.pi / 4))
    np.testing.assert_allclose(v, 2 * np.pi * np.cos(np.pi / 4))
    np.testing.assert_allclose(a, -4 * np.pi**2 * np.sin(np.pi / 4))


def test_quintic_rest_to_rest():
    t = Quintic(start=[0.0], goal=[2.0], duration=1.0)
    for time, pos in ((0.0, 0.0), (0.5, 1.0), (1.0, 2.0), (3.0, 2.0)):
        q, v, a = t.evaluate(time)
        np.testing.assert_allclose(q, pos, atol=1e-12)
    np.testing.assert_allclose(t.evaluate(0.0)[1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(t.evaluate(1.0)[1:], 0.0, atol=1e-12)


def test_bad_shapes():
    with pytest.raises(DimensionError, match="sinusoid offset must be a scalar or have shape"):
        Sinusoid(amplitude=[1.0, 1.0], offset=[0.0, 0.0, 0.0])
    with pytest.raises(DimensionError, match="multisine omegas"):
        MultiSine(amplitudes=[[1.0]], omegas=[1.0, 2.0], phases=[[0.0]], offset=[0.0])
    with pytest.raises(ParameterError, match="quintic duration must be finite and > 0"):
        Quintic(start=[0.0], goal=[1.0], duration=0.0)


def test_default_reference_stays_in_range(panda):
    ref = default_reference(panda.home(), panda.joint_range())
    lo, hi = panda.model.lowerPositionLimit, panda.model.upperPositionLimit
    for t in np.linspace(0, 4, 81):
        q, _, _ = ref.evaluate(t)
        assert np.all(q > lo) and np.all(q < hi)


@pytest.mark.parametrize("traj", [
    Sinusoid(amplitude=[1.0, 0.5], omega=[2.0, 3.0], offset=[0.1, -0.2], phase=[0.3, 0.0]),
    Quintic(start=[0.0, 0.0], goal=[1.0, 2.0], duration=0.5, t0=0.2),
    MultiSine(amplitudes=[[1.0, 2.0], [0.5, 0.1]], omegas=[1.0, 2.0], phases=[[0, 1], [2, 3]],
              offset=[0.0, 0.0]),
])
def test_sample_is_evaluate_at_each_instant(traj):
    t = np.linspace(0.0, 1.0, 9)
    q, v, a = traj.sample(t)
    assert q.shape == v.shape == a.shape == (9, 2)
    for i, ti in enumerate(t):
        for got, want in zip((q[i], v[i], a[i]), traj.evaluate(float(ti))):
            np.testing.assert_array_equal(got, want)  # the same arithmetic, instant by instant
    assert all(x.shape == (0, 2) for x in traj.sample([]))


def test_a_subclass_with_its_own_evaluate_samples_through_it():
    class Gated(Sinusoid):
        def evaluate(self, t):
            q, v, a = super().evaluate(t)
            return (q, v, a) if t >= 0.1 else (q * 0.0, v * 0.0, a * 0.0)  # a scalar t only

    g = Gated(amplitude=[1.0, 0.5])
    q, v, a = g.sample([0.0, 0.2])
    assert not q[0].any() and q[1].any()
    np.testing.assert_array_equal(q[1], g.evaluate(0.2)[0])
