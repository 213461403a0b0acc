"""What the command line needs of the user references: ``--reference TYPE`` with repeatable
``--reference-param KEY=VALUE`` turned into a scenario's ``reference`` table, and the task-space
results as text (the terminal line of ``ftnn run``, the table of ``ftnn compare``).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ..errors import ParameterError
from ..scenario.record import spec_type

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["parse_value", "reference_changes", "reference_flags", "reference_spec", "task_line",
           "task_table"]


def reference_flags(p: argparse.ArgumentParser) -> None:
    """``--reference TYPE``, ``--reference-param KEY=VALUE`` (repeatable), ``--blend S`` and
    ``--initial-offset RAD``: each given overrides the scenario file's.
    """
    from ..trajectories import REFERENCES

    p.add_argument("--reference", choices=list(REFERENCES), metavar="TYPE",
                   help=f"the reference: {', '.join(REFERENCES)} (docs/tasks.md; default: a "
                        "sinusoid about home)")
    p.add_argument("--reference-param", action="append", default=[], metavar="KEY=VALUE",
                   help="a key of the reference, e.g. radius=0.05 or end=[0.5,0,0.4] (repeatable; "
                        "TOML values, bare words are strings)")
    p.add_argument("--blend", type=float, metavar="SECONDS",
                   help="blend the reference from the initial state into its path over SECONDS "
                        "(default 0.5 for waypoints, file and task space; 0 for the others)")
    p.add_argument("--initial-offset", type=float, metavar="RAD",
                   help="start every joint RAD off the reference (default 0.1 for the "
                        "demonstration references, 0 for waypoints, file and task space)")


def reference_changes(args: argparse.Namespace, base: Scenario) -> dict[str, Any]:
    """The scenario changes of :func:`reference_flags`' options (those given)."""
    changes: dict[str, Any] = {}
    spec = reference_spec(base.reference, args.reference, args.reference_param)
    if spec is not None:
        changes["reference"] = spec
    for flag in ("blend", "initial_offset"):
        if getattr(args, flag) is not None:
            changes[flag] = getattr(args, flag)
    return changes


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
