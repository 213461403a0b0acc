"""The yardstick of a sweep's wall time: ``ftnn bench``'s bare Pinocchio + NumPy loop.

:func:`ftnn.bench.bare_loop` (computed torque on the nominal model, classic RK4 of ABA on the
true model at the control period, nothing logged or checked) on the sweep's own robot, nominal
model, reference, duration and control period, without friction or disturbance
(:func:`ftnn.bench.bare_scenario`); measured in the same process as the sweep it is compared
with, so that the ratio survives a loaded machine.
"""

from __future__ import annotations

import time

from ..bench import bare_loop, bare_scenario
from ..scenario import Scenario, build


def bare_rate(scenario: Scenario) -> tuple[float, float]:
    """(wall, CPU) seconds per simulated second of the bare loop of ``scenario``."""
    setup = build(bare_scenario(scenario))
    cpu = time.process_time()
    _, wall = bare_loop(setup)
    duration = scenario.duration
    return wall / duration, (time.process_time() - cpu) / duration
