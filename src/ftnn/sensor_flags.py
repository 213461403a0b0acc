"""The command-line flags of the measurement model (:mod:`ftnn.sensors`), one per part.

Each flag sets the key of the same name in the scenario's ``sensors`` table; a flag not given
leaves the file's value.
"""

from __future__ import annotations

import argparse
from typing import Any

from .sensors import VELOCITIES

#: (flag, argparse dest = ``sensors`` key, type, metavar, help).
_FLAGS: tuple[tuple[str, str, Any, str | None, str], ...] = (
    ("--encoder-resolution", "encoder_resolution", float, "RAD",
     "encoder step the controller's positions are quantised to [rad] (default 0: exact)"),
    ("--position-noise", "position_noise", float, "STD",
     "standard deviation of Gaussian noise on the measured positions [rad] (seeded by --seed)"),
    ("--velocity", "velocity", str, None,
     "velocity the controller gets: the true one, the backward difference of the measured "
     "positions, or that difference low-passed at --velocity-cutoff (default exact)"),
    ("--velocity-cutoff", "velocity_cutoff", float, "HZ",
     "cutoff of the first-order velocity filter of --velocity filtered [Hz] (default 100)"),
    ("--delay-steps", "delay_steps", int, "N",
     "computation delay: the torque is applied N control periods after its measurement "
     "(default 0)"),
)


def sensor_flags(p: argparse.ArgumentParser) -> None:
    """Add the measurement-model flags to a command's parser."""
    for flag, dest, kind, metavar, text in _FLAGS:
        if dest == "velocity":
            p.add_argument(flag, dest=dest, choices=list(VELOCITIES), help=text)
        else:
            p.add_argument(flag, dest=dest, type=kind, metavar=metavar, help=text)


def sensor_changes(args: argparse.Namespace) -> dict[str, Any]:
    """The ``sensors`` keys the flags give explicitly."""
    return {dest: getattr(args, dest) for _, dest, *_ in _FLAGS
            if getattr(args, dest, None) is not None}
