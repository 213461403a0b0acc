"""The ``ftnn`` command (``ftnn = "ftnn.cli:main"``, ``python -m ftnn``): :mod:`.main` builds the
parser and dispatches to one module per command (:mod:`.run`, :mod:`.compare`, :mod:`.paper`,
:mod:`.sweep`, :mod:`.robots`, :mod:`.inspect`, :mod:`.controllers`, :mod:`.bench`,
:mod:`.replay`), which share :mod:`.parsing`. The library does the work and formats the tables
(:mod:`ftnn.analysis.tables`, :mod:`ftnn.analysis.report`); a command parses and prints.

May import: everything; nothing imports it.
"""

from .main import main

__all__ = ["main"]
