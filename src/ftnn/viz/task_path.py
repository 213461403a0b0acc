"""The task of a task-space run in the meshcat scene: the target path (green dots) and the trace
of the frame (an orange line), in the world frame, from the run's task diagnostics
(:mod:`ftnn.references.task_metrics`). Other runs draw nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..io.escape import html_text

if TYPE_CHECKING:
    from ..simulation import SimulationResult

__all__ = ["TARGET_COLOR", "TRACE_COLOR", "draw_task_paths", "even_dots", "task_legend"]

#: Colours (0xRRGGBB) of the target path and of the frame's trace.
TARGET_COLOR = 0x22AA44
TRACE_COLOR = 0xFF8800
#: At most this many points per line (the paths are smooth; a 60 s run at 1 kHz has 60 001).
MAX_POINTS = 2000
#: Dots of the target path (a dotted line the trace runs through).
TARGET_DOTS = 150


def even_dots(path: np.ndarray, dots: int = TARGET_DOTS) -> np.ndarray:
    """Indices of about ``dots`` samples of ``path`` (T, 3) [m] evenly spaced along its length,
    the first and the last included: a sequence's whole path shows at one density, however fast
    each segment goes (a hold is one dot, not a pile; a fast circle is not sparse).
    """
    p = np.asarray(path, dtype=float)
    if len(p) < 2:
        return np.arange(len(p))
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
    if s[-1] <= 0:
        return np.array([0])
    marks = np.linspace(0.0, s[-1], dots)
    return np.unique(np.r_[np.minimum(np.searchsorted(s, marks), len(p) - 1), len(p) - 1])


def draw_task_paths(vis: Any, result: SimulationResult) -> bool:
    """Draw the target and the trace under ``vis`` ("task/target", "task/trace"); False if the
    run has no task diagnostics.
    """
    d = result.diagnostics
    if "task_target" not in d or "task_position" not in d or not len(result.t):
        return False
    import meshcat.geometry as g

    every = max(1, int(np.ceil(len(result.t) / MAX_POINTS)))
    # the target as TARGET_DOTS dots, the trace as a line over them: where the frame follows
    # well the line runs through the dots (WebGL draws every line 1 px wide)
    target = np.asarray(d["task_target"], dtype=np.float32)[even_dots(d["task_target"])].T
    rgb = np.array([(TARGET_COLOR >> 16) & 255, (TARGET_COLOR >> 8) & 255, TARGET_COLOR & 255],
                   dtype=np.float32) / 255  # meshcat's points take their colour per vertex
    colors = np.repeat(rgb[:, None], target.shape[1], axis=1)
    vis["task"]["target"].set_object(g.Points(g.PointsGeometry(target, color=colors),
                                              g.PointsMaterial(size=0.004)))
    trace = np.asarray(d["task_position"], dtype=np.float32)[::every].T
    vis["task"]["trace"].set_object(g.Line(g.PointsGeometry(trace),
                                           g.LineBasicMaterial(color=TRACE_COLOR)))
    return True


def task_legend(result: SimulationResult) -> str:
    """The caption's words, as HTML, for the lines :func:`draw_task_paths` draws (empty without
    them); the frame's name (from the URDF or a saved run) escaped.
    """
    if "task_target" not in result.diagnostics:
        return ""
    frame = html_text(result.provenance.get("task_frame", "the frame"))
    return f" · green dots: the target path · orange line: the trace of {frame}"
