"""NNFTC's defaults on every arm: tracking error, torque and what the network learned.

Run: ``python examples/learning_table.py [--robots panda,ur10] [--duration 4] [--json]``.

The scenario of the learning tests (tests/test_learning.py): the nominal model perturbed by 25 %
(seed 3), the URDF's own ``<dynamics>`` friction in the plant, the default sinusoidal disturbance,
the default reference, every controller with its defaults. For each robot that ftnn can load from
example-robot-data (robots whose dynamics another name already gave are skipped) and each
controller, one row: the worst joint's RMS error after 1 s [rad], the largest |τ| [N·m], and for
nnftc RMS(w − ŵ)/RMS(w) over the last 2 s.
"""

from __future__ import annotations

import argparse
import json
import time

from ftnn.analysis import metrics
from ftnn.errors import SimulationDiverged
from ftnn.robot.catalogue import distinct_arms
from ftnn.scenario import Scenario, build, simulate_setup

SCENARIO = dict(perturb=0.25, seed=3, friction="urdf", disturbance={"type": "sine"})


def row(robot: str, controller: str, duration: float) -> dict:
    """One run of the learning scenario: status, worst RMS error after 1 s, max |τ|, residual."""
    setup = build(Scenario(robot=robot, controller=controller, duration=duration, **SCENARIO))
    start = time.perf_counter()
    try:
        result = simulate_setup(setup)
    except SimulationDiverged as exc:
        return {"robot": robot, "controller": controller, "nv": setup.robot.nv,
                "status": f"diverged at t = {exc.time:.3f} s ({exc.joint})"}
    summary = metrics.summary(result, settle=1.0)
    return {"robot": robot, "controller": controller, "nv": setup.robot.nv, "status": "ok",
            "rms_error": max(summary["rms_error"]), "max_torque": max(summary["max_torque"]),
            "residual_ratio": summary.get("residual_ratio_all"),
            "wall_s": time.perf_counter() - start}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", help="comma-separated names (default: every loadable arm)")
    ap.add_argument("--controllers", default="nnftc,ftc,computed-torque")
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    robots = args.robots.split(",") if args.robots else list(distinct_arms())
    rows = []
    if not args.json:
        print("| robot | n | controller | RMS e after 1 s [rad] | max abs τ [N·m] | "
              "RMS(w − ŵ)/RMS(w) |\n|---|---|---|---|---|---|")
    for robot in robots:
        for controller in args.controllers.split(","):
            r = row(robot, controller, args.duration)
            rows.append(r)
            if not args.json:
                if r["status"] != "ok":
                    print(f"| {robot} | {r['nv']} | {controller} | {r['status']} | | |", flush=True)
                    continue
                res = "" if r["residual_ratio"] is None else f"{r['residual_ratio']:.3f}"
                print(f"| {robot} | {r['nv']} | {controller} | {r['rms_error']:.2e} | "
                      f"{r['max_torque']:.3g} | {res} |", flush=True)
    if args.json:
        print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
