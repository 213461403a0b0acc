"""3-D views of a run in meshcat: a standalone HTML animation, or a live replay.

The visual geometry is built from the URDF even when some mesh files are missing: every
``<visual>`` whose mesh cannot be found is dropped (one warning each), primitives are always kept,
and a link left without a visual (or every link of a URDF without any) is drawn by its primitive
collision shapes or from the kinematic tree (:mod:`.meshes`); a mesh is read only where the
policy of :func:`find_mesh` allows (docs/viewer.md, "Mesh files"). The viewer shows the *full* robot
(fingers included, at their locked positions); a run's configurations of the reduced arm are
mapped onto it by joint name (:mod:`.configuration`). :mod:`.scene` holds the meshcat scene,
:func:`export_html` and :func:`replay`, framed by :mod:`.camera`, served on 127.0.0.1 by
:mod:`.server`; :mod:`.playback` shows a saved run again (``ftnn replay``, ``ftnn run
--html/--meshcat``); :func:`show` (:mod:`.notebook`) renders a run inline in Jupyter. meshcat is
imported only when a viewer is needed.

May import: simulation and below; never the analysis, the paper or the CLI.
"""

from ..errors import ViewerUnavailableError
from .configuration import frames, full_configuration
from .meshes import (
    MeshPlaces,
    VisualGeometry,
    find_mesh,
    mesh_places,
    package_roots,
    resolve_mesh,
    scene_geometry,
    visual_model,
)
from .notebook import SceneView, show
from .scene import REFERENCE_COLOR, Export, export_html, replay, scene_page

__all__ = [
    "REFERENCE_COLOR", "Export", "MeshPlaces", "SceneView", "ViewerUnavailableError",
    "export_html", "find_mesh", "frames", "mesh_places",
    "full_configuration", "package_roots", "replay", "resolve_mesh", "scene_page", "show",
    "visual_model", "VisualGeometry", "scene_geometry",
]
