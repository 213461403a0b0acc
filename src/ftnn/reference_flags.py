"""What the command line needs of the user references: ``--reference TYPE`` with repeatable
``--reference-param KEY=VALUE`` turned into a scenario's ``reference`` table, and the task-space
results as text (the terminal line of ``ftnn run``, the table of ``ftnn compare``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from .errors import ParameterError
from .scenario.record import spec_type

__all__ = ["parse_value", "reference_spec", "task_line", "task_table"]


def parse_value(text: str) -> Any:
    """A ``KEY=VALUE`` value: a TOML value (numbers, ``[..]`` arrays, ``"strings"``, booleans),
    else a JSON one, else the text itself (so ``frame=panda_hand`` needs no quotes).
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        pass
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def reference_spec(base: Mapping[str, Any], kind: str | None,
                   items: Sequence[str]) -> dict[str, Any] | None:
    """The scenario's ``reference`` with ``--reference kind`` and ``--reference-param`` items
    applied (a new type starts from no keys; the same type keeps the file's); None: unchanged.
    """
    if kind is None and not items:
        return None
    same = kind is None or kind == spec_type("reference", base)
    spec: dict[str, Any] = dict(base) if same else {"type": kind}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"--reference-param expects KEY=VALUE, got {item!r}")
        spec[key.strip()] = parse_value(value.strip())
    return spec


def _mm(value: float | None) -> str:
    return "free" if value is None else f"{1e3 * value:.4g}"


def task_line(task: Mapping[str, Any]) -> str:
    """One line of a run's task indices (:func:`ftnn.references.task_metrics.task_summary`), in
    mm and mrad.
    """
    rot = task["orientation_error_max"]
    return (f"task (frame {task['frame']}, after {task['settle_s']:g} s): position error RMS "
            f"{_mm(task['position_error_rms'])} mm, max {_mm(task['position_error_max'])} mm; "
            f"orientation error max {'free' if rot is None else _mm(rot) + ' mrad'}")


def task_table(rows: Sequence[tuple[str, Mapping[str, Any] | None]]) -> list[str]:
    """Markdown lines of (controller, task indices) rows; none when no row has task indices."""
    shown = [(name, t) for name, t in rows if t is not None]
    if not shown:
        return []
    lines = ["", f"Task space, frame {shown[0][1]['frame']}, after {shown[0][1]['settle_s']:g} s:",
             "", "| controller | RMS position error [mm] | max position error [mm] | "
             "max orientation error [mrad] |", "|---|---|---|---|"]
    for name, t in shown:
        lines.append(f"| {name} | {_mm(t['position_error_rms'])} | {_mm(t['position_error_max'])} "
                     f"| {_mm(t['orientation_error_max'])} |")
    return lines
