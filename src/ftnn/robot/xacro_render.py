"""xacro descriptions rendered to URDF text with the ``xacro`` package (no ROS needed).

A file is xacro when its name ends in ``.xacro`` or it declares a xacro namespace under any
spelling (``http://www.ros.org/wiki/xacro``, ``http://ros.org/wiki/xacro``,
``http://wiki.ros.org/xacro``): xacro itself goes by the ``xacro:`` prefix, so a URDF reader
that knows only one spelling would silently drop the macros of the others. ``$(find pkg)`` is
resolved through the package search path of meshes (:mod:`ftnn.robot.packages`); an error of
xacro becomes one :class:`~ftnn.errors.UrdfError` naming the file and, where it can be found,
the line.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

from ..errors import ParameterError, UrdfError
from .packages import SEARCH_ORDER, find_package, package_roots

__all__ = ["is_xacro", "parse_xacro_arg", "render_xacro"]

#: A namespace URI of xacro, however spelt (``www.`` or not, ``wiki.ros.org/xacro``, https).
_XACRO_URI = re.compile(r"^https?://(?:www\.)?(?:ros\.org/wiki|wiki\.ros\.org)/xacro/?$")
_XMLNS = re.compile(rb"""xmlns:([A-Za-z_][\w.-]*)\s*=\s*["']([^"']*)["']""")
#: ``NAME:=VALUE`` (xacro's own syntax for arguments on its command line).
_ARG = re.compile(r"^([A-Za-z_][\w-]*):=(.*)$", re.DOTALL)


def is_xacro(path: Path, data: bytes) -> bool:
    """True if ``path``/``data`` must be rendered by xacro (suffix, or a xacro namespace)."""
    if path.suffix == ".xacro":
        return True
    return any(prefix == b"xacro" or _XACRO_URI.match(uri.decode("utf-8", "replace"))
               for prefix, uri in _XMLNS.findall(data))


def parse_xacro_arg(text: str) -> tuple[str, str]:
    """``(name, value)`` of a ``NAME:=VALUE`` argument (``--xacro-arg``).

    Raises:
        ParameterError: naming the argument when it is not of that form.

    """
    found = _ARG.match(text)
    if not found:
        raise ParameterError(f"--xacro-arg {text!r}: give NAME:=VALUE (as xacro takes it), "
                             "e.g. --xacro-arg use_gripper:=false")
    return found.group(1), found.group(2)


def check_xacro_args(args: Mapping[str, Any] | None) -> dict[str, str]:
    """``args`` as a ``{name: value}`` of strings (``xacro_args``), names checked.

    Raises:
        ParameterError: naming the key or value that is not a name or a scalar.

    """
    out: dict[str, str] = {}
    for name, value in (args or {}).items():
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][\w-]*", name):
            raise ParameterError(f"xacro_args: {name!r} is not a xacro argument name")
        if isinstance(value, bool):
            value = str(value).lower()
        if not isinstance(value, str | int | float):
            raise ParameterError(f"xacro_args: {name} = {value!r}: give a string or number")
        out[name] = str(value)
    return out


def _declared_args(files: Iterable[str | os.PathLike[str]]) -> set[str]:
    """The names of the ``<xacro:arg name=...>`` declarations in ``files``."""
    found: set[str] = set()
    for f in files:
        with contextlib.suppress(OSError):
            text = Path(f).read_text(encoding="utf-8", errors="replace")
            found.update(re.findall(r"""<xacro:arg\s[^>]*?name\s*=\s*["']([^"']+)["']""", text))
    return found


def _line_of(path: Path, message: str) -> int | None:
    """The first line of ``path`` holding a name the xacro ``message`` quotes, or None."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None
    lines = re.sub(r"<!--.*?-->", lambda m: "\n" * m.group().count("\n"), text,
                   flags=re.DOTALL).splitlines()  # comments out, line numbers kept
    names = re.findall(r"""['"\[]([^'"\[\]\s]{1,80})['"\]]""", message)
    names += re.findall(r"(?:argument|property|macro|name)\s+([A-Za-z_][\w:.-]*)", message)
    for name in names:
        bare = name.removeprefix("xacro:")
        pattern = re.compile(rf"(?<![\w-]){re.escape(bare)}(?![\w-])")
        for k, line in enumerate(lines, start=1):
            if "$" in line or "xacro:" in line or "<" in line:
                if pattern.search(line):
                    return k
    return None


@contextlib.contextmanager
def _find_through(roots: list[Path]) -> Iterator[None]:
    """The ``$(find pkg)`` of xacro resolved through ``roots`` (:func:`find_package`)."""
    from xacro import substitution_args

    def find(pkg: str) -> str:
        folder = find_package(pkg, roots)
        if folder is None:
            raise substitution_args.SubstitutionException(
                f"$(find {pkg}): no package {pkg!r} in {SEARCH_ORDER} (add its parent folder "
                "with --package-dir DIR or ROS_PACKAGE_PATH)")
        return str(folder)

    saved = substitution_args._eval_find
    substitution_args._eval_find = find
    try:
        yield
    finally:
        substitution_args._eval_find = saved


def render_xacro(path: Path, args: Mapping[str, Any] | None = None,
                 package_dirs: Iterable[str | os.PathLike[str]] | None = None) -> bytes:
    """The URDF text (UTF-8) xacro renders from ``path`` with ``args`` (``{name: value}``).

    Raises:
        PlantUnavailableError: the ``xacro`` package is missing (with the install line).
        ParameterError: an argument the file does not declare (``<xacro:arg>``), naming the
            declared ones.
        UrdfError: xacro's own error, one line with the file (and line, where found).

    """
    try:
        import xacro
    except ImportError:
        raise UrdfError(f"{path}: a xacro file; rendering it needs the xacro package: "
                        "pip install xacro") from None
    mappings = check_xacro_args(args)
    roots = package_roots(path, package_dirs)
    noise = io.StringIO()
    try:
        with _find_through(roots), contextlib.redirect_stderr(noise), \
                contextlib.redirect_stdout(noise):
            doc = xacro.process_file(str(path), mappings=dict(mappings))
            text = doc.toprettyxml(indent="  ", encoding="utf-8")
    except Exception as exc:  # xacro raises XacroException, ExpatError, NameError, ...
        where = Path(xacro.filestack[-1]) if getattr(xacro, "filestack", None) \
            and xacro.filestack[-1] else path
        message = " ".join(str(exc).split())
        line = getattr(exc, "lineno", None) or _line_of(where, message)
        at = f"{where}{f', line {line}' if line else ''}"
        outer = "" if where == path else f" (included from {path})"
        raise UrdfError(f"{at}: xacro could not render it: {type(exc).__name__}: "
                        f"{message}{outer}") from None
    declared = _declared_args([path, *xacro.all_includes])
    unknown = sorted(set(mappings) - declared)
    if unknown:
        raise ParameterError(f"{path}: xacro argument{'s' * (len(unknown) > 1)} "
                             f"{', '.join(unknown)} not declared by the file (<xacro:arg>); it "
                             f"declares {', '.join(sorted(declared)) or 'none'}")
    return bytes(text)
