"""The closed loop and what it leaves: one loop over a batch axis (:mod:`.loop`: :func:`simulate`,
:func:`simulate_batch`), the run records (:mod:`.result`: :class:`SimulationResult`,
:class:`RunTrace`, :class:`Divergence`), where the loop records each instant (:mod:`.recorder`:
every N-th kept, running indices of all) and a controller in someone else's loop (:mod:`.external`).

Owns: stepping a plant under a controller at a control period, divergence detection, the
record of a run. May import: the plants, controllers, references, model, robot and below.
"""

from .external import ExternalLoop
from .loop import (
    PROGRESS_EVERY,
    DivergenceLimits,
    LoopLog,
    Stepper,
    check_log_fits,
    closed_loop,
    log_fits,
    log_size,
    logged_rows,
    model_name,
    simulate,
    simulate_batch,
)
from .result import ARRAYS, OPTIONAL_ARRAYS, Divergence, RunTrace, SimulationResult, Status

__all__ = [
    "ARRAYS", "OPTIONAL_ARRAYS", "PROGRESS_EVERY", "Divergence", "DivergenceLimits", "ExternalLoop",
    "LoopLog", "RunTrace", "SimulationResult", "Status", "Stepper", "check_log_fits", "closed_loop",
    "log_fits", "log_size", "logged_rows", "model_name", "simulate", "simulate_batch",
]
