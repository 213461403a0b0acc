"""A run inside Jupyter: :func:`show` renders the standalone HTML export (:func:`.export_html`)
inline, in an ``<iframe srcdoc>`` (the page needs no server and no network: its scripts and
meshes are inside it).
"""

from __future__ import annotations

import html as _html
import os
from dataclasses import dataclass
from pathlib import Path

from ..io.files import write_text
from ..robot import Robot
from ..simulation import SimulationResult
from ..validation import positive, strict_keywords
from .scene import Export, scene_page


@strict_keywords
@dataclass(frozen=True, repr=False)
class SceneView:
    """A run's meshcat animation, shown inline by Jupyter (``_repr_html_``).

    ``page`` is the standalone HTML page (the same as ``ftnn run --html``), ``export`` its
    frames, rate and skipped meshes, ``height`` the inline frame's height [px].
    """

    page: str
    export: Export
    height: int = 480

    def _repr_html_(self) -> str:
        """The page in an iframe (``srcdoc``: the notebook stays one self-contained file).

        Not sandboxed: meshcat's viewer builds its meshes from blobs of the page's own origin,
        which a sandboxed (opaque-origin) frame refuses: it would show an empty grid.
        """
        return (f'<iframe class="ftnn-scene" srcdoc="{_html.escape(self.page, quote=True)}" '
                f'style="width: 100%; height: {self.height}px; border: 0"></iframe>')

    def __repr__(self) -> str:
        skipped = f", {len(self.export.skipped)} meshes skipped" if self.export.skipped else ""
        return (f"SceneView({self.export.frames} frames at {self.export.fps:g} fps, "
                f"{len(self.page) / 1e6:.1f} MB{skipped})")

    def save(self, path: str | os.PathLike) -> Path:
        """Write the standalone page to ``path`` (atomically); returns the path."""
        write_text(Path(path), self.page)
        return Path(path)


def show(result: SimulationResult, robot: Robot, *, fps: float = 30, show_reference: bool = True,
         height: int = 480, title: str | None = None) -> SceneView:
    """The run as an inline 3-D animation: the last expression of a notebook cell displays it.

    Args:
        result: The run; ``result.q`` must be configurations of ``robot.model``.
        robot: The robot the run was simulated on.
        fps: Display rate [frames/s], at most 60 (:func:`.export_html`).
        show_reference: Also animate the translucent green reference robot.
        height: Height of the inline frame [px].
        title: The caption's first line (default: robot, controller, scenario).

    Returns:
        :class:`SceneView` (``.save(path)`` writes the page as ``ftnn run --html`` does).

    Raises:
        ParameterError: ``fps`` or ``height`` out of range.
        ViewerUnavailableError: meshcat is not installed.

    """
    height = int(positive("height", height))
    page, export = scene_page(result, robot, fps, show_reference, title=title)
    return SceneView(page=page, export=export, height=height)
