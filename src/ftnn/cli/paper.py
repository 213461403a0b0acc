"""``ftnn paper``: reproduce Liu & Zhang's Section 5.1 (or the 5.2 setting) and print Table 1."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .parsing import bars, controller_names


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Register ``paper`` on the subcommands ``sub``."""
    p = sub.add_parser("paper", help="reproduce Liu & Zhang's Section 5.1 (or 5.2) run",
                       parents=[common])
    p.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    p.add_argument("--experiment", action="store_true",
                   help="the Section 5.2 setting: q_d = sin πt, 2 ms control period")
    p.add_argument("--controllers", default="nnftc,nnftc-state,fidc",
                   help="comma-separated runs: nnftc (the printed reading, network on [e; ė]),"
                        " nnftc-state (network on [q; q̇]), ftc, fidc, or any controller "
                        "(default nnftc,nnftc-state,fidc)")
    p.add_argument("--sensitivity", action="store_true",
                   help="also rerun Section 5.1 under each variation of our choices "
                        "(about 2 minutes) and write sensitivity.md")


def command(args: argparse.Namespace) -> int:
    """Run the paper's setting, print its tables, write its files."""
    from .. import paper
    from ..io.files import check_writable

    controllers = tuple(controller_names(args.controllers, extra=tuple(paper.VARIANTS)))
    check_writable(args.out, folder=True)
    with bars(args) as progress:
        study = (paper.sensing_study(controllers, progress=progress.task) if args.experiment
                 else None)
        result = (study[(paper.PERIODS[0], "stated")] if study is not None
                  else paper.run_paper(controllers, progress=progress.task))
    files = paper.write_outputs(result, args.out)
    rows = paper.table1(result.results)
    setting = "Section 5.2 experiment setting" if args.experiment else "Section 5.1 simulation"
    print(f"Liu & Zhang (2013), {setting}: two-link arm, estimated arm as nominal model")
    print(paper.table1_markdown(rows))
    for name, why in result.diverged.items():
        print(f"{name}: {why}")
    if study is not None:
        print(paper.experiment_summary(result.results))
        sensing = paper.sensing_markdown(study)
        print(sensing)
        files["sensing"] = paper.write_sensing(sensing, args.out)
    if "fidc" in controllers and not args.experiment:
        for name in controllers:
            if name != "fidc" and paper.scenario(name).controller == "nnftc":
                print(paper.ordering_line(rows, name))
    print("wall time: " + ", ".join(f"{k} {v:.2f} s" for k, v in result.wall.items()))
    if args.sensitivity:
        from pathlib import Path

        from ..io.files import write_text

        with bars(args) as progress:
            table = paper.sensitivity_markdown(paper.sensitivity(progress=progress.task))
        path = write_text(Path(args.out) / "sensitivity.md", table)
        print("Sensitivity (NNFTC / FIDC), Section 5.1:")
        print(table)
        files["sensitivity"] = path
    print("ftnn: wrote " + ", ".join(str(p) for p in files.values()), file=sys.stderr)
    return 0
