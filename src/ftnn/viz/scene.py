"""The meshcat scene: the robot and a translucent reference ghost, framed by :mod:`.camera`; a
standalone HTML animation (looping, captioned, openable at an instant) and a live replay.

meshcat and ``pinocchio.visualize`` are imported only when a viewer is needed. Each export (and each
replay without ``zmq_url``) starts meshcat's server on 127.0.0.1 (:mod:`.server`) and kills it
before returning.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import os
import sys
import time as _time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import pinocchio as pin

from ..errors import ParameterError, ViewerUnavailableError
from ..io.escape import html_text
from ..io.files import write_text
from ..plants import DEFAULT_PLANT
from ..robot import Robot
from ..simulation import SimulationResult
from ..validation import positive, strict_keywords
from . import server as _server
from .camera import View, frame_view
from .configuration import Shown, frames, full_configuration
from .meshes import scene_geometry
from .task_path import draw_task_paths, task_legend

#: Colour (RGBA) of the translucent reference robot, the same for every mesh format (meshes'
#: own materials are replaced).
REFERENCE_COLOR = (0.1, 0.85, 0.25, 0.45)

#: Highest display rate of an animation [frames/s]; a browser shows no more.
MAX_FPS = 60.0

_INSTALL_HINT = "the 3-D viewer needs meshcat: pip install 'meshcat>=0.3.2,<0.4'"

#: Progress callback: (frames done, frames in all).
Progress = Callable[[int, int], None]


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


def display_rate(fps: float) -> float:
    """``fps`` checked: finite, > 0 and at most :data:`MAX_FPS` [frames/s]."""
    fps = positive("fps", fps)
    if fps > MAX_FPS:
        raise ParameterError(f"fps must be at most {MAX_FPS:g} frames/s (a display rate), got {fps:g}")
    return fps


@strict_keywords
@dataclass(frozen=True)
class Export:
    """What :func:`export_html` wrote: ``path``, the ``skipped`` meshes, the frame count and rate,
    and the caption's ``note`` on links drawn without a mesh ('' if none:
    :meth:`~ftnn.viz.meshes.VisualGeometry.note`).

    Usable wherever a path is (``os.fspath(export)``).
    """

    path: Path
    skipped: tuple[str, ...]
    frames: int
    fps: float
    note: str = ""

    def __fspath__(self) -> str:
        return os.fspath(self.path)


def caption(result: SimulationResult) -> str:
    """One line naming the run: robot, controller, the plant that ran unless it is the default
    (``pinocchio``), scenario (from ``result.provenance``).
    """
    parts = [f"robot {result.robot}", f"controller {result.controller}"]
    plant = result.provenance.get("plant")
    named = f"plant {plant}" if plant and plant != DEFAULT_PLANT else ""
    if named:
        parts.append(named)
    scenario = [p for p in str(result.provenance.get("scenario") or "").split(", ")
                if p and p != named]  # the scenario summary names a plant too: once is enough
    if scenario:
        parts.append(f"scenario {', '.join(scenario)}")
    return " · ".join(parts)


class _Scene:
    """A meshcat Visualizer holding the robot (and optionally a reference ghost)."""

    def __init__(self, robot: Robot, geom: pin.GeometryModel, zmq_url: str | None = None,
                 show_reference: bool = False, page: str | None = None):
        meshcat, MeshcatVisualizer = _meshcat()
        self.server = _server.start(page) if zmq_url is None else None
        self.robot = robot
        self.layers: list[tuple[Any, Shown]] = []  # (MeshcatVisualizer, the array it shows)
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL
                self.vis = meshcat.Visualizer(
                    zmq_url=self.server.zmq_url if self.server else zmq_url)
            self._add_layer(MeshcatVisualizer, geom, "robot", "q")
            if show_reference:
                self._add_layer(MeshcatVisualizer, geom, "reference", "q_ref")
        except BaseException:
            self.close()
            raise

    def _add_layer(self, MeshcatVisualizer: Any, geom: pin.GeometryModel, root: str,
                   which: Shown) -> None:
        color = None
        if which == "q_ref":  # the ghost: every mesh as its triangles, in one colour
            color, geom = list(REFERENCE_COLOR), geom.copy()
            for obj in geom.geometryObjects:
                if hasattr(obj.geometry, "tri_indices"):
                    obj.meshPath = ""  # no file: Pinocchio sends the triangles, in ``color``
                    obj.meshScale = np.ones(3)  # the loaded triangles are already scaled
        viz = MeshcatVisualizer(self.robot.full_model, None, geom)
        viz.initViewer(viewer=self.vis)
        viz.loadViewerModel(rootNodeName=root, visual_color=color)
        viz.display(self.robot.q_full_locked)
        self.layers.append((viz, which))

    @property
    def url(self) -> str:
        return str(self.vis.url())

    def frame(self, view: View) -> None:
        """Frame ``view``: the robots are shifted so that ``view.target`` is at
        the origin, where meshcat's orbit controls look, and the camera placed around it.
        """
        shift = pin.SE3(np.eye(3), -np.asarray(view.target, dtype=float)).homogeneous
        self.vis.set_transform(shift)  # the "/meshcat" node, parent of every layer
        for helper in ("/Grid", "/Axes"):  # drawn about the unshifted origin: misleading
            self.vis[helper].set_property("visible", False)
        offset = view.distance * view.direction
        # The camera object lives in meshcat's y-up frame: (x, y, z)_world = (x, -z, y)_three.
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])])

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

    def animation(self, qs_by_layer: dict[Shown, np.ndarray], fps: float,
                  progress: Progress | None = None) -> tuple[Any, int]:
        """A meshcat Animation with one keyframe per 1/fps; returns (animation, frame count)."""
        import meshcat.animation

        anim = meshcat.animation.Animation(default_framerate=fps)
        total = sum(len(qs) for qs in qs_by_layer.values())
        done = 0
        for viz, which in self.layers:
            qs = qs_by_layer[which]
            for k, q in enumerate(qs):
                q_full = full_configuration(self.robot, q)
                with anim.at_frame(self.vis, k) as frame:
                    for name, pose in self.poses(viz, q_full):
                        frame[name].set_transform(pose)
                done += 1
                if progress is not None and (done % 32 == 0 or done == total):
                    progress(done, total)
        return anim, len(qs_by_layer["q"])

    def show(self, q_by_layer: dict[Shown, np.ndarray]) -> None:
        """Place each layer at its reduced configuration (live)."""
        for viz, which in self.layers:
            viz.display(full_configuration(self.robot, q_by_layer[which]))

    def close(self) -> None:
        """Close the zmq socket and kill the server subprocess if this scene started it."""
        window = getattr(getattr(self, "vis", None), "window", None)
        if window is not None:
            try:
                window.zmq_socket.close(linger=0)
            except Exception:  # noqa: BLE001 - closing is best effort, the server goes anyway
                pass
        if self.server is not None:
            self.server.close()

    def __enter__(self) -> _Scene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _layers(result: SimulationResult, robot: Robot, fps: float,
            show_reference: bool) -> tuple[np.ndarray, dict[Shown, np.ndarray]]:
    """Frame times and the configurations of each layer there (validates the result)."""
    times, q = frames(result, robot, fps)
    layers: dict[Shown, np.ndarray] = {"q": q}
    if show_reference:
        layers["q_ref"] = frames(result, robot, fps, "q_ref")[1]
    return times, layers


#: Script appended to the page: the caption's clock, and ``#t=SECONDS`` (also ``?t=``) to open the
#: run paused at an instant; ``&controls=0`` hides meshcat's control panel, ``&only=reference``
#: the robot (to see the reference alone).
_PAGE_SCRIPT = """
<div id="ftnn-caption" style="position:fixed;left:12px;top:10px;z-index:10;padding:6px 10px;
 font:14px/1.35 sans-serif;color:#111;background:rgba(255,255,255,0.82);border-radius:4px;
 pointer-events:none">
 <b>{title}</b><br>
 <span style="color:#555">{legend}</span><br>{note}
 <span id="ftnn-clock">t = {t0:.2f} s of {duration:.2f} s</span></div>
<script>
(function() {{
  var info = {info};
  var animator = viewer.animator;
  var query = (location.hash + "&" + location.search).replace(/[#?]/g, "&");
  var at = /&t=([0-9.eE+-]+)/.exec(query);
  if (/&controls=0/.test(query)) {{ viewer.gui.close(); }}
  if (/&only=reference/.test(query)) {{
    viewer.scene_tree.find(["meshcat", "robot"]).set_property("visible", false);
  }}
  var held = at ? Math.min(Math.max(parseFloat(at[1]) - info.t0, 0), info.duration) : null;
  function hold() {{  // pause at the instant asked for, again until the user presses play
    if (held === null || animator.actions.length === 0) {{ return; }}
    if (animator.playing && hold.done) {{ held = null; return; }}  // the user pressed play
    animator.pause();
    // meshcat's seek (a 0 s mixer update) poses nothing once three.js has cached the pose it
    // last applied, as when meshes load after it: every #t= showed the first frame. Re-activate
    // the actions (three.js re-reads the scene's pose) and step the last microsecond to the
    // instant, every frame, so meshes that load late are placed too (short of the clip's end,
    // where three.js ends the action instead of posing it)
    animator.mixer.stopAllAction();
    animator.actions.forEach(function(a) {{
      a.play();
      a.time = Math.max(0, Math.min(a.getClip().duration - 2e-6, held) - 1e-6);
    }});
    animator.mixer.update(1e-6);
    animator.viewer.set_dirty();
    animator.display_progress(held);
    hold.done = true;
  }}
  var clock = document.getElementById("ftnn-clock");
  function tick() {{
    hold();
    var t = info.t0 + Math.min(animator.time, info.duration);
    clock.textContent = animator.actions.length === 0  // live, before the animation is loaded
      ? "playing " + info.duration.toFixed(2) + " s live"
      : "t = " + t.toFixed(2) + " s of " + info.duration.toFixed(2) + " s";
    requestAnimationFrame(tick);
  }}
  tick();
}})();
</script>
"""


def _page(html: str, result: SimulationResult, title: str, show_reference: bool,
          note: str = "") -> str:
    """The static meshcat page with the caption (and its ``note`` line, if any) and the
    instant/clock script before ``</body>``.
    """
    t0 = float(result.t[0])
    info = json.dumps({"t0": t0, "duration": result.duration})
    legend = ("solid: the robot · translucent green: the reference q<sub>d</sub>(t)"
              if show_reference else "the robot") + task_legend(result)
    script = _PAGE_SCRIPT.format(title=html_text(title), t0=t0, duration=result.duration,
                                 info=info, legend=legend,
                                 note=f'<span id="ftnn-note" style="color:#555">'
                                      f'{html_text(note)}</span><br>' if note else "")
    head, sep, tail = html.rpartition("</body>")
    if not sep:
        raise ViewerUnavailableError("meshcat's static page has no </body>: unsupported meshcat")
    return f"{head.replace('<title>MeshCat</title>', f'<title>{html_text(title)}</title>')}" \
           f"{script}{sep}{tail}"


def _live_page(result: SimulationResult, title: str, show_reference: bool,
               note: str = "") -> str:
    """The viewer page of meshcat (it connects to the server) with the caption and clock."""
    meshcat, _ = _meshcat()
    index = Path(meshcat.__file__).parent / "viewer" / "dist" / "index.html"
    try:
        html = index.read_text(encoding="utf-8")
    except OSError as exc:
        raise ViewerUnavailableError(f"meshcat's viewer page {index} cannot be read: {exc}") from exc
    return _page(html, result, title, show_reference, note)


def export_html(
    result: SimulationResult,
    robot: Robot,
    path: str | os.PathLike,
    fps: float = 30,
    show_reference: bool = False,
    *,
    package_dirs: list[str | os.PathLike] | None = None,
    mesh_dirs: list[str | os.PathLike] | None = None,
    title: str | None = None,
    progress: Progress | None = None,
) -> Export:
    """Write a standalone HTML file (meshcat's static viewer) animating the run, looping.

    The page carries a caption (``title``, default :func:`caption`) and the simulated time; open it
    as ``FILE.html#t=1.5`` to show the run paused at t = 1.5 s (``&controls=0``: no control panel,
    ``&only=reference``: the reference alone).

    Args:
        result: The run; ``result.q`` must be configurations of ``robot.model``.
        robot: The robot the run was simulated on.
        path: Output HTML file (written atomically).
        fps: Display rate [frames/s], at most :data:`MAX_FPS`: one keyframe per 1/fps of
            simulated time, whatever the control rate (the file grows by frames, not samples).
        show_reference: Also animate a translucent "reference" robot following ``result.q_ref``.
        package_dirs: Extra ROS package directories for the meshes.
        mesh_dirs: Folders whose meshes may be read wherever they are (the policy:
            :func:`~ftnn.viz.meshes.find_mesh`, docs/viewer.md).
        title: The caption's first line.
        progress: Called as ``progress(done, total)`` while keyframes are computed.

    Returns:
        :class:`Export` with the path, the meshes that were skipped (each also a
        :class:`~ftnn.errors.MissingMeshWarning`) and the caption's note on links drawn without one.

    """
    page, export = scene_page(result, robot, fps, show_reference, package_dirs=package_dirs,
                              mesh_dirs=mesh_dirs, title=title, progress=progress)
    write_text(Path(path), page)
    return dataclasses.replace(export, path=Path(path))


def scene_page(
    result: SimulationResult,
    robot: Robot,
    fps: float = 30,
    show_reference: bool = False,
    *,
    package_dirs: list[str | os.PathLike] | None = None,
    mesh_dirs: list[str | os.PathLike] | None = None,
    title: str | None = None,
    progress: Progress | None = None,
) -> tuple[str, Export]:
    """The standalone page of :func:`export_html` as text, with its :class:`Export` record
    (``path`` empty: nothing is written). Arguments as :func:`export_html`'s.
    """
    fps = display_rate(fps)
    drawn = scene_geometry(robot, package_dirs, mesh_dirs)
    _, layers = _layers(result, robot, fps, show_reference)  # validate before starting a server
    with _Scene(robot, drawn.model, show_reference=show_reference) as scene:
        scene.frame(frame_view(robot, np.concatenate(list(layers.values())), drawn.model))
        draw_task_paths(scene.vis, result)
        scene.show({which: qs[0] for which, qs in layers.items()})  # before the animation runs
        anim, count = scene.animation(layers, fps, progress)
        scene.vis.set_animation(anim, play=True, repetitions=math.inf)
        page = _page(scene.vis.static_html(), result, title or caption(result), show_reference,
                     drawn.note())
    return page, Export(path=Path(), skipped=drawn.skipped, frames=count, fps=fps,
                        note=drawn.note())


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
    mesh_dirs: list[str | os.PathLike] | None = None,
    stream: TextIO | None = None,
    title: str | None = None,
) -> str:
    """Replay the run live in a meshcat viewer (prints its URL); returns the URL.

    The scene is framed as in :func:`export_html`; the run is played in real time (``speed``),
    then loaded as meshcat's own animation (looping) so the viewer's controls can play it again.
    With the private server, the page carries the caption (``title``, default :func:`caption`)
    and, once the animation is loaded, the simulated time, as the HTML export does.

    Args:
        speed: Playback speed (2 = twice real time).
        open_browser: Open the viewer in a web browser.
        fps: Display rate [frames/s], at most :data:`MAX_FPS`.
        show_reference: Also show a translucent robot following ``result.q_ref``.
        zmq_url: An already running ``meshcat-server`` to use (it is left running); default:
            start a private server on 127.0.0.1, killed when this function returns.
        wait: Block until a browser is connected before playing (default: ``open_browser``).
            Never set this headless: it would wait forever.
        hold: Seconds to keep the viewer up after playback (None: until Ctrl-C).
        package_dirs: Extra ROS package directories for the meshes.
        mesh_dirs: Folders whose meshes may be read wherever they are.
        stream: Where the URL (and the note on links drawn without a mesh) are printed
            (default stdout); the missing meshes are one :class:`~ftnn.errors.MissingMeshWarning`.
        title: The caption's first line.

    """
    speed = positive("speed", speed)
    fps = display_rate(fps)
    if hold is not None:
        hold = positive("hold", hold, allow_zero=True)
    drawn = scene_geometry(robot, package_dirs, mesh_dirs)
    stream = sys.stdout if stream is None else stream
    times, layers = _layers(result, robot, fps, show_reference)
    page = (None if zmq_url is not None
            else _live_page(result, title or caption(result), show_reference, drawn.note()))
    with _Scene(robot, drawn.model, zmq_url=zmq_url, show_reference=show_reference,
                page=page) as scene:
        url = scene.url
        note = f"; {drawn.note()}" if drawn.note() else ""
        print(f"meshcat viewer: {url} (plays {result.duration:g} s, then "
              f"{'stays open until Ctrl-C' if hold is None else f'closes after {hold:g} s'}"
              f"{note})", file=stream, flush=True)
        scene.frame(frame_view(robot, np.concatenate(list(layers.values())), drawn.model))
        draw_task_paths(scene.vis, result)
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
                scene.show({which: qs[k] for which, qs in layers.items()})
            anim, _ = scene.animation(layers, fps)
            scene.vis.set_animation(anim, play=False, repetitions=math.inf)
            if hold is None:
                while True:
                    _time.sleep(3600)
            elif hold > 0:
                _time.sleep(hold)
        except KeyboardInterrupt:
            pass
    return url
