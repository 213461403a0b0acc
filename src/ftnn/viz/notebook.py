"""A run inside Jupyter: :func:`show` renders the standalone HTML export (:func:`.export_html`)
inline, in an ``<iframe srcdoc>`` (the page needs no server and no network: its scripts and
meshes are inside it). So that a notebook stays small, its meshes are decimated first
(:func:`decimated`: at most :data:`INLINE_FACES` triangles each, by trimesh's quadric
decimation; the Panda's 18 MB of meshes become about 0.2 MB).
"""

from __future__ import annotations

import atexit
import dataclasses
import html as _html
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..io.files import write_text
from ..robot import Robot
from ..simulation import SimulationResult
from ..validation import positive, strict_keywords
from .meshes import package_roots, resolve_mesh
from .scene import Export, scene_page

#: Most triangles of one mesh in an inline scene (:func:`decimated`).
INLINE_FACES = 150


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


#: The folder of this process's decimated meshes (removed at exit).
_CACHE: list[Path] = []


def _cache() -> Path:
    if not _CACHE:
        _CACHE.append(Path(tempfile.mkdtemp(prefix="ftnn-inline-meshes-")))
        atexit.register(shutil.rmtree, _CACHE[0], True)
    return _CACHE[0]


def _decimate(file: Path, faces: int) -> tuple[Path, str | None]:
    """A binary STL of ``file`` with at most ``faces`` triangles, and the mesh's colour
    (``"r g b a"``, area-weighted, None if it has none), or ``file`` itself if small already.
    """
    import trimesh

    mesh: Any = trimesh.load(str(file), force="mesh")
    colour = None
    try:
        rgba = mesh.visual.to_color().face_colors[:, :4] / 255.0
        weights = mesh.area_faces / max(float(mesh.area_faces.sum()), 1e-300)
        colour = " ".join(f"{c:.3g}" for c in weights @ rgba)
    except (AttributeError, ValueError, IndexError):
        pass
    if len(mesh.faces) <= faces:
        return file, None
    small = mesh.simplify_quadric_decimation(face_count=faces)
    out = _cache() / f"{abs(hash((str(file.resolve()), faces))):x}_{file.stem}.stl"
    if not out.exists():
        small.export(out)
    return out, colour


def decimated(robot: Robot, faces: int = INLINE_FACES,
              package_dirs: list[str | os.PathLike] | None = None) -> Robot:
    """``robot`` drawn with its visual meshes cut to at most ``faces`` triangles each (copies in
    a temporary folder; the dynamics are untouched). A mesh that cannot be found, read or
    decimated is left as it is (the viewer says what it cannot find).
    """
    if robot.description is None:
        return robot
    root = ET.fromstring(robot.urdf_text)
    roots = package_roots(robot, package_dirs)
    folder = Path(robot.urdf_path).resolve().parent
    changed = False
    for visual in root.iter("visual"):
        mesh = visual.find("geometry/mesh")
        file = resolve_mesh(mesh.get("filename", ""), folder, roots) if mesh is not None else None
        if mesh is None or file is None:
            continue
        try:
            small, colour = _decimate(file, faces)
        except Exception:  # noqa: BLE001 - trimesh raises what its loaders and simplifier raise
            continue
        if small != file:
            mesh.set("filename", str(small))
            scale = mesh.get("scale")
            if scale is not None:  # STL vertices as loaded: the file's scale still applies
                mesh.set("scale", scale)
            if colour is not None and visual.find("material") is None:
                ET.SubElement(ET.SubElement(visual, "material", name=""), "color", rgba=colour)
            changed = True
    if not changed:
        return robot
    text = ET.tostring(root, encoding="utf-8")
    return dataclasses.replace(robot, description=dataclasses.replace(robot.description,
                                                                      data=text))


def show(result: SimulationResult, robot: Robot, *, fps: float = 30, show_reference: bool = True,
         height: int = 480, title: str | None = None,
         mesh_faces: int | None = INLINE_FACES) -> SceneView:
    """The run as an inline 3-D animation: the last expression of a notebook cell displays it.

    Args:
        result: The run; ``result.q`` must be configurations of ``robot.model``.
        robot: The robot the run was simulated on.
        fps: Display rate [frames/s], at most 60 (:func:`.export_html`).
        show_reference: Also animate the translucent green reference robot.
        height: Height of the inline frame [px].
        title: The caption's first line (default: robot, controller, scenario).
        mesh_faces: Most triangles of each mesh (:func:`decimated`), so that the notebook
            stays small; None draws the mesh files as they are (as ``ftnn run --html``).

    Returns:
        :class:`SceneView` (``.save(path)`` writes the page as ``ftnn run --html`` does).

    Raises:
        ParameterError: ``fps`` or ``height`` out of range.
        ViewerUnavailableError: meshcat is not installed.

    """
    height = int(positive("height", height))
    allowed: list[str | os.PathLike] = []
    if mesh_faces is not None:
        robot = decimated(robot, int(positive("mesh_faces", mesh_faces)))
        allowed = [_cache()] if _CACHE else []  # the decimated copies may be read there
    page, export = scene_page(result, robot, fps, show_reference, title=title,
                              mesh_dirs=allowed)
    return SceneView(page=page, export=export, height=height)
