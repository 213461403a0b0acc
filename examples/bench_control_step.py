"""Cost of one control step on one robot: every controller next to Pinocchio's own calls.

Run: ``PYTHONPATH=src python examples/bench_control_step.py [--calls 5000] [--robot panda]``.

The control-step part of ``ftnn bench`` (:func:`ftnn.bench.run_bench` with ``loops=False``) on
one robot: every row is the median over ``--calls`` timed calls, all interleaved round-robin in
the same process, with NNFTC in its default and the paper's network, its ``diagnostics()`` and
the node sweep. ``ftnn bench`` adds the closed loops and the other robots (docs/performance.md).
"""

from __future__ import annotations

import argparse

from ftnn.bench import format_bench, run_bench


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="panda")
    ap.add_argument("--calls", type=int, default=5000)
    args = ap.parse_args()
    print(format_bench(run_bench(robots=[args.robot], main_robot=args.robot, calls=args.calls,
                                 loops=False)))


if __name__ == "__main__":
    main()
