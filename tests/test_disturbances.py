"""τd(t) at one instant and at several (``at_times``): the same values, bit for bit, as the NumPy
formulas the compiled ones replaced."""

import numpy as np
import pytest

from ftnn.plants.disturbances import (
    BandLimitedNoise,
    NoDisturbance,
    SinusoidalDisturbance,
    StepDisturbance,
    make_disturbance,
)


def _old_formulas(d, t):
    """The NumPy __call__ of each disturbance before the kernels."""
    if isinstance(d, SinusoidalDisturbance):
        return d.amplitude * np.sin(d.omega * t + d.phase)
    if isinstance(d, BandLimitedNoise):
        scale = d.std * np.sqrt(2.0 / d.n_components)
        return scale * np.sin(d._omega * t + d._phase).sum(axis=0)
    if isinstance(d, StepDisturbance):
        return d.amplitude if t >= d.t_start else np.zeros_like(d.amplitude)
    return np.zeros(d.nv)


DISTURBANCES = [
    NoDisturbance(3),
    SinusoidalDisturbance(np.array([0.2, 0.1, 0.3]), omega=10.0, phase=np.array([0.0, 1.0, 2.0])),
    SinusoidalDisturbance(np.array([0.5, 0.5, 0.5]), omega=7),  # an int ω
    StepDisturbance(np.array([1.0, -2.0, 0.5]), t_start=0.25),
    make_disturbance("noise", 3, seed=7, std=[0.1, 0.2, 0.3]),
    make_disturbance("noise", 3, seed=1, std=0.5, cutoff_hz=40.0, n_components=5),
]


@pytest.mark.parametrize("d", DISTURBANCES, ids=lambda d: type(d).__name__)
def test_at_times_is_each_instant_bit_for_bit_and_the_values_are_unchanged(d, rng):
    times = np.concatenate([[0.0, 0.25, 0.25 - 1e-17], rng.uniform(-5, 100, 500)])
    many = d.at_times(times)
    assert many.shape == (len(times), d.nv) and many.dtype == float
    for i, t in enumerate(times):
        np.testing.assert_array_equal(many[i], d(float(t)))
        np.testing.assert_array_equal(d(float(t)), _old_formulas(d, float(t)))
    assert d.at_times(np.zeros(0)).shape == (0, d.nv)


def test_a_subclass_with_its_own_call_gets_at_times_from_it():
    class Doubled(SinusoidalDisturbance):
        def __call__(self, t):
            return 2.0 * super().__call__(t)

    d = Doubled(np.array([0.2, 0.1]), 10.0)
    np.testing.assert_array_equal(d.at_times(np.array([0.1, 0.3])), [d(0.1), d(0.3)])
