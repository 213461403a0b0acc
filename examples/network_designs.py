"""NNFTC's network designs side by side: what each input and layout learns, and what it costs.

Run: ``python examples/network_designs.py [--robots panda,ur10,xarm7] [--learn 6]``.

The learning scenario (nominal model perturbed by 25 %, seed 3, the URDF's friction, the default
sinusoidal disturbance, the default reference). Every design keeps the other defaults (gains from
the bandwidth, Γ from the rule, continuous boundary layer), so only the network differs. Each run
adapts for ``--learn`` seconds, then holds θ̂ for 2 s more (``freeze_after``). Columns: the worst
joint's RMS error from 1 s to the freeze [rad]; RMS(w − ŵ)/RMS(w) over the last 2 s of learning
(0: w estimated, 1: ŵ no better than 0); the same over the 2 s frozen (a network that learned w
as a function of its input keeps it; one that only integrates z, or fits the moment, does not);
the number of nodes.
"""

from __future__ import annotations

import argparse

import numpy as np

from ftnn.errors import SimulationDiverged
from ftnn.scenario import Scenario, build, simulate_setup

#: label → NNFTC parameters (None: the default network).
DESIGNS: dict[str, dict] = {
    "per-joint 5x5 on (q_d, q̇_d) [default]": {},
    "per-joint 5x5 on (q, q̇)": {"input": "state"},
    "per-joint 5x5 on (e, ė)": {"input": "error"},
    "per-joint 3x3 on (q_d, q̇_d)": {"nodes": 3},
    "per-joint 7x7 on (q_d, q̇_d)": {"nodes": 7},
    "diagonal 7 on [q; q̇] (box: the reference's range)": {"input": "state", "layout": "diagonal",
                                                          "nodes": 7},
    "paper: diagonal 5 on raw [e; ė], σ = 10": {"network": "paper"},
}
SCENARIO = dict(perturb=0.25, seed=3, friction="urdf", disturbance={"type": "sine"})


def _ratio(d: dict, k: np.ndarray) -> float:
    """RMS(w − ŵ)/RMS(w) over the samples ``k``."""
    w, r = d["w"][k], d["w"][k] - d["w_hat"][k]
    return float(np.sqrt(np.mean(r**2) / np.mean(w**2)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="panda,ur10,kinova,z1,xarm7,double_pendulum")
    ap.add_argument("--learn", type=float, default=6.0, help="adaptation time [s] (≥ 3)")
    args = ap.parse_args()
    print("| robot | network | RMS e, 1 s to freeze [rad] | RMS(w − ŵ)/RMS(w) learning | "
          "frozen | nodes |\n|---|---|---|---|---|---|")
    for robot in args.robots.split(","):
        for label, params in DESIGNS.items():
            s = Scenario(robot=robot, controller="nnftc", duration=args.learn + 2.0,
                         controller_params={**params, "freeze_after": args.learn}, **SCENARIO)
            setup = build(s)
            c = setup.controller
            nodes = c.m * (c.nv if c.jointwise is not None else 1)
            try:
                res = simulate_setup(setup)
            except SimulationDiverged as exc:
                print(f"| {robot} | {label} | diverged at {exc.time:.3f} s | | | {nodes} |")
                continue
            t, d = res.t, res.diagnostics
            k = (t >= 1.0) & (t < args.learn)
            rms = float(np.sqrt(np.mean(res.error[k] ** 2, axis=0)).max())
            print(f"| {robot} | {label} | {rms:.2e} | "
                  f"{_ratio(d, (t >= args.learn - 2) & (t < args.learn)):.3f} | "
                  f"{_ratio(d, t >= args.learn):.3f} | {nodes} |", flush=True)


if __name__ == "__main__":
    main()
