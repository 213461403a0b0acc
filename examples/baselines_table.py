#!/usr/bin/env python3
"""RMS tracking error of all six controllers on every serial example-robot-data arm, default gains.

The experiment of issue 14 (pure model error): ``--perturb 0.25 --seed 3``, no friction, no
disturbance, 4 s, the robot's default reference; the RMS error over joints after 1 s [rad]::

    python examples/baselines_table.py                   # every serial arm + tests/fixtures chain
    python examples/baselines_table.py --robots panda,ur5 --bandwidth 50 --json table.json

The "before" column of docs/tuning.md is the same script on the sources before issue 14::

    mkdir /tmp/before && git archive 0d31ea5 src robots | tar -x -C /tmp/before
    PYTHONPATH=/tmp/before/src python examples/baselines_table.py   # no --bandwidth there

An *arm* here is what ``load_robot`` accepts from example-robot-data whose reduced model is one
serial chain (each joint's parent is the previous joint): hands, humanoid torsos and dual-arm
robots are trees and left out. Robots whose reduced models are identical (``panda_collision`` and
``panda``; example-robot-data's ``ur3`` loads ``ur5_robot.urdf``) are run once, under the first
name, the others given in brackets. Every controller uses its default gains (the tuning rule of
``docs/tuning.md``); ``--bandwidth`` sets ω for all of them at once.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

CONTROLLERS = ("nnftc", "ftc", "fidc", "computed-torque", "pd-gravity", "slotine-li")
FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures"


def serial_arms() -> dict[str, list[str]]:
    """example-robot-data names that load as one serial chain → the names of identical models."""
    from ftnn.robot.catalogue import distinct_arms

    return distinct_arms(serial=True)


def run_one(job: tuple[str, str, float | None, float, float]) -> dict:
    """One run: robot, controller, bandwidth (None = default), duration, control period."""
    from ftnn.analysis import metrics
    from ftnn.errors import SimulationDiverged
    from ftnn.scenario import Scenario, build, simulate_setup

    try:
        from ftnn.analysis.tables import controller_gains
    except ImportError:
        try:  # an ftnn from before the CLI package
            from ftnn.cli import controller_gains
        except ImportError:  # an ftnn from before issue 14
            def controller_gains(controller):
                return {}

    robot, controller, bandwidth, duration, control_dt = job
    extra = {} if bandwidth is None else {"bandwidth": bandwidth}
    scenario = Scenario(robot=robot, controller=controller, duration=duration, perturb=0.25,
                        seed=3, friction="none", control_dt=control_dt, **extra)
    setup = build(scenario)
    row = {"robot": robot, "controller": controller,
           "bandwidth": getattr(setup.controller, "bandwidth", float("nan")),
           "gains": controller_gains(setup.controller)}
    try:
        result = simulate_setup(setup)
    except SimulationDiverged as exc:
        row.update(status=f"diverged at {exc.time:.3f} s", rms=float("inf"),
                   max_torque=float("inf"))
        return row
    m = metrics.summary(result, settle=1.0)
    row.update(status="ok", rms=float(np.sqrt(np.mean(np.square(m["rms_error"])))),
               max_joint_rms=float(max(m["rms_error"])), max_torque=float(max(m["max_torque"])))
    return row


def main(argv: list[str] | None = None) -> int:
    """Print the table (Markdown); optionally write the rows as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", help="comma-separated (default: every serial arm + fixtures)")
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    parser.add_argument("--bandwidth", type=float, default=None, help="ω [rad/s] for all")
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--control-dt", type=float, default=1e-3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--json", type=Path, help="write the rows here")
    args = parser.parse_args(argv)
    aliases: dict[str, list[str]] = {}
    if args.robots:
        robots = args.robots.split(",")
    else:
        aliases = serial_arms()
        robots = [*aliases, *(str(FIXTURES / n) for n in ("light_chain5.urdf", "heavy_chain3.urdf"))]
    controllers = args.controllers.split(",")
    jobs = [(r, c, args.bandwidth, args.duration, args.control_dt)
            for r in robots for c in controllers]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(run_one, jobs))
    omega = rows[0]["bandwidth"] if rows else float("nan")
    print("RMS error over the joints after 1 s [rad] (perturb 0.25, seed 3, no friction, no "
          f"disturbance, {args.duration:g} s, control period {args.control_dt:g} s, "
          f"bandwidth {omega:g} rad/s)")
    print("| robot | " + " | ".join(controllers) + " |")
    print("|---|" + "---|" * len(controllers))
    for robot in robots:
        cells = []
        for r in rows:
            if r["robot"] == robot:
                cells.append(f"{r['rms']:.2g}" if r["status"] == "ok" else "diverged")
        same = f" (= {', '.join(aliases[robot])})" if aliases.get(robot) else ""
        print(f"| {Path(robot).stem}{same} | " + " | ".join(cells) + " |")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, allow_nan=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
