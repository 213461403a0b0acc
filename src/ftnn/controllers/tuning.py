"""One tuning rule for the default gains of every controller.

Every controller is constructed with the control period ``control_dt`` it will run at and a
closed-loop bandwidth ``ω`` [rad/s] (``Controller(..., control_dt=..., bandwidth=...)``); each
law derives its default gains from ``ω`` (and, for gains in torque units, from the nominal
inertia), so that the linearised error dynamics of all controllers are comparable. Any gain can
still be given explicitly.

The default bandwidth follows from the control period alone: ``ω = BANDWIDTH_PER_RATE / dt``.
"""

from __future__ import annotations

from ..validation import positive

#: Control period assumed when none is given [s].
DEFAULT_CONTROL_DT = 1e-3

#: ω·dt of the default bandwidth: ω = 0.1/dt (100 rad/s at 1 kHz). The zero-order hold then adds
#: a phase lag of ω·dt/2 = 0.05 rad (3°) at the crossover, and a velocity gain 2ω·dt = 0.2 stays
#: far from the discrete limit 2 even where the true inertia is 4× below the nominal one.
BANDWIDTH_PER_RATE = 0.1


def default_bandwidth(control_dt: float) -> float:
    """Default closed-loop bandwidth ω [rad/s] for a control period ``control_dt`` [s]."""
    return BANDWIDTH_PER_RATE / positive("control_dt", control_dt)
