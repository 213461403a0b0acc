"""Compiled arithmetic of the plant (:mod:`ftnn.plant`, :mod:`ftnn.disturbances`).

τd(t) of the built-in disturbances at several instants at once: the same floating-point
operations in the same order as their NumPy formulas (bit for bit).
"""

from __future__ import annotations

import numpy as np

from . import kernel


@kernel
def sine_values(amplitude: np.ndarray, omega: float, phase: np.ndarray, times: np.ndarray,
                ) -> np.ndarray:
    """``A_j sin(ω t_k + φ_j)`` (m, nv) at the instants ``times`` (m,) [s]: amplitude A and phase
    φ (nv,), ω [rad/s] (:class:`ftnn.disturbances.SinusoidalDisturbance`).
    """
    m, n = times.shape[0], amplitude.shape[0]
    out = np.empty((m, n))
    for k in range(m):
        wt = omega * times[k]
        for j in range(n):
            out[k, j] = amplitude[j] * np.sin(wt + phase[j])
    return out


@kernel
def sine_sum_values(scale: np.ndarray, omega: np.ndarray, phase: np.ndarray, times: np.ndarray,
                    ) -> np.ndarray:
    """``s_j Σ_c sin(ω_cj t_k + φ_cj)`` (m, nv) at the instants ``times`` (m,) [s], summed over
    the rows c of ω and φ (C, nv) in order: scale s (nv,)
    (:class:`ftnn.disturbances.BandLimitedNoise`).
    """
    m, (c_n, n) = times.shape[0], omega.shape
    out = np.empty((m, n))
    for k in range(m):
        t = times[k]
        for j in range(n):
            s = np.sin(omega[0, j] * t + phase[0, j])
            for c in range(1, c_n):
                s += np.sin(omega[c, j] * t + phase[c, j])
            out[k, j] = scale[j] * s
    return out
