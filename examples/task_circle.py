"""A gripper draws a circle: the tutorial of docs/tasks.md as one script.

Panda (the hand's TCP frame, ``panda_hand_tcp``) and UR5 (``tool0``) follow a 10 cm circle
(radius 5 cm) with a 4 s period, horizontal, through the frame's initial position, the
orientation held; the nominal model 25 % off, the URDF's friction, a sinusoidal disturbance.
NNFTC, FTC and computed torque side by side; prints the task-space table (mm) and writes one
figure per arm (the path against the target, the error against time).

    python examples/task_circle.py [--out DIR] [--duration 5]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ftnn.analysis.task_report import plot_task, task_markdown, task_rows
from ftnn.scenario import Scenario, run
from ftnn.simulation import SimulationResult

CONTROLLERS = ("nnftc", "ftc", "computed-torque")
#: A UR5 posture away from its singularities (its mid-range home is the stretched-out arm).
UR5_START = [0.0, -1.3, 1.6, -1.87, -1.57, 0.0]
CIRCLE = {"type": "circle", "radius": 0.05, "period": 4.0}
ARMS = {"panda": {}, "ur5": {"start": UR5_START}}


def circle_runs(robot: str, duration: float) -> dict[str, SimulationResult]:
    """The three controllers on ``robot``'s circle (seed 0)."""
    results = {}
    for name in CONTROLLERS:
        scenario = Scenario(robot=robot, controller=name, perturb=0.25, friction="urdf",
                            disturbance={"type": "sine"}, duration=duration,
                            reference={**CIRCLE, **ARMS[robot]})
        t0 = time.perf_counter()
        results[name] = run(scenario)
        print(f"{robot} {name}: {time.perf_counter() - t0:.1f} s", flush=True)
    return results


def main() -> None:
    """Run both arms, print the tables, write the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/task_circle", help="folder of the figures")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time [s]")
    args = parser.parse_args()
    out = Path(args.out)
    for robot in ARMS:
        results = circle_runs(robot, args.duration)
        print(f"\n{robot}: 10 cm circle, 4 s period; perturb 0.25, URDF friction, sine "
              f"disturbance; errors after the first second\n")
        print(task_markdown(task_rows(results, settle=1.0)))
        path = plot_task(results, out / f"tasks_circle_{robot}.png",
                         f"{robot}, 10 cm circle in 4 s", settle=1.0)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
