"""What the command line needs of the user references: ``--reference TYPE`` with repeatable
``--reference-param KEY=VALUE`` turned into a scenario's ``reference`` table (the task-space
results as text are :func:`ftnn.analysis.task_report.task_section`).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ..errors import ParameterError
from ..scenario.record import spec_type
from ..validation import shown
from .flag_types import number_type

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["mark_reference_params", "parse_value", "reference_changes", "reference_flags",
           "reference_spec"]


def reference_flags(p: argparse.ArgumentParser) -> None:
    """``--reference TYPE``, ``--reference-param KEY=VALUE`` (repeatable), ``--blend S`` and
    ``--initial-offset OFFSET``: each given overrides the scenario file's.
    """
    from ..references.trajectories import REFERENCES

    p.add_argument("--reference", choices=list(REFERENCES), metavar="TYPE",
                   help=f"the reference: {', '.join(REFERENCES)} (docs/tasks.md; default: a "
                        "sinusoid about home)")
    p.add_argument("--reference-param", action="append", default=[], metavar="KEY=VALUE",
                   help="a key of the reference, e.g. radius=0.05 or end=[0.5,0,0.4] (repeatable; "
                        "TOML values, bare words are strings)")
    p.add_argument("--blend", type=number_type("--blend"), metavar="SECONDS",
                   help="blend the reference from the initial state into its path over SECONDS "
                        "(default 0.5 for waypoints, file and task space; 0 for the others)")
    p.add_argument("--initial-offset", type=number_type("--initial-offset"), metavar="OFFSET",
                   help="start every joint OFFSET off the reference [rad; m on a prismatic "
                        "joint] (default 0.1 for the demonstration references, at most a "
                        "quarter of a joint's range; 0 for waypoints, file and task space)")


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


def mark_reference_params(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """``scenario`` with each key given by ``--reference-param KEY=VALUE`` marked as given there
    (:meth:`ftnn.Scenario.origin`: messages then name the option, not the scenario file).
    """
    keys = [f"reference.{item.partition('=')[0].strip()}" for item in args.reference_param]
    return scenario.with_origin("--reference-param", keys) if keys else scenario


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
    except RecursionError:
        raise ParameterError(f"the value {shown(text)} is nested too deeply to read") from None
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
        try:
            spec[key.strip()] = parse_value(value.strip())
        except ParameterError as exc:
            raise ParameterError(f"--reference-param {key.strip()}: {exc}") from None
    return spec
