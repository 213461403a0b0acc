"""One escaping function per output format, for text that came from a file.

Such text is a URDF's robot, link, joint and frame names, a saved run's provenance (controller,
plant, scenario), a label built from them, a path. Every shareable output passes such text
through the function of its format, and only such text (the output's own markup stays):

- :func:`html_text`: HTML text or an attribute value (the ``--html`` export, the live viewer).
- :func:`markdown_text`: a Markdown table cell or a line of prose (``table.md``, ``task.md``,
  ``summary.md``, the tables ``ftnn compare`` prints).
- :func:`csv_cell`: a CSV text cell (``table.csv``, ``task.csv``): formula injection defused.
- :func:`mpl_text`: a matplotlib title, label or legend entry (``$`` is not mathtext).
- :func:`terminal_text`: what the ``ftnn`` command prints (its tables, header, warnings and
  errors): no escape sequence reaches the terminal.

Each keeps the text readable: a name ``<b>a|b</b>`` reads the same in the rendered page, table
or figure; only its markup is inert. Control characters (a newline written ``&#10;`` in an XML
attribute) become spaces in every format, so a name stays on its line.
"""

from __future__ import annotations

import html
import re

__all__ = ["CSV_FORMULA_STARTS", "csv_cell", "html_text", "markdown_text", "mpl_text",
           "terminal_text"]

#: C0 and C1 control characters and DEL (a name written with ``&#10;`` holds a newline).
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")

#: The control characters a terminal acts on, all but the line break and the tab.
_TERMINAL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")

#: Characters Markdown (CommonMark and GitHub's tables) reads as markup, each written with a
#: backslash: HTML tags and entities, links and images, code, emphasis, strikethrough, math,
#: the cell separator, and the backslash itself. ``_`` is handled apart (:func:`markdown_text`).
_MARKDOWN = re.compile(r"([\\`*\[\]<>|~$&])")
#: An underscore that can open or close emphasis: not between two letters or digits
#: (``panda_joint1`` stays as it is, ``_x_`` does not).
_UNDERSCORE = re.compile(r"(?<![0-9A-Za-z])_|_(?![0-9A-Za-z])")

#: What a spreadsheet reads as the start of a formula in a cell (OWASP's CSV injection list).
CSV_FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def _plain(text: object) -> str:
    """``text`` as a string with each control character a space."""
    return _CONTROL.sub(" ", str(text))


def html_text(text: object) -> str:
    """``text`` for HTML: ``& < > " '`` as entities, control characters as spaces. Safe as
    element content and as a quoted attribute value.
    """
    return html.escape(_plain(text), quote=True)


def markdown_text(text: object) -> str:
    r"""``text`` for Markdown, in a table cell or a line: every markup character written with a
    backslash (CommonMark renders ``\<`` as ``<``, so the name reads as it is; no tag, link or
    cell break is made), control characters as spaces.
    """
    escaped = _MARKDOWN.sub(r"\\\1", _plain(text))
    return _UNDERSCORE.sub(r"\\_", escaped)


def csv_cell(text: object) -> str:
    """``text`` for a CSV text cell: control characters as spaces (a lone carriage return
    would break the row in readers), and a leading ``'`` when it starts as a formula would
    (:data:`CSV_FORMULA_STARTS`), so a spreadsheet shows it as text instead of evaluating it.
    The CSV writer quotes commas and quotes; numbers are not passed here (``-0.5`` stays a
    number).
    """
    s = _plain(text)
    return f"'{s}" if s.startswith(CSV_FORMULA_STARTS) else s


def mpl_text(text: object) -> str:
    """``text`` for a matplotlib text (title, axis label, legend entry): each ``$`` escaped, so
    that no mathtext is parsed (an unbalanced or invalid formula would fail the figure) and the
    text is drawn as written; control characters as spaces.
    """
    return _plain(text).replace("$", r"\$")


def terminal_text(text: object) -> str:
    r"""``text`` for a terminal: each control character but ``\n`` and ``\t`` written as its
    ``\xNN`` escape (ESC, the C1 CSI, a carriage return, a backspace, a bell), so that a name
    holding an escape sequence is printed as text instead of moving the cursor, clearing the
    screen or retitling the window.
    """
    return _TERMINAL.sub(lambda m: f"\\x{ord(m.group()):02x}", str(text))
