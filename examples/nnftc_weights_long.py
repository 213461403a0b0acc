"""NNFTC's weights over ten minutes of simulated time on the Panda, with and without leakage.

Run: ``python examples/nnftc_weights_long.py [--duration 600] [--log-every 100]
[--leakage 0.02] [--out docs/img/nnftc_weights_10min.png]``.

The learning scenario (20 % inertial error, seed 0, the URDF's friction in the plant, the
default sine disturbance τd = 0.5 sin(10 t) N·m, the default reference) run twice with NNFTC's
defaults: once as the paper has it (no leakage) and once with σ-modification
``θ̂̇ = Γ φ zᵀ − σ θ̂``. Each run keeps every ``--log-every``-th control instant (100: 10 samples
a second, about 12 kB per simulated second) while its metrics still see every instant
(docs/performance.md). The figure, against time: ‖θ̂‖_F (and its 20 s mean), the worst joint's
largest |e| in each 5 s over every control instant (from the running indices), and
RMS(w − ŵ)/RMS(w) over 5 s windows of the logged samples; printed: each run's IAE, RMS error
after 1 s and over the last minute, ‖θ̂‖ at 60 s and at the end, and the wall time.
``--runs DIR`` keeps the two runs and re-plots from them.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ftnn.analysis import metrics
from ftnn.scenario import Scenario, build, simulate_setup
from ftnn.simulation import SimulationResult


def run(duration: float, log_every: int, leakage: float):  # noqa: ANN201
    """One run of the scenario with NNFTC at ``leakage`` [1/s]; (result, wall time [s])."""
    s = Scenario(robot="panda", controller="nnftc", duration=duration, perturb=0.2, seed=0,
                 friction="urdf", disturbance={"type": "sine"}, log_every=log_every,
                 controller_params={"leakage": leakage} if leakage else {})
    start = time.perf_counter()
    result = simulate_setup(build(s))
    return result, time.perf_counter() - start


def windows(t: np.ndarray, x: np.ndarray, window: float, how=np.mean) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """``how`` of ``x`` (rows at the instants ``t``) over consecutive windows of ``window`` s:
    (the windows' ends, the values).
    """
    per = max(1, int(round(window / (t[1] - t[0]))))
    k = (len(t) - 1) // per * per
    return t[per:k + 1:per], how(x[1:k + 1].reshape(k // per, per, *x.shape[1:]), axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0, help="simulated time [s]")
    ap.add_argument("--log-every", type=int, default=100, help="control periods per sample")
    ap.add_argument("--leakage", type=float, default=0.02, help="σ of the second run [1/s]")
    ap.add_argument("--out", default="docs/img/nnftc_weights_10min.png")
    ap.add_argument("--runs", metavar="DIR", help="keep the two runs here (.npz) and reuse "
                                                  "them when they exist (to re-plot)")
    args = ap.parse_args()
    runs = {}
    for label, leakage in (("no leakage (the paper)", 0.0),
                           (f"leakage σ = {args.leakage:g} /s", args.leakage)):
        file = Path(args.runs) / f"leakage_{leakage:g}.npz" if args.runs else None
        if file is not None and file.exists():
            runs[label] = (SimulationResult.load(file), float("nan"))
            continue
        runs[label] = run(args.duration, args.log_every, leakage)
        if file is not None:
            runs[label][0].save(file)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    print(f"{'run':26s} {'IAE sum':>9s} {'RMS e>1s':>10s} {'RMS e, last min':>16s} "
          f"{'‖θ̂‖ at 60 s':>12s} {'‖θ̂‖(T)':>9s} {'wall':>7s}")
    peak = 0.0
    for (label, (r, wall)), color in zip(runs.items(), ("C0", "C1")):
        m = metrics.summary(r, settle=1.0)
        last = metrics.rms_error(r, settle=r.duration - min(60.0, 0.5 * r.duration))
        theta = r.diagnostics["theta_norm"]
        at60 = theta[min(len(theta) - 1, int(round(60.0 / r.log_dt)))]
        print(f"{label:26s} {sum(m['iae']):9.4g} {max(m['rms_error']):10.3g} "
              f"{max(last):16.3g} {at60:12.4g} {theta[-1]:9.4g} {wall:6.1f}s")
        axes[0].plot(r.t, theta, color=color, lw=0.4, alpha=0.5)
        tw, mean = windows(r.t, theta, 20.0)
        axes[0].plot(tw, mean, color=color, lw=2, label=f"{label} (20 s mean)")
        peak = max(peak, float(theta[r.t >= 5.0].max()))
        # the exact max over every control instant of each 5 s (the running indices)
        tw, worst = windows(r.t, r.indices["max_abs_error"].max(axis=1), 5.0, np.max)
        axes[1].semilogy(tw, worst, color=color, lw=1, label=label)
        d = r.diagnostics
        tw, w2 = windows(r.t, (d["w"] ** 2).mean(axis=1), 5.0)
        _, r2 = windows(r.t, ((d["w"] - d["w_hat"]) ** 2).mean(axis=1), 5.0)
        axes[2].semilogy(tw, np.sqrt(r2 / w2), color=color, lw=1, label=label)
    axes[0].set_ylim(0, 1.15 * peak)
    axes[0].set_ylabel("‖θ̂‖_F (after the first 5 s)")
    axes[1].set_ylabel("max_i |e_i| per 5 s [rad]\n(every control instant)")
    axes[2].set_ylabel("RMS(w − ŵ)/RMS(w)\nper 5 s (logged samples)")
    axes[2].set_xlabel("t [s]")
    axes[0].legend(loc="lower right")
    axes[0].set_title(f"NNFTC on the Panda, {args.duration:g} s: URDF friction, sine τd, 20 % "
                      f"model error\none sample every {args.log_every} control periods",
                      fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
