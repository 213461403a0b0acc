"""Every import follows the data flow: a module imports only stages below its own.

The stages, lowest first (siblings on one level must not import each other); each is a package of
ftnn (docs/architecture.md says what each owns):
errors → validation/io/frozen | kernels (numba) → robot | progress | registry → model (dynamics,
nominal models, friction, joint space, units) → references (joint and task space) → controllers →
plants (with disturbances, sensors, effort and joint limits) → simulation → scenario | viz →
analysis (metrics, tables, figures, reports, comparisons) → paper | bench → sweep (timed against
the bench's bare loop) → the public API (``ftnn``) → cli → __main__.
Imports under ``if TYPE_CHECKING:`` are for types only and not checked.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import ftnn

SRC = Path(ftnn.__file__).parent

#: Levels of the data flow, lowest first; each level is a tuple of sibling stages, each stage a
#: set of top-level modules or packages of ftnn (a package's submodules belong to its stage).
LEVELS: tuple[tuple[frozenset[str], ...], ...] = tuple(
    tuple(frozenset(stage.split()) for stage in level) for level in (
        ("errors",),
        ("validation io frozen", "kernels"),
        ("robot", "progress", "registry"),
        ("model",),
        ("references",),
        ("controllers",),
        ("plants",),
        ("simulation",),
        ("scenario", "viz"),
        ("analysis",),
        ("paper", "bench"),
        ("sweep",),
        ("__init__",),
        ("cli",),
        ("__main__",),
    )
)

#: Known exceptions, each with its reason and where it will be removed.
ALLOWED: dict[tuple[str, str], str] = {}


def stage_of(module: str) -> tuple[int, int]:
    """(level, sibling index) of a top-level module name of ftnn."""
    for level, stages in enumerate(LEVELS):
        for index, stage in enumerate(stages):
            if module in stage:
                return level, index
    raise AssertionError(f"module {module!r} is in no stage of tests/test_layers.py: add it")


def top_level(path: Path) -> str:
    """The top-level module or package of ftnn that ``path`` belongs to."""
    rel = path.relative_to(SRC)
    return rel.parts[0].removesuffix(".py")


def _type_checking_only(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            return True
    return False


def imports(path: Path, text: str | None = None) -> list[tuple[int, str]]:
    """(line, top-level ftnn module) of every run-time import of ftnn in ``path`` (or ``text``)."""
    tree = ast.parse(path.read_text() if text is None else text)
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    package = list(path.relative_to(SRC.parent).with_suffix("").parts)[:-1]  # ftnn[, sub]
    found = []
    for node in ast.walk(tree):
        if _type_checking_only(node, parents):
            continue
        if isinstance(node, ast.Import):
            names = [alias.name.split(".") for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            target = base + (node.module.split(".") if node.module else [])
            # ``from . import x``: x is a submodule, or a name of the package itself
            names = [target] if node.module else [target + [a.name] for a in node.names]
        else:
            continue
        for parts in names:
            if parts[0] != "ftnn":
                continue
            name = parts[1] if len(parts) > 1 else "__init__"
            if not ((SRC / f"{name}.py").is_file() or (SRC / name).is_dir()):
                name = "__init__"  # e.g. from ftnn import __version__
            found.append((node.lineno, name))
    return found


def violations(path: Path, text: str | None = None) -> list[str]:
    """One line per import in ``path`` of a stage above or beside its own."""
    here = top_level(path)
    level, sibling = stage_of(here)
    bad = []
    for line, target in imports(path, text):
        if target == here or (here, target) in ALLOWED:
            continue
        t_level, t_sibling = stage_of(target)
        if t_level > level or (t_level == level and t_sibling != sibling):
            bad.append(f"{path.relative_to(SRC)}:{line} imports ftnn.{target}, which is "
                       f"{'above' if t_level > level else 'beside'} it in the data flow")
    return bad


def test_every_module_is_in_a_stage():
    for path in SRC.rglob("*.py"):
        stage_of(top_level(path))


@pytest.mark.parametrize("path", sorted(SRC.rglob("*.py")), ids=lambda p: str(p.relative_to(SRC)))
def test_imports_follow_the_data_flow(path):
    bad = violations(path)
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize(("module", "source", "expected"), [
    ("controllers/base.py", "from ..simulation import simulate",
     "controllers/base.py:1 imports ftnn.simulation, which is above it in the data flow"),
    ("scenario/record.py", "from ..viz import scene",
     "scenario/record.py:1 imports ftnn.viz, which is beside it in the data flow"),
    ("analysis/metrics.py", "import ftnn.cli",
     "analysis/metrics.py:1 imports ftnn.cli, which is above it in the data flow"),
    ("simulation/loop.py", "from .. import paper",
     "simulation/loop.py:1 imports ftnn.paper, which is above it in the data flow"),
])
def test_the_check_catches_upward_and_sideways_imports(module, source, expected):
    assert violations(SRC / module, source) == [expected]


def test_type_checking_imports_are_not_checked():
    source = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..simulation import X\n"
    assert violations(SRC / "controllers" / "base.py", source) == []


def test_every_allowed_exception_is_still_needed():
    used = {(top_level(p), target) for p in SRC.rglob("*.py") for _, target in imports(p)}
    stale = sorted(set(ALLOWED) - used)
    assert not stale, f"remove these from ALLOWED, the imports are gone: {stale}"


# ----------------------------------------------------------------- inside a package


def submodule_imports(path: Path) -> set[str]:
    """The modules of ``path``'s own package (by file stem) it imports at run time."""
    tree = ast.parse(path.read_text())
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    package = path.parent
    found = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom) or node.level != 1 or _type_checking_only(
                node, parents):
            continue
        names = [node.module.split(".")[0]] if node.module else [a.name for a in node.names]
        found |= {n for n in names if (package / f"{n}.py").is_file() or (package / n).is_dir()}
    return found - {path.stem}


def package_cycle(package: Path) -> list[str] | None:
    """A cycle of imports among the modules of ``package`` (``__init__`` counts: a submodule
    that imports its package's ``__init__``, which imports it back, is a circle), or None.
    """
    graph = {p.stem: submodule_imports(p) for p in package.glob("*.py")}
    state: dict[str, int] = {}  # 1: on the path, 2: done

    def visit(node: str, path: list[str]) -> list[str] | None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [node, nxt] if nxt in path else [node, nxt]
            if nxt not in state:
                found = visit(nxt, path + [node])
                if found:
                    return found
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state:
            found = visit(start, [])
            if found:
                return found
    return None


PACKAGES = sorted({p.parent for p in SRC.rglob("*.py")}, key=str)


@pytest.mark.parametrize("package", PACKAGES, ids=lambda p: str(p.relative_to(SRC.parent)))
def test_no_import_circle_inside_a_package(package):
    cycle = package_cycle(package)
    assert cycle is None, f"{package.relative_to(SRC.parent)}: {' → '.join(cycle)}"


def test_the_circle_check_finds_a_circle(tmp_path):
    (tmp_path / "__init__.py").write_text("from .a import x\n")
    (tmp_path / "a.py").write_text("from .b import y\nx = 1\n")
    (tmp_path / "b.py").write_text("from .a import x\ny = 2\n")
    (tmp_path / "c.py").write_text("from . import a\n")
    assert package_cycle(tmp_path) in (["a", "b", "a"], ["b", "a", "b"])
    (tmp_path / "b.py").write_text("y = 2\n")
    assert package_cycle(tmp_path) is None
