"""``ftnn replay RUN.npz``: a saved run (``ftnn run --save``) replayed live in meshcat, or
written as a standalone HTML animation (:mod:`ftnn.viz.playback`).
"""

from __future__ import annotations

import argparse
from typing import Any

from .parsing import bars, view_flags, view_options


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Register ``replay`` on the subcommands ``sub``."""
    p = sub.add_parser("replay", help="replay a saved run (--save) live in meshcat, or "
                       "write it as a standalone HTML animation", parents=[common])
    p.add_argument("run", metavar="RUN.npz", help="a run saved by 'ftnn run --save'")
    p.add_argument("--html", metavar="FILE.html",
                   help="write a standalone animation instead of replaying live "
                        "(open it as FILE.html#t=SECONDS to show one instant)")
    p.add_argument("--robot", metavar="PATH",
                   help="draw this robot (a URDF path or a robot name) instead of the one saved "
                        "in the run; its moving joints must be the run's")
    view_flags(p)


def command(args: argparse.Namespace) -> int:
    """``ftnn replay RUN.npz [--html FILE] [--robot PATH]``: the saved run live, or as an HTML
    file; its robot from the URDF text the run saved unless ``--robot`` names another.
    """
    from ..errors import ResultFileError
    from ..io.files import check_writable
    from ..viz.playback import check_view_options, load_run, show

    if args.html:
        check_writable(args.html)
    check_view_options(args.fps, args.speed, args.hold)
    result, robot = load_run(args.run, robot=args.robot)
    if result.steps < 1:
        raise ResultFileError(f"{args.run}: the run has no step to show")
    with bars(args) as progress:
        show(result, robot, html=args.html, live=not args.html, **view_options(args),
             progress=progress.task("viewer", unit="frame"))
    return 0
