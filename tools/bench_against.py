"""Compare the checkout with an earlier commit in one process: NNFTC's control step and its loop.

Run from a checkout: ``python tools/bench_against.py REV [--robot panda] [--repeats 5]``.

The package of commit ``REV`` (``git archive``) is imported as ``ftnn_old`` beside this one, both
build the bench scenario (:func:`ftnn.bench.bench_scenario`), and the two are timed interleaved:
NNFTC's ``compute`` call by call on the same states, then run by run the bare loop
(:func:`ftnn.bench.bare_loop`), the old loop and the new one. Printed: the step medians, the loop
medians and ratios to the bare loop (each loop's own ``wall_time``, and the whole
``simulate_setup`` call), and how far the two runs' q and τ differ.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def old_package(rev: str, into: Path) -> None:
    """Extract ``src/ftnn`` and ``robots`` of ``rev`` as the package ``ftnn_old`` under ``into``."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src/ftnn", "robots"],
                             check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    (into / "src" / "ftnn").rename(into / "ftnn_old")
    shutil.move(str(into / "robots"), str(into / "ftnn_old" / "robots"))


def _largest_difference(old, new) -> float:  # type: ignore[no-untyped-def]
    """The largest |Δ| between two results over every logged array, diagnostic and running index (inf
    where one has a name the other lacks or the shapes differ).
    """
    from ftnn.simulation.result import ARRAYS

    pairs = [(getattr(old, name), getattr(new, name)) for name in ARRAYS]
    for a, b in ((old.diagnostics, new.diagnostics), (old.indices, new.indices)):
        if list(a) != list(b):
            return float("inf")
        pairs += [(a[k], b[k]) for k in a]
    worst = 0.0
    for x, y in pairs:
        if np.shape(x) != np.shape(y):
            return float("inf")
        if np.size(x):
            worst = max(worst, float(np.max(np.abs(np.asarray(x) - np.asarray(y)))))
    return worst


def main() -> None:
    """Parse the arguments, time both packages interleaved, print the comparison."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="the earlier commit (e.g. 9ff99de)")
    ap.add_argument("--robot", default="panda")
    ap.add_argument("--repeats", type=int, default=5, help="runs of each loop (1 s each)")
    ap.add_argument("--calls", type=int, default=3000, help="timed control steps of each")
    ap.add_argument("--log-every", type=int, default=None, metavar="N",
                    help="also time this checkout's loop logging every N-th instant (a third "
                         "loop, interleaved with the others)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    tmp = Path(tempfile.mkdtemp(prefix="ftnn_old_"))
    old_package(args.rev, tmp)
    sys.path.insert(0, str(tmp))
    import ftnn_old  # type: ignore[import-not-found]
    from ftnn_old.bench import measure as old_m  # type: ignore[import-not-found]

    import ftnn
    from ftnn.bench import measure as new_m

    def setup(pkg, m):  # type: ignore[no-untyped-def]
        return pkg.scenario.build(m.bench_scenario(args.robot, "nnftc", 1.0))

    new_s, old_s = setup(ftnn, new_m), setup(ftnn_old, old_m)
    calls = []
    for s, m in ((old_s, old_m), (new_s, new_m)):
        qs, vs, refs = m.step_inputs(s, args.calls)
        s.controller.plan(s.reference, 1.0)
        s.controller.reset()
        calls.append(lambda k, c=s.controller, qs=qs, vs=vs, refs=refs:
                     c.compute(k * 1e-3, qs[k], vs[k], refs[k]))
    step = np.median(new_m.interleaved(calls, args.calls), axis=1) * 1e6
    print(f"{args.robot}: NNFTC control step, median of {args.calls} interleaved calls [µs]: "
          f"{args.rev} {step[0]:.1f}, this checkout {step[1]:.1f} (ratio {step[1] / step[0]:.3f})")
    bare = ftnn.scenario.build(new_m.bare_scenario(new_m.bench_scenario(args.robot, "nnftc", 1.0)))
    loops = [(ftnn_old, old_m, None), (ftnn, new_m, None)]
    if args.log_every:
        loops.append((ftnn, new_m, args.log_every))
    rows = []
    for rep in range(args.repeats):
        _, wall_bare = new_m.bare_loop(bare)
        row = [wall_bare]
        results = []
        for pkg, m, every in loops:
            s = setup(pkg, m)
            if every is not None:
                s = pkg.scenario.build(s.scenario.replace(log_every=every))
            t0 = time.perf_counter()
            r = pkg.scenario.simulate_setup(s)
            row += [r.wall_time, time.perf_counter() - t0]
            results.append(r)
        rows.append(row)
        if rep == 0:
            old, new = results[:2]
            dq = np.max(np.abs(old.q - new.q))
            dtau = np.max(np.abs(old.tau - new.tau)) / np.max(np.abs(old.tau))
            print(f"  the two runs: max |Δq| {dq:.2e} rad, max |Δτ| / max |τ| {dtau:.2e}")
            print(f"  max |Δ| over every array, diagnostic and index: {_largest_difference(old, new):.2e}")
            if args.log_every:
                dq = np.max(np.abs(old.q[::args.log_every] - results[2].q))
                print(f"  logged every {args.log_every}: max |Δq| {dq:.2e} rad at its samples")
    w = np.array(rows)
    print(f"  loops [s per simulated s], medians of {args.repeats}: bare {np.median(w[:, 0]):.4f}, "
          f"{args.rev} {np.median(w[:, 1]):.4f}, this checkout {np.median(w[:, 3]):.4f}")
    for label, old_col, new_col in (("the loop (wall_time)", 1, 3),
                                    ("the whole simulate_setup call", 2, 4)):
        every = (f", logging every {args.log_every}: {np.median(w[:, new_col + 2] / w[:, 0]):.2f}"
                 if args.log_every else "")
        print(f"  {label} / bare loop, median of per-run ratios: {args.rev} "
              f"{np.median(w[:, old_col] / w[:, 0]):.2f}, this checkout "
              f"{np.median(w[:, new_col] / w[:, 0]):.2f}{every}")


if __name__ == "__main__":
    main()
