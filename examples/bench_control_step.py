"""Cost of one control step: NNFTC / FTC ``compute()`` on the Panda next to its Pinocchio calls.

Run: ``PYTHONPATH=src python examples/bench_control_step.py [--calls 5000] [--robot panda]``.

Every row is the median over ``--calls`` timed calls (``time.perf_counter`` around each call),
all measured in the same process and interleaved round-robin, so that they share the machine's
state. The controller's step makes exactly one ``crba`` and one ``nonLinearEffects`` call; the
rest of its time is NumPy and Python overhead (difference, Sig, φ̇, RBF features, θ̂ update).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from ftnn.controllers import make_controller
from ftnn.robot import load_robot
from ftnn.trajectories import Reference, default_reference
from ftnn.uncertainty import perturb


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="panda")
    ap.add_argument("--calls", type=int, default=5000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    robot = load_robot(args.robot)
    model = perturb(robot.model, 0.3, args.seed)  # the controller's nominal model
    data = model.createData()
    nnftc = make_controller("nnftc", model)
    ftc = make_controller("ftc", model)
    ref_traj = default_reference(robot.home(), robot.joint_range())
    rng = np.random.default_rng(args.seed)
    n = args.calls
    dt = 1e-3
    # Pre-computed inputs: references along the trajectory, states near them.
    refs, qs, vs = [], [], []
    for k in range(n):
        qd, vd, ad = ref_traj.evaluate(k * dt)
        refs.append(Reference(robot.configuration(qd), vd, ad))
        qs.append(robot.configuration(qd + 0.01 * rng.standard_normal(robot.nv)))
        vs.append(vd + 0.05 * rng.standard_normal(robot.nv))

    rows = {name: np.empty(n) for name in
            ("pin.crba", "pin.nonLinearEffects", "crba + nonLinearEffects",
             "NNFTC.compute", "NNFTC.diagnostics", "FTC.compute")}
    clock = time.perf_counter
    nnftc.reset()
    ftc.reset()
    for k in range(n):
        q, v, ref, t = qs[k], vs[k], refs[k], k * dt
        t0 = clock()
        pin.crba(model, data, q)
        t1 = clock()
        pin.nonLinearEffects(model, data, q, v)
        t2 = clock()
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        t3 = clock()
        nnftc.compute(t, q, v, ref)
        t4 = clock()
        nnftc.diagnostics()
        t5 = clock()
        ftc.compute(t, q, v, ref)
        t6 = clock()
        for name, dt_call in zip(rows, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5)):
            rows[name][k] = dt_call

    print(f"{args.robot}: nv = {robot.nv}, RBF nodes m = {nnftc.network.m}, input dim = "
          f"{nnftc.network.dim}, {n} calls, median [µs]")
    print(f"{'call':<26}{'median':>9}{'p10':>9}{'p90':>9}")
    for name, x in rows.items():
        us = 1e6 * x
        print(f"{name:<26}{np.median(us):>9.2f}{np.percentile(us, 10):>9.2f}"
              f"{np.percentile(us, 90):>9.2f}")
    share = np.median(rows["crba + nonLinearEffects"]) / np.median(rows["NNFTC.compute"])
    print(f"Pinocchio share of NNFTC.compute: {100 * share:.0f} %")


if __name__ == "__main__":
    main()
