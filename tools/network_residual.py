#!/usr/bin/env python3
"""NNFTC's network residual RMS(w − ŵ)/RMS(w) per joint on four robots (issue 30, item 3).

An 8 s run of the default demonstration (reference, start, gains) with a 30 % error of the
nominal inertias (seed 0), the URDF's friction and the sine disturbance of
``tools/robots_table.py`` (0.1 N·m, or 1 rad/s² · M_ii on a light joint; ω = 1 rad/s), on the
Panda, the UR5, the gantry fixture (``tests/fixtures/units_gantry.urdf``: a rail, a revolute
shoulder, a quill) and two light robots: the Allegro hand (links of 1e-5 kg·m², loaded with
``repair_inertia``) and the light 5-link chain fixture (``tests/fixtures/light_chain5.urdf``). The ratio
is taken over the last 2 s (:func:`ftnn.analysis.metrics.network_residual`); a joint whose
RMS(w) is below :data:`FLOOR` × the largest RMS(w) of the joints of its unit is *negligible*
(printed in brackets): there, ŵ's error is small next to what the other joints learn::

    python tools/network_residual.py
    PYTHONPATH=before/src python tools/network_residual.py      # before
    python tools/network_residual.py --robots allegro_right_hand --friction none
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ("panda", "ur5", str(ROOT / "tests" / "fixtures" / "units_gantry.urdf"),
          "allegro_right_hand", str(ROOT / "tests" / "fixtures" / "light_chain5.urdf"))
#: A joint's w is negligible below this fraction of the largest RMS(w) among the joints of its unit.
FLOOR = 0.02


def _table_module():
    spec = importlib.util.spec_from_file_location("robots_table", ROOT / "tools" / "robots_table.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def residuals(robot: str, duration: float = 8.0, friction: str = "urdf", **params) -> dict:
    """Per joint: RMS(w) over the last 2 s, the ratio, whether negligible; and ‖θ̂‖ peak."""
    from ftnn.errors import SimulationDiverged
    from ftnn.scenario import Scenario, build, simulate_setup

    table = _table_module()
    repair = robot.startswith("allegro")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        loaded = table._load(robot, repair)
        s = Scenario(robot=robot, controller="nnftc", duration=duration, perturb=0.3, seed=0,
                     friction=friction, repair_inertia=repair, controller_params=params,
                     disturbance={"type": "sine", "omega": 1.0,
                                  "amplitude": table.disturbance_amplitude(loaded)})
        try:
            result = simulate_setup(build(s))
        except SimulationDiverged as exc:
            return {"robot": Path(robot).stem, "status": f"diverged at {exc.time:.3f} s"}
    t = result.t
    last = t >= t[-1] - 2.0
    w, w_hat = result.diagnostics["w"][last], result.diagnostics["w_hat"][last]
    rms_w = np.sqrt(np.mean(w**2, axis=0))
    ratio = np.sqrt(np.mean((w - w_hat) ** 2, axis=0)) / np.where(rms_w > 0, rms_w, np.nan)
    units = ["m" if j.shortname().startswith("JointModelP") else "rad"
             for j in list(loaded.model.joints)[1:]]
    negligible = np.zeros(len(rms_w), dtype=bool)
    for u in set(units):
        idx = np.array([x == u for x in units])
        negligible[idx] = rms_w[idx] < FLOOR * rms_w[idx].max()
    theta = result.diagnostics.get("theta_norm")
    return {"robot": Path(robot).stem, "status": result.status, "joints": list(result.joint_names),
            "rms_w": rms_w.tolist(), "ratio": ratio.tolist(), "negligible": negligible.tolist(),
            "theta_peak": None if theta is None else float(np.max(theta))}


def main(argv: list[str] | None = None) -> int:
    """Print one line per robot: each joint's ratio, negligible ones in brackets."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default=",".join(ROBOTS))
    ap.add_argument("--duration", type=float, default=8.0)
    ap.add_argument("--friction", default="urdf", help="the plant's friction: urdf or none")
    args = ap.parse_args(argv)
    for robot in args.robots.split(","):
        r = residuals(robot, args.duration, args.friction)
        if r["status"] != "ok":
            print(f"{r['robot']}: {r['status']}")
            continue
        cells = [f"[{x:.2g}]" if n else f"{x:.2g}" for x, n in zip(r["ratio"], r["negligible"])]
        worst = max((x for x, n in zip(r["ratio"], r["negligible"]) if not n), default=np.nan)
        print(f"{r['robot']}: worst {worst:.3g}; per joint {' '.join(cells)}; peak ‖θ̂‖ "
              f"{r['theta_peak']:.3g}" if r["theta_peak"] is not None else "")
    return 0


if __name__ == "__main__":
    sys.exit(main())
