"""The ``ftnn`` command: a thin layer over the library. ``main(argv) -> exit code``, tested in-process.

Each command is a module of this package with ``add_parser(sub, common)`` and
``command(args) -> int``; :mod:`.parsing` holds what they share. Errors are one line (exit 2);
``--traceback`` (before or after the command) shows the traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .. import __version__
from ..validation import did_you_mean
from . import bench, compare, controllers, inspect, paper, replay, robots, run, sweep
from .parsing import UsageError, guarded, make_parser, terminal_stdout, warnings_to_stderr

DESCRIPTION = """\
Control any URDF manipulator with Liu & Zhang's adaptive neural-network finite-time controller
(NNFTC) and compare it with its baselines; Pinocchio supplies every dynamics term.
"""

EPILOG = """\
examples:
  ftnn paper                                  reproduce the paper's Section 5.1 (Table 1, Figs. 3-4)
  ftnn run --robot ur5 --controller nnftc --perturb 0.3 --disturbance sine
  ftnn run --scenario s.toml --duration 10    a TOML scenario; flags given override its keys
  ftnn compare --robot panda --perturb 0.3 --param nnftc.leakage=0.01
  ftnn compare a.npz b.npz --out DIR          saved runs (run --save) of one robot, overlaid
  ftnn sweep --paper --seeds 25 --perturb 0,0.1,0.2,0.3   Monte Carlo on a process pool
  ftnn robots | ftnn controllers              what can be loaded, and the controllers
  ftnn inspect arm.urdf --lock joint7         what loading a robot did: joints, locks, repairs

'ftnn COMMAND --help' shows a command's options. Errors are one line (exit 2); add --traceback
for the full traceback. A run that diverges exits 3 and still writes what it computed; a sweep
with failed runs exits 4; Ctrl-C exits 130 and SIGTERM 143, keeping the steps computed.
"""

#: The commands in the order of ``ftnn --help``.
COMMANDS = {"run": run, "compare": compare, "paper": paper, "robots": robots, "inspect": inspect,
            "controllers": controllers, "bench": bench, "replay": replay, "sweep": sweep}


def parser() -> argparse.ArgumentParser:
    """The parser of ``ftnn`` and all its commands."""
    p = make_parser(prog="ftnn", description=DESCRIPTION, epilog=EPILOG,
                    raw_text=True)
    p.add_argument("--version", action="version", version=f"ftnn {__version__}")
    p.add_argument("--traceback", action="store_true", help="show the full traceback on errors")
    common = make_parser(add_help=False)  # accepted after the command too
    common.add_argument("--traceback", action="store_true", default=argparse.SUPPRESS,
                        help="show the full traceback on errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS.values():
        module.add_parser(sub, common)
    return p


def _unknown_options(parser: argparse.ArgumentParser, command: str | None, extra: list[str]) -> str:
    """The message for arguments no option takes: each named, with "did you mean" and the valid ones."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    target = sub.choices[command] if command in sub.choices else parser
    valid = sorted({o for a in target._actions for o in a.option_strings if o.startswith("--")})
    flag = next((x.partition("=")[0] for x in extra if x.startswith("-")), extra[0])
    return (f"unrecognized argument(s) {extra}; valid options of '{target.prog}': "
            f"{' '.join(valid)}{did_you_mean(flag, valid)}")


def _takes_json(p: argparse.ArgumentParser, words: Sequence[str]) -> bool:
    """Whether ``words`` name a command that takes ``--json``, and give it (read before, or
    without, a successful parse).
    """
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    command = next((w for w in words if w in sub.choices), None)
    return (command is not None and "--json" in words
            and any("--json" in a.option_strings for a in sub.choices[command]._actions))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ftnn`` command; returns the exit status."""
    p = parser()
    words = list(sys.argv[1:] if argv is None else argv)

    def body() -> int:
        args, extra = p.parse_known_args(argv)
        if extra:
            raise UsageError(_unknown_options(p, getattr(args, "command", None), extra))
        with warnings_to_stderr() as args.urdf_warnings, terminal_stdout():
            return int(COMMANDS[args.command].command(args))

    return guarded(body, traceback="--traceback" in words,
                   json_output=lambda: _takes_json(p, words))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
