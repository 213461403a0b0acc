"""Compile every kernel into numba's cache: ``python -m ftnn.scenario.warm [LOCK]``.

Started in the background by the first process that finds a kernel uncached
(:func:`ftnn.warm_in_background`, with ``FTNN_KERNELS=compile``); it runs short closed
loops that call every kernel with the argument types real runs pass (FTC and NNFTC, with and
without anti-windup; friction with Coulomb, continuous joints, sine and band-limited
disturbances, a lockstep batch), then removes ``LOCK``. Numba writes each cache file to a
temporary name and renames it (atomic), so processes reading the cache meanwhile see either no
entry or a whole one.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np


def warm() -> None:
    """Run the workloads that compile every kernel (a few tenths of a second once compiled)."""
    from ..simulation import simulate_batch
    from . import Scenario, build, run

    warnings.simplefilter("ignore")
    friction: dict[str, Any] = {"friction": "explicit", "viscous": 0.5, "coulomb": 0.5}
    for controller in ("nnftc", "ftc"):
        for saturate in (False, True):
            run(Scenario(robot="two_link_planar", controller=controller, duration=0.01,
                         saturate=saturate, disturbance={"type": "sine"}, **friction))
    run(Scenario(robot="double_pendulum_continuous", controller="nnftc", duration=0.01,
                 disturbance={"type": "noise"}, **friction))
    setups = [build(Scenario(robot="two_link_planar", controller="nnftc", duration=0.01,
                             perturb=0.1, seed=seed, saturate=True, **friction))
              for seed in (0, 1)]
    simulate_batch([s.plant for s in setups], [s.controller for s in setups],
                   setups[0].reference, 0.01, q0=np.stack([s.q0 for s in setups]))


if __name__ == "__main__":
    try:
        warm()
    finally:
        if len(sys.argv) > 1:
            Path(sys.argv[1]).unlink(missing_ok=True)
