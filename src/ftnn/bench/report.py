"""Text of a :class:`~ftnn.bench.suite.BenchResult`: the tables ``ftnn bench`` prints."""

from __future__ import annotations

from .suite import PINOCCHIO, BenchResult, StepTiming


def _step_table(rows: tuple[StepTiming, ...], title: str) -> list[str]:
    lines = [title, f"{'robot':<16}{'nv':>3}  {'step':<42}{'nodes':>6}{'median':>9}{'p10':>8}"
                    f"{'p90':>8}  {'/pin':>5}"]
    pin_us = {r.robot: r.median_us for r in rows if r.name == PINOCCHIO}
    for r in rows:
        ratio = r.median_us / pin_us[r.robot] if r.robot in pin_us else float("nan")
        lines.append(f"{r.robot:<16}{r.nv:>3}  {r.name:<42}{r.nodes or '':>6}{r.median_us:>9.1f}"
                     f"{r.p10_us:>8.1f}{r.p90_us:>8.1f}  {ratio:>5.1f}")
    return lines


def format_bench(result: BenchResult) -> str:
    """The bench as plain-text tables (µs per control step; s per simulated second; ratios)."""
    m, s = result.machine, result.settings
    lines = [f"ftnn bench: {m['cpu']}, {m['cores']} cores, load {m['load_average'][0]:.2f}; "
             f"python {m['python']}, numpy {m['numpy']}, pinocchio {m['pinocchio']}, "
             f"ftnn {m['ftnn']}; {m['date_utc']} UTC",
             f"scenario: perturb 0.2, friction 0.1 N·m·s/rad + 0.3 N·m, τd = 0.5 sin(10 t) N·m, "
             f"{1e3 * s['control_dt_s']:g} ms control, RK4 at the control period; medians of "
             f"{s['calls']} interleaved calls"
             + (f", {s['repeats']} interleaved runs of {s['duration_s']:g} s" if result.loops
                else ""), ""]
    lines += _step_table(result.steps, "control step [µs] (/pin: over Pinocchio's crba + "
                                       "nonLinearEffects in the same run)")
    if result.loops:
        lines += ["", "closed loop [wall s per simulated s] (ratio: over the bare Pinocchio + "
                      "NumPy computed-torque RK4 loop, median of per-run ratios)",
                  f"{'robot':<16}{'nv':>3}  {'loop':<42}{'s/s':>9}{'ratio':>8}{'max|e(T)|':>11}"]
    for row in result.loops:
        lines.append(f"{row.robot:<16}{row.nv:>3}  {'bare loop':<42}{row.bare:>9.4f}{1.0:>8.2f}"
                     f"{row.final_error['bare']:>11.3g}")
        for name, value in row.loops.items():
            lines.append(f"{'':<16}{'':>3}  {name:<42}{value:>9.4f}{row.ratios[name]:>8.2f}"
                         f"{row.final_error[name]:>11.3g}")
    if result.parts:
        lines += [""] + _step_table(result.parts, "where a step of the NNFTC loop goes [µs] "
                                                  "(each call simulate() makes per period)")
    if result.nodes:
        lines += [""] + _step_table(result.nodes, "NNFTC control step against RBF nodes [µs]")
    lines += ["", f"bench wall time {m['bench_wall_s']:.1f} s"]
    return "\n".join(lines)
