"""``ftnn bench``: the control step of every controller and the closed loop timed against a
bare Pinocchio loop, in one run.
"""

from __future__ import annotations

import argparse
from typing import Any

from .flag_types import count_type, number_type
from .parsing import bars, comma_list, json_flag, json_text


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Register ``bench`` on the subcommands ``sub``."""
    p = sub.add_parser("bench", help="time the control step of every controller and the "
                       "closed loop against a bare Pinocchio loop, in one run",
                       parents=[common])
    p.add_argument("--quick", action="store_true",
                   help="a tiny bench (two-link arm, a few calls) to check that it runs")
    p.add_argument("--robots", help="comma-separated robots (default two_link_planar,ur5,"
                                    "panda,baxter); the Panda, whose loop is broken down "
                                    "and whose nodes are swept, is added (with --quick: "
                                    "the first robot is)")
    p.add_argument("--calls", type=count_type("--calls", maximum=10**7),
                   help="timed control steps per row (default 2000)")
    p.add_argument("--duration", type=number_type("--duration", minimum=1e-3, maximum=3600.0),
                   help="simulated seconds per loop run (default 1)")
    p.add_argument("--repeats", type=count_type("--repeats", maximum=1000),
                   help="runs of each loop (default 5)")
    p.add_argument("--nodes", help="NNFTC nodes per axis to sweep, comma-separated "
                                   "(default 3,5,7,9; '' for none)")
    json_flag(p)


def command(args: argparse.Namespace) -> int:
    """Run the bench; print its tables (or JSON)."""
    from ..bench import format_bench, run_bench
    from ..bench.suite import bench_settings

    robots = comma_list("--robots", args.robots, str) if args.robots else None
    given = {"robots": robots, "calls": args.calls,
             "duration": args.duration, "repeats": args.repeats,
             "nodes": None if args.nodes is None else comma_list("--nodes", args.nodes, int)}
    with bars(args) as progress:
        result = run_bench(**bench_settings(args.quick, **given),
                           progress=progress.task("bench", unit="robot"))
    print(json_text({"status": "ok", **result.as_dict()}) if args.json else format_bench(result))
    return 0
