"""A sweep's cost per simulated second per run, against the bare Pinocchio loop timed beside it."""

from __future__ import annotations


def timing(wall: float, cpu: float, simulated: float, before: tuple[float, float] | None,
           after: tuple[float, float] | None) -> dict[str, float | None]:
    """A sweep's time per simulated second per run, and its ratios to the bare loop.

    Args:
        wall: The sweep's wall time [s]; ``cpu``: its runs' CPU time, summed [s].
        simulated: The simulated time of all runs [s].
        before, after: (wall, CPU) per simulated second of the bare loop, timed just before and
            after the sweep (their mean is the yardstick), or None.

    """
    if simulated <= 0:  # nothing ran in this session (interrupted at once, or all resumed)
        return dict.fromkeys(("wall_per_run_s", "cpu_per_run_s", "bare_wall_s", "bare_cpu_s",
                              "bare_wall_before_s", "bare_wall_after_s", "ratio_wall",
                              "ratio_cpu"))
    out: dict[str, float | None] = {"wall_per_run_s": wall / simulated,
                                    "cpu_per_run_s": cpu / simulated}
    if before is None or after is None:
        return {**out, **dict.fromkeys(("bare_wall_s", "bare_cpu_s", "bare_wall_before_s",
                                        "bare_wall_after_s", "ratio_wall", "ratio_cpu"))}
    bare_wall, bare_cpu = 0.5 * (before[0] + after[0]), 0.5 * (before[1] + after[1])
    return {**out, "bare_wall_s": bare_wall, "bare_cpu_s": bare_cpu,
            "bare_wall_before_s": before[0], "bare_wall_after_s": after[0],
            "ratio_wall": wall / simulated / bare_wall, "ratio_cpu": cpu / simulated / bare_cpu}
