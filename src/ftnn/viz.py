"""3-D views of a run in meshcat: a standalone HTML animation, or a live replay.

The visual geometry is built from the URDF even when some mesh files are missing: every
``<visual>`` whose mesh cannot be found is dropped (and reported), primitives are always kept.
The viewer shows the *full* robot (fingers included, at their locked positions); a run's
configurations of the reduced arm are mapped onto it by joint name.

meshcat and ``pinocchio.visualize`` are imported only when a viewer is needed. Each export (and each
replay without ``zmq_url``) starts meshcat's local server (a subprocess on 127.0.0.1) and kills it
before returning.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import time as _time
import urllib.parse
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import DimensionError, ParameterError, UrdfError, ViewerUnavailableError
from .robot import Robot
from .simulation import SimulationResult, atomic_write
from .validation import positive

log = logging.getLogger(__name__)

#: Colour (RGBA) of the translucent reference robot (overrides the meshes' own materials).
REFERENCE_COLOR = (0.2, 0.8, 0.3, 0.35)

_INSTALL_HINT = "the 3-D viewer needs meshcat: pip install 'meshcat>=0.3.2,<0.4'"


def _meshcat():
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


# --------------------------------------------------------------------------- visual geometry


def _erd_lookup(pkg: str, rest: str) -> Path | None:
    """A ``package://pkg/rest`` file shipped by example-robot-data, found by its own lookup."""
    if pkg == "example-robot-data" and rest.startswith("robots/"):
        sub = rest[len("robots/"):]
    else:  # some URDFs name the robot's package directly (package://ur_description/...)
        sub = f"{pkg}/{rest}"
    try:
        from example_robot_data.utils import getModelPath

        return (Path(getModelPath(sub)) / sub).resolve()
    except (ImportError, OSError):
        return None


def package_roots(robot: Robot, extra: list[str | os.PathLike] | None = None) -> list[Path]:
    """Candidate directories that contain ROS packages, for ``package://pkg/...`` URIs.

    In order: ``extra``, ``ROS_PACKAGE_PATH``, ``AMENT_PREFIX_PATH``/share, the URDF's ancestor
    directories (which covers example-robot-data's own URDFs). Only existing directories.
    """
    candidates: list[Path] = [Path(p).expanduser() for p in extra or ()]
    for var, suffix in (("ROS_PACKAGE_PATH", ""), ("AMENT_PREFIX_PATH", "share")):
        candidates += [Path(p) / suffix for p in os.environ.get(var, "").split(os.pathsep) if p]
    candidates += list(Path(robot.urdf_path).resolve().parents)
    roots: list[Path] = []
    for c in candidates:
        if c.is_dir() and c not in roots:
            roots.append(c)
    return roots


def resolve_mesh(filename: str, urdf_dir: Path, roots: list[Path]) -> Path | None:
    """Absolute path of a URDF mesh ``filename``, or None if no such file exists.

    ``package://pkg/rest`` is looked up as ``root/pkg/rest`` for each root (and as ``A/rest`` for
    a root ``A`` named ``pkg``), then in example-robot-data (``getModelPath``); ``file://`` URIs
    and plain paths are taken relative to the URDF.
    """
    candidates: list[Path] = []
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        rest = urllib.parse.unquote(rest)
        for root in roots:
            candidates.append(root / pkg / rest)
            if root.name == pkg:
                candidates.append(root / rest)
        erd = _erd_lookup(pkg, rest)
        if erd is not None:
            candidates.append(erd)
    elif filename.startswith("file://"):
        path = Path(urllib.parse.unquote(urllib.parse.urlparse(filename).path or
                                        filename[len("file://"):]))
        candidates.append(path if path.is_absolute() else urdf_dir / path)
    elif "://" in filename:  # http://, model://, ...: not supported
        return None
    else:
        path = Path(filename).expanduser()
        candidates.append(path if path.is_absolute() else urdf_dir / path)
    for c in candidates:
        if c.is_file():
            return c.resolve()
    return None


def visual_model(
    robot: Robot, package_dirs: list[str | os.PathLike] | None = None
) -> tuple[pin.GeometryModel, list[str]]:
    """Visual geometry of ``robot.full_model``, minus the ``<visual>`` elements with missing meshes.

    Args:
        robot: A loaded robot (its ``urdf_path`` is parsed again).
        package_dirs: Extra directories containing ROS packages (see :func:`package_roots`).

    Returns:
        ``(geometry_model, skipped)``: ``skipped`` has one line per dropped visual,
        ``"link 'X': mesh 'filename' not found"``. Primitives (box, cylinder, sphere) are kept.

    Raises:
        UrdfError: the URDF is not readable XML, or Pinocchio cannot build the geometry.

    """
    path = Path(robot.urdf_path)
    try:
        tree = ET.parse(path)
    except (OSError, ET.ParseError) as exc:
        raise UrdfError(f"{path}: cannot read the URDF for its visual geometry: {exc}") from exc
    roots = package_roots(robot, package_dirs)
    urdf_dir = path.resolve().parent
    skipped: list[str] = []
    for link in tree.getroot().iter("link"):
        for visual in list(link.findall("visual")):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            found = resolve_mesh(filename, urdf_dir, roots) if filename else None
            if found is None:
                link.remove(visual)
                skipped.append(f"link '{link.get('name')}': mesh '{filename}' not found")
            else:
                mesh.set("filename", str(found))
    xml = ET.tostring(tree.getroot(), encoding="unicode")
    try:
        geom = pin.buildGeomFromUrdfString(
            robot.full_model, xml, pin.GeometryType.VISUAL, package_dirs=[str(r) for r in roots]
        )
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"{path}: Pinocchio could not build the visual geometry: {exc}") from exc
    for line in skipped:
        log.warning("%s: %s", path.name, line)
    return geom, skipped


# --------------------------------------------------------------------------- configurations


def full_configuration(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Full-model configuration of a reduced-model configuration ``q`` (shape (robot.nq,)).

    Locked joints keep ``robot.q_full_locked``; each reduced joint's q slice is copied by name.
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.model.nq,):
        raise DimensionError(f"q must have shape ({robot.model.nq},), got {q.shape}")
    model, full = robot.model, robot.full_model
    q_full = np.array(robot.q_full_locked, dtype=float, copy=True)
    for j in range(1, model.njoints):
        name = model.names[j]
        if not full.existJointName(name):
            raise ParameterError(f"joint {name!r} of the reduced model is not in the full model")
        src, dst = model.joints[j], full.joints[full.getJointId(name)]
        if src.nq != dst.nq:
            raise ParameterError(f"joint {name!r}: nq {src.nq} in the reduced model, {dst.nq} "
                                 "in the full model")
        q_full[dst.idx_q : dst.idx_q + dst.nq] = q[src.idx_q : src.idx_q + src.nq]
    return q_full


def frames(result: SimulationResult, robot: Robot, fps: float = 30,
           which: str = "q") -> tuple[np.ndarray, np.ndarray]:
    """Frame times (one per 1/fps over the run, from t[0]) and reduced configurations there.

    ``which`` is ``"q"`` or ``"q_ref"``. Configurations between samples are interpolated on the
    configuration space (``pin.interpolate``). Returns ``(times (F,), q (F, nq))``.
    """
    fps = positive("fps", fps)
    if which not in ("q", "q_ref"):
        raise ParameterError(f"which must be 'q' or 'q_ref', got {which!r}")
    t = np.asarray(result.t, dtype=float)
    qs = np.asarray(getattr(result, which), dtype=float)
    if len(t) == 0:
        raise ParameterError("the result has no samples to show")
    if qs.ndim != 2 or qs.shape != (len(t), robot.model.nq):
        raise DimensionError(f"result.{which} must have shape ({len(t)}, {robot.model.nq}) for "
                             f"robot {robot.name!r}, got {qs.shape}")
    if tuple(result.joint_names) and tuple(result.joint_names) != tuple(robot.joint_names):
        raise ParameterError(f"the result's joints {list(result.joint_names)} are not the robot's "
                             f"{list(robot.joint_names)}")
    n = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    times = t[0] + np.arange(n) / fps
    out = np.empty((n, qs.shape[1]))
    for k, tk in enumerate(times):
        if len(t) == 1:
            out[k] = qs[0]
            continue
        i = int(np.clip(np.searchsorted(t, tk, side="right") - 1, 0, len(t) - 2))
        span = t[i + 1] - t[i]
        alpha = float(np.clip((tk - t[i]) / span, 0.0, 1.0)) if span > 0 else 0.0
        out[k] = pin.interpolate(robot.model, qs[i], qs[i + 1], alpha)
    return times, out


# --------------------------------------------------------------------------- meshcat scene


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
        self.layers = []  # (MeshcatVisualizer, name of the result array it shows)
        try:
            specs: list[tuple[str, str, list[float] | None]] = [("robot", "q", None)]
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

    def poses(self, viz, q_full):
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

    def animation(self, result: SimulationResult, fps: float):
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

    def __enter__(self):
        return self

    def __exit__(self, *exc):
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
