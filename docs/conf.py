"""Sphinx configuration of the documentation site: docs/*.md (MyST) and the API from the docstrings.

Build: ``.venv/bin/sphinx-build -W --keep-going -b html docs docs/_build/html`` (tests/test_docs.py
builds it the same way), then open ``docs/_build/html/index.html``.
"""

import ftnn

project = "ftnn"
author = "the ftnn developers"
copyright = "2026, the ftnn developers"  # noqa: A001 (Sphinx's name)
version = release = ftnn.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",  # the docstrings' Args:/Returns:/Raises: sections
    "sphinx.ext.mathjax",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "api/generated/*.md"]

# The API pages: one per name of ftnn.__all__ (api/generated/, written at build time, not
# committed; api/index.md) and one per main module (api/ftnn.*.md).
autosummary_generate = True
autosummary_imported_members = False
autodoc_member_order = "bysource"
autodoc_typehints = "description"  # annotations next to each argument, not in a long signature
autodoc_default_options = {"members": True, "show-inheritance": True}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_use_ivar = True  # "Attributes:" as fields: no second description beside a property

myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

html_theme = "alabaster"
html_title = f"ftnn {release}"
html_static_path: list[str] = []


# Each name of ftnn.__all__ is documented once, on its own page (api/generated/ftnn.NAME): the
# module pages skip it, so a cross-reference to it has one target.
_TOP_LEVEL = {id(getattr(ftnn, name)) for name in ftnn.__all__ if name != "__version__"}


def _skip_top_level(app: object, what: str, name: str, obj: object, skip: bool,
                    options: object) -> bool | None:
    return True if what == "module" and id(obj) in _TOP_LEVEL else None


def setup(app: object) -> None:  # noqa: D103
    app.connect("autodoc-skip-member", _skip_top_level)  # type: ignore[attr-defined]
