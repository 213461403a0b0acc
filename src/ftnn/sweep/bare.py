"""The yardstick of a sweep's wall time: ``ftnn bench``'s bare Pinocchio + NumPy loop.

:func:`ftnn.bench.bare_loop` (computed torque on the nominal model, classic RK4 of ABA on the
true model, nothing logged or checked) on the bench's frictionless Panda scenario, measured in the
same process as the sweep it is compared with, so that the ratio survives a loaded machine.
"""

from __future__ import annotations

import time

from ..bench import bare_loop as _bare_loop
from ..bench import bench_scenario
from ..scenario import build


def bare_loop(robot: str = "panda", duration: float = 2.0) -> tuple[float, float]:
    """(wall, CPU) seconds per simulated second of the bare loop on ``robot`` (1 kHz control)."""
    setup = build(bench_scenario(robot, "computed-torque", duration, physics=False))
    cpu = time.process_time()
    _, wall = _bare_loop(setup)
    return wall / duration, (time.process_time() - cpu) / duration
