"""A robot description file to the URDF text the model is built from.

The formats users have: URDF as is; xacro rendered (:mod:`.xacro_render`); mass properties
added from geometry on request (:mod:`.geometry_inertia`); MJCF told apart for its own reader
(:mod:`.mjcf`); SDF refused with the way to convert it (this Pinocchio wheel is built without
sdformat, and no other library here reads SDF into a model).
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from ..errors import ParameterError, UrdfError
from ..validation import strict_keywords
from .checks import read_description_bytes
from .geometry_inertia import InferredInertia, infer_inertials
from .xacro_render import check_xacro_args, is_xacro, render_xacro

__all__ = ["Description", "read_description", "root_tag"]

Format = Literal["urdf", "xacro", "mjcf"]

_ROOT = re.compile(rb"<\s*([A-Za-z_][\w:.-]*)")


def root_tag(data: bytes) -> str | None:
    """The name of the first element of ``data`` (past the declaration, comments, DOCTYPE)."""
    text = re.sub(rb"<\?.*?\?>|<!--.*?-->|<!DOCTYPE[^>]*>", b"", data[:65536], flags=re.DOTALL)
    found = _ROOT.search(text)
    return found.group(1).decode("ascii", "replace") if found else None


@strict_keywords
@dataclass(frozen=True)
class Description:
    """What a description file became.

    Attributes:
        path: The file given.
        format: ``urdf``, ``xacro`` (rendered to URDF) or ``mjcf``.
        data: The text the model is built from (UTF-8): the file's own bytes, xacro's output,
            with the inertials inferred from geometry added.
        rendered: xacro's output before any inertial was added ('' unless ``format`` is xacro):
            the URDF a saved run keeps.
        inferred: The links given mass properties from their geometry.

    """

    path: Path
    format: Format
    data: bytes
    rendered: str = ""
    inferred: tuple[InferredInertia, ...] = field(default=())

    @property
    def text(self) -> str:
        """``data`` as text."""
        return self.data.decode("utf-8", "replace")

    @property
    def is_file_text(self) -> bool:
        """True when ``data`` is the file's own bytes (nothing rendered or added)."""
        return self.format != "xacro" and not self.inferred


def _sdf_refusal(path: Path) -> UrdfError:
    return UrdfError(
        f"{path}: an SDF file (<sdf>): not read, because this Pinocchio is built without "
        "sdformat and no library installed here reads SDF into a model; convert it to URDF "
        "(ROS's sdformat_urdf, or an export from the tool that wrote it) or to MJCF, both of "
        "which ftnn loads")


def read_description(path: Path, *, xacro_args: Mapping[str, Any] | None = None,
                     inertia_from_geometry: float | None = None,
                     package_dirs: Iterable[str | os.PathLike[str]] | None = None) -> Description:
    """Read ``path`` as the text a model is built from (:class:`Description`).

    Args:
        path: An existing file (``sources.resolve`` checked it).
        xacro_args: ``{name: value}`` for a xacro file's ``<xacro:arg>`` (refused for any other).
        inertia_from_geometry: Density [kg/m³] of the solids given to links without
            ``<inertial>``; None to leave them massless.
        package_dirs: Extra folders of ROS packages for ``$(find pkg)`` and meshes.

    Raises:
        UrdfError: an SDF file, xacro's own error, or an unreadable file.
        ParameterError: xacro arguments for a file that is not xacro, or undeclared ones.

    """
    data = read_description_bytes(path)  # a regular file of at most MAX_URDF_BYTES, or refused
    tag = root_tag(data)
    if tag == "sdf":
        raise _sdf_refusal(path)
    args = check_xacro_args(xacro_args)
    fmt: Format = "mjcf" if tag == "mujoco" else "urdf"
    rendered = ""
    if fmt == "urdf" and is_xacro(path, data):
        fmt = "xacro"
        data = render_xacro(path, args, package_dirs)
        rendered = data.decode("utf-8")
    elif args:
        raise ParameterError(f"{path}: xacro_args (--xacro-arg) {sorted(args)} given, but the "
                             "file is not xacro")
    inferred: tuple[InferredInertia, ...] = ()
    if inertia_from_geometry is not None and fmt != "mjcf":
        try:
            root = ET.fromstring(data)
        except ET.ParseError:
            root = None  # the URDF checks say where, with the line
        if root is not None and root.tag == "robot":
            inferred = infer_inertials(root, path, inertia_from_geometry, package_dirs)
            if any(i.mass > 0 for i in inferred):
                data = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    return Description(path=path, format=fmt, data=data, rendered=rendered, inferred=inferred)
