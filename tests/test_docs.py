"""The documentation site builds from docs/ and the docstrings with warnings as errors, and its
API reference has a page for each top-level name."""

import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

import ftnn

pytest.importorskip("sphinx")
pytest.importorskip("myst_parser")

DOCS = Path(__file__).resolve().parents[1] / "docs"
REGISTRIES = {"CONTROLLERS", "DISTURBANCES", "PLANTS", "REFERENCES"}  # named in prose, not paged


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           str(DOCS), str(out)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"sphinx-build failed:\n{done.stderr[-4000:]}"
    return out


def _text(page: Path) -> str:
    return re.sub(r"<[^>]+>", "", page.read_text(encoding="utf-8"))


def test_the_page_for_simulate_names_each_of_its_arguments(site):
    page = site / "api" / "generated" / "ftnn.simulate.html"
    assert page.is_file()
    text = _text(page)
    for name in inspect.signature(ftnn.simulate).parameters:
        assert name in text, f"the page for simulate does not mention {name}"
    assert "SimulationDiverged" in text and "[s]" in text  # its Raises and its units


def test_every_top_level_name_has_a_page_and_every_guide_is_built(site):
    names = set(ftnn.__all__) - REGISTRIES - {"__version__"}
    missing = sorted(n for n in names if not (site / "api" / "generated" / f"ftnn.{n}.html").is_file())
    assert not missing, f"no API page for {missing}: add them to docs/api/index.md"
    for guide in DOCS.glob("*.md"):
        assert (site / f"{guide.stem}.html").is_file(), f"{guide.name} is not in the site"
    assert "joint_limits" in _text(site / "api" / "generated" / "ftnn.Robot.html")


def test_the_controllers_page_has_each_class_and_its_parameters_with_units_and_defaults(site):
    from ftnn import CONTROLLERS

    text = " ".join(_text(site / "api" / "ftnn.controllers.html").split())
    for name in CONTROLLERS:
        cls = CONTROLLERS[name]
        params = cls.Params.__name__
        assert f"class {cls.__module__}.{cls.__name__}" in text, name
        assert f"class {cls.Params.__module__}.{params}(" in text, params  # its signature
    assert "gamma=None" in text and "anti_windup=True" in text  # defaults in the signature
    assert "of eq. (47)" in text and "[1/s² per unit feature]" in text  # units, equations
