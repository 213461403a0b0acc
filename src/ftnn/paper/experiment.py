"""Section 5.2 revisited: what sensing and delay add or forgive, at 2 ms and at 1 ms.

The experiment setting (:func:`ftnn.paper.presets.scenario` with ``experiment=True``) run with
the stated measurement model (:data:`~ftnn.paper.presets.EXPERIMENT_SENSORS`) and with exact
sensing, at each period of :data:`PERIODS`; :func:`sensing_markdown` tabulates the outcome.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..analysis import metrics
from ..plants.sensors import SensorModel
from .presets import EXPERIMENT_SENSORS
from .runner import PaperRun, run_paper

#: Control periods of the study [s]: the paper's 2 ms and 1 ms.
PERIODS = (2e-3, 1e-3)

#: Sensing cases: label → the scenario's ``sensors``.
SENSING: dict[str, Mapping[str, Any]] = {"stated": EXPERIMENT_SENSORS, "exact": {}}


def sensing_study(controllers: tuple[str, ...], **changes: Any) -> dict[tuple[float, str], PaperRun]:
    """(control period [s], sensing label) → the experiment run of every controller."""
    return {(dt, label): run_paper(controllers, experiment=True, control_dt=dt, sensors=sensors,
                                   **changes)
            for dt in PERIODS for label, sensors in SENSING.items()}


def sensing_markdown(study: Mapping[tuple[float, str], PaperRun], after: float = 0.2,
                     settle: float = 1.0) -> str:
    """One row per (period, sensing, controller): status, max ``|e|`` after ``after`` s and the RMS
    error after ``settle`` s per joint [rad], chattering (torque variation per second) [N·m/s].
    """
    lines = ["Section 5.2 with the stated sensing (" + describe(EXPERIMENT_SENSORS) + ") and exactly",
             "", f"| period | sensing | controller | status | max abs(e) after {after:g} s [rad] | "
             f"RMS e after {settle:g} s [rad] | chattering [N·m/s] |", "|---" * 7 + "|"]
    for (dt, label), run in study.items():
        for name, res in run.results.items():
            head = f"| {dt * 1e3:g} ms | {label} | {name} |"
            if res.status != "ok":
                lines.append(f"{head} {res.message} | – | – | – |")
                continue
            cells = [metrics.max_error(res, after), metrics.rms_error(res, settle),
                     metrics.chattering(res)]
            lines.append(f"{head} ok | " + " | ".join(" / ".join(f"{x:.3g}" for x in c)
                                                     for c in cells) + " |")
    return "\n".join(lines) + "\n"


def describe(sensors: Mapping[str, Any]) -> str:
    """The one-line description of a ``sensors`` mapping."""
    return SensorModel(**sensors).describe()
