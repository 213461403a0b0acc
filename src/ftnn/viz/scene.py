"""The meshcat scene: the robot (and a translucent reference ghost), a standalone HTML animation,
and a live replay.

meshcat and ``pinocchio.visualize`` are imported only when a viewer is needed. Each export (and each
replay without ``zmq_url``) starts meshcat's local server (a subprocess on 127.0.0.1) and kills it
before returning.
"""

from __future__ import annotations

import contextlib
import io
import os
import time as _time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import ViewerUnavailableError
from ..io import atomic_write
from ..robot import Robot
from ..simulation import SimulationResult
from ..validation import positive, strict_keywords
from .configuration import Shown, frames, full_configuration
from .meshes import visual_model

#: Colour (RGBA) of the translucent reference robot (overrides the meshes' own materials).
REFERENCE_COLOR = (0.2, 0.8, 0.3, 0.35)

_INSTALL_HINT = "the 3-D viewer needs meshcat: pip install 'meshcat>=0.3.2,<0.4'"


def _meshcat() -> tuple[Any, Any]:
    """Import meshcat and Pinocchio's MeshcatVisualizer lazily, with an install hint."""
    try:
        with warnings.catch_warnings():  # meshcat 0.3 imports zmq.eventloop.ioloop (deprecated)
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.animation
            from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:
        raise ViewerUnavailableError(f"{_INSTALL_HINT} ({exc})") from exc
    return meshcat, MeshcatVisualizer


@strict_keywords
@dataclass(frozen=True)
class Export:
    """What :func:`export_html` wrote: ``path``, the ``skipped`` meshes, the frame count and rate.

    Usable wherever a path is (``os.fspath(export)``).
    """

    path: Path
    skipped: tuple[str, ...]
    frames: int
    fps: float

    def __fspath__(self) -> str:
        return os.fspath(self.path)


class _Scene:
    """A meshcat Visualizer holding the robot (and optionally a reference ghost)."""

    def __init__(self, robot: Robot, geom: pin.GeometryModel, zmq_url: str | None = None,
                 show_reference: bool = False):
        meshcat, MeshcatVisualizer = _meshcat()
        self.owned = zmq_url is None
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL
            self.vis = meshcat.Visualizer(zmq_url=zmq_url)
        self.robot = robot
        self.layers: list[tuple[Any, Shown]] = []  # (MeshcatVisualizer, the array it shows)
        try:
            specs: list[tuple[str, Shown, list[float] | None]] = [("robot", "q", None)]
            if show_reference:
                specs.append(("reference", "q_ref", list(REFERENCE_COLOR)))
            for root, which, color in specs:
                layer_geom = geom
                if color is not None:  # meshes keep their own materials unless overridden
                    layer_geom = geom.copy()
                    for obj in layer_geom.geometryObjects:
                        obj.overrideMaterial = True
                viz = MeshcatVisualizer(robot.full_model, None, layer_geom)
                viz.initViewer(viewer=self.vis)
                viz.loadViewerModel(rootNodeName=root, visual_color=color)
                viz.display(robot.q_full_locked)
                self.layers.append((viz, which))
        except BaseException:
            self.close()
            raise

    @property
    def url(self) -> str:
        return self.vis.url()

    def poses(self, viz: Any, q_full: np.ndarray) -> Iterator[tuple[str, np.ndarray]]:
        """(meshcat node name, 4×4 pose) of each visual at ``q_full`` (no scaling: see below)."""
        pin.forwardKinematics(viz.model, viz.data, q_full)
        pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
        for gid, obj in enumerate(viz.visual_model.geometryObjects):
            # meshcat puts each object in a "<object>" child of this group node, so keyframes on
            # the node survive set_object whatever the order. The mesh scale was set once on the
            # node by viz.display; keyframes animate position and rotation only, so they take the
            # unscaled placement.
            yield (viz.getViewerNodeName(obj, pin.GeometryType.VISUAL),
                   viz.visual_data.oMg[gid].homogeneous)

    def animation(self, result: SimulationResult, fps: float) -> tuple[Any, int]:
        """A meshcat Animation with one keyframe per 1/fps; returns (animation, frame count)."""
        import meshcat.animation

        anim = meshcat.animation.Animation(default_framerate=fps)
        count = 0
        for viz, which in self.layers:
            _, qs = frames(result, self.robot, fps, which)
            count = len(qs)
            for k, q in enumerate(qs):
                q_full = full_configuration(self.robot, q)
                with anim.at_frame(self.vis, k) as frame:
                    for name, pose in self.poses(viz, q_full):
                        frame[name].set_transform(pose)
        return anim, count

    def show(self, q_by_layer: dict[str, np.ndarray]) -> None:
        """Place each layer at its reduced configuration (live)."""
        for viz, which in self.layers:
            viz.display(full_configuration(self.robot, q_by_layer[which]))

    def close(self) -> None:
        """Close the zmq socket and kill the server subprocess if this scene started it."""
        window = getattr(getattr(self, "vis", None), "window", None)
        if window is None:
            return
        with contextlib.suppress(Exception):
            window.zmq_socket.close(linger=0)
        proc = getattr(window, "server_proc", None)
        if self.owned and proc is not None:
            if proc.poll() is None:
                proc.kill()
            with contextlib.suppress(Exception):
                proc.wait(timeout=10)
            for stream in (proc.stdout, proc.stderr):
                with contextlib.suppress(Exception):
                    stream.close()

    def __enter__(self) -> _Scene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def export_html(
    result: SimulationResult,
    robot: Robot,
    path: str | os.PathLike,
    fps: float = 30,
    show_reference: bool = False,
    *,
    package_dirs: list[str | os.PathLike] | None = None,
) -> Export:
    """Write a standalone HTML file (meshcat's static viewer) animating the run.

    Args:
        result: The run; ``result.q`` must be configurations of ``robot.model``.
        robot: The robot the run was simulated on.
        path: Output HTML file (written atomically).
        fps: Frames per second of the animation (one keyframe per 1/fps of simulated time).
        show_reference: Also animate a translucent "reference" robot following ``result.q_ref``.
        package_dirs: Extra ROS package directories for the meshes.

    Returns:
        :class:`Export` with the path and the meshes that were skipped (also logged).

    """
    fps = positive("fps", fps)
    path = Path(path)
    geom, skipped = visual_model(robot, package_dirs)
    frames(result, robot, fps)  # validate before starting a server
    with _Scene(robot, geom, show_reference=show_reference) as scene:
        anim, count = scene.animation(result, fps)
        scene.vis.set_animation(anim, play=True, repetitions=1)
        html = scene.vis.static_html()
    atomic_write(path, lambda f: f.write(html.encode("utf-8")))
    return Export(path=path, skipped=tuple(skipped), frames=count, fps=fps)


def replay(
    result: SimulationResult,
    robot: Robot,
    speed: float = 1.0,
    open_browser: bool = False,
    *,
    fps: float = 30,
    show_reference: bool = False,
    zmq_url: str | None = None,
    wait: bool | None = None,
    hold: float | None = 0.0,
    package_dirs: list[str | os.PathLike] | None = None,
) -> str:
    """Replay the run live in a meshcat viewer (prints its URL); returns the URL.

    Args:
        speed: Playback speed (2 = twice real time).
        open_browser: Open the viewer in a web browser.
        fps: Frames per second of simulated time.
        show_reference: Also show a translucent robot following ``result.q_ref``.
        zmq_url: An already running ``meshcat-server`` to use (it is left running); default:
            start a private server, killed when this function returns.
        wait: Block until a browser is connected before playing (default: ``open_browser``).
            Never set this headless: it would wait forever.
        hold: Seconds to keep the viewer up after playback (None: until Ctrl-C). The animation
            is also loaded into the scene, so the viewer's controls can play it again meanwhile.

    """
    speed = positive("speed", speed)
    fps = positive("fps", fps)
    if hold is not None:
        hold = positive("hold", hold, allow_zero=True)
    geom, skipped = visual_model(robot, package_dirs)
    for line in skipped:
        print(f"skipped: {line}")
    times, q = frames(result, robot, fps)
    q_ref = frames(result, robot, fps, "q_ref")[1] if show_reference else q
    with _Scene(robot, geom, zmq_url=zmq_url, show_reference=show_reference) as scene:
        url = scene.url
        print(f"meshcat viewer: {url}", flush=True)
        if open_browser:
            scene.vis.open()
        try:
            if open_browser if wait is None else wait:
                scene.vis.wait()
            start = _time.perf_counter()
            for k in range(len(times)):
                due = start + (times[k] - times[0]) / speed
                delay = due - _time.perf_counter()
                if delay > 0:
                    _time.sleep(delay)
                scene.show({"q": q[k], "q_ref": q_ref[k]})
            anim, _ = scene.animation(result, fps)
            scene.vis.set_animation(anim, play=False, repetitions=1)
            if hold is None:
                while True:
                    _time.sleep(3600)
            elif hold > 0:
                _time.sleep(hold)
        except KeyboardInterrupt:
            pass
    return url
