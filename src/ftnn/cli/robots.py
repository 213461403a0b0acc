"""``ftnn robots``: the robot names that can be loaded, their controlled joints, and why a name
is not a controllable arm.
"""

from __future__ import annotations

import argparse
from typing import Any


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Register ``robots`` on the subcommands ``sub``."""
    sub.add_parser("robots", help="list the robot names, their controlled joints, and why a "
                   "name is not a controllable arm", parents=[common])


def command(args: argparse.Namespace) -> int:
    """Print the catalogue."""
    from ..analysis.tables import robots_listing
    from ..robot import catalogue

    print(robots_listing(catalogue()))
    return 0
