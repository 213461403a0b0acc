"""``ftnn controllers``: the controller names, each with its one-line description."""

from __future__ import annotations

import argparse
from typing import Any


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Register ``controllers`` on the subcommands ``sub``."""
    sub.add_parser("controllers", help="list the controllers", parents=[common])


def command(args: argparse.Namespace) -> int:
    """Print the controllers."""
    from ..analysis.tables import controllers_listing
    from ..controllers import CONTROLLERS

    print(controllers_listing(CONTROLLERS))
    return 0
