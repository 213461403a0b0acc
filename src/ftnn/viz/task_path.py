"""The task of a task-space run in the meshcat scene: the target path (green) and the trace of
the frame (orange), as lines in the world frame, from the run's task diagnostics
(:mod:`ftnn.references.task_metrics`). Other runs draw nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..simulation import SimulationResult

__all__ = ["TARGET_COLOR", "TRACE_COLOR", "draw_task_paths"]

#: Colours (0xRRGGBB) of the target path and of the frame's trace.
TARGET_COLOR = 0x22AA44
TRACE_COLOR = 0xFF8800
#: At most this many points per line (the paths are smooth; a 60 s run at 1 kHz has 60 001).
MAX_POINTS = 2000


def draw_task_paths(vis: Any, result: SimulationResult) -> bool:
    """Draw the target and the trace under ``vis`` ("task/target", "task/trace"); False if the
    run has no task diagnostics.
    """
    d = result.diagnostics
    if "task_target" not in d or "task_position" not in d or not len(result.t):
        return False
    import meshcat.geometry as g

    every = max(1, int(np.ceil(len(result.t) / MAX_POINTS)))
    for name, points, color, width in (("target", d["task_target"], TARGET_COLOR, 4),
                                       ("trace", d["task_position"], TRACE_COLOR, 2)):
        pts = np.asarray(points, dtype=np.float32)[::every].T  # (3, K)
        vis["task"][name].set_object(g.Line(g.PointsGeometry(pts),
                                            g.LineBasicMaterial(color=color, linewidth=width)))
    return True
