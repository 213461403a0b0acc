#!/usr/bin/env python3
"""Every example-robot-data robot that loads × the six controllers, default gains and start.

The experiment of issue 30: the default demonstration (reference, start, bandwidth) of the ftnn
that is imported, with a 30 % error of the nominal inertias (seed 0), the URDF's friction and a
sine disturbance τd,i = a_i sin(t) (the registry's ``sine``, ω = 1 rad/s) whose amplitude is
``min(0.1 N·m, 1 rad/s² · M_ii(q̄))``: 0.1 N·m (the registry's default) on every joint heavy
enough to take it, an acceleration of 1 rad/s² on the light ones (a finger of 1e-6 kg·m² would
otherwise be pushed at 1e5 rad/s²). Per run: the status, the worst joint's RMS error after 1 s
[rad or m] and the largest ratio of the commanded |τ| to the URDF effort limit (joints the URDF
gives a limit)::

    python tools/robots_table.py --json after.json                 # runs (minutes)
    mkdir before && git archive 1cbf618 src robots | tar -x -C before   # main before issue 30
    PYTHONPATH=before/src python tools/robots_table.py --json before.json
    python tools/robots_table.py --render before.json after.json > docs/robots_table.md

A robot refused by the default load but loaded with ``repair_inertia`` (the Allegro hands) is
run with it. Names whose reduced models are identical (``ur3`` loads ``ur5_robot.urdf``) are run
once, under the first name. ``tests/test_robots_table.py`` runs a subset and checks the table's
claims on it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

CONTROLLERS = ("nnftc", "ftc", "fidc", "computed-torque", "pd-gravity", "slotine-li")
#: Thresholds the table counts against: NNFTC's target, FTC's, and the effort limit.
NNFTC_TARGET, FTC_TARGET = 1e-2, 5e-2


def _load(name: str, repair: bool) -> Any:
    from ftnn.robot import load_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_robot(name, repair_inertia=repair)


def robots() -> list[tuple[str, bool, list[str]]]:
    """(name, repair_inertia, names of identical models) of every example-robot-data robot that
    loads, one per distinct reduced model.
    """
    from ftnn.errors import FtnnError
    from ftnn.robot.catalogue import _fingerprint
    from ftnn.robot.sources import erd_loaders

    first: dict[bytes, int] = {}
    out: list[tuple[str, bool, list[str]]] = []
    for name in sorted(erd_loaders()):
        robot = None
        for repair in (False, True):
            try:
                robot = _load(name, repair)
                break
            except FtnnError:
                continue
        if robot is None:
            continue
        key = _fingerprint(robot)
        if key in first:
            out[first[key]][2].append(name)
        else:
            first[key] = len(out)
            out.append((name, repair, []))
    return out


def disturbance_amplitude(robot: Any) -> list[float]:
    """``min(0.1 N·m, 1 rad/s² · M_ii(q̄))`` per joint at the mid-range configuration q̄."""
    import pinocchio as pin

    q = robot.configuration(robot.home())
    m = np.diag(pin.crba(robot.model, robot.model.createData(), q))
    return [float(x) for x in np.minimum(0.1, 1.0 * m)]


def run_one(job: tuple[str, bool, str, float, bool]) -> dict[str, Any]:
    """One run of ``job`` = (robot, repair_inertia, controller, duration [s], bare): the issue's
    scenario, or with ``bare`` the defaults of ``ftnn run``/``ftnn compare`` as they are.
    """
    from ftnn.errors import SimulationDiverged
    from ftnn.scenario import Scenario, build, simulate_setup

    name, repair, controller, duration, bare = job
    row: dict[str, Any] = {"robot": name, "controller": controller}
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = _load(name, repair)
        if bare:
            s = Scenario(robot=name, controller=controller, duration=duration,
                         repair_inertia=repair)
        else:
            s = Scenario(robot=name, controller=controller, duration=duration, perturb=0.3,
                         seed=0, friction="urdf", repair_inertia=repair,
                         disturbance={"type": "sine", "amplitude": disturbance_amplitude(robot),
                                      "omega": 1.0})
        try:
            setup = build(s)
            result = simulate_setup(setup)
            status = "ok"
        except SimulationDiverged as exc:
            result, status = exc.result, f"diverged at {exc.time:.3f} s"
        except Exception as exc:  # noqa: BLE001 - a refused run is a row too
            row.update(status=f"refused: {type(exc).__name__}: {str(exc)[:120]}", rms=None,
                       effort=None, joints=robot.nv, wall=time.perf_counter() - start)
            return row
    row["bandwidth"] = float(getattr(setup.controller, "bandwidth", float("nan")))
    # the header's line for a robot no posture lets hold its weight within its limits
    row["unheld"] = any("cannot hold its own weight" in note  # (older sources have no notes)
                        for note in getattr(setup, "notes", ()))
    row["joints"] = robot.nv
    row["status"] = status
    row["wall"] = time.perf_counter() - start
    if result is None or result.steps < 1:
        row.update(rms=None, effort=None)
        return row
    t, e = result.t, result.error
    after = t >= 1.0
    rms = np.sqrt(np.mean(e[after] ** 2, axis=0)) if after.any() and status == "ok" else None
    row["rms"] = None if rms is None else float(np.max(rms))
    limit = np.array(robot.effort_limit, dtype=float)
    has = np.isfinite(limit) & (limit > 0)
    row["limited_joints"] = int(has.sum())
    row["effort"] = (float(np.max(np.abs(result.tau[:, has]) / limit[has])) if has.any()
                     else None)
    return row


def _cell(row: dict[str, Any]) -> str:
    status = row["status"]
    if status != "ok":
        return status.split(":")[0] if status.startswith("refused") else status
    rms = "–" if row["rms"] is None else f"{row['rms']:.2g}"
    effort = "" if row["effort"] is None else f", {row['effort']:.2g}×"
    return f"{rms}{effort}"


def _counts(rows: list[dict[str, Any]], names: list[str]) -> dict[str, int]:
    """How many robots NNFTC tracks below 1e-2, FTC below 5e-2, all six end ok, all six stay
    within the effort limits (robots with limits), and whose header says they cannot hold their
    own weight within those limits (``unheld``: no default run of theirs can stay within them),
    of ``names``.
    """
    by = {(r["robot"], r["controller"]): r for r in rows}

    def good(name: str, controller: str, target: float) -> bool:
        r = by.get((name, controller))
        return r is not None and r["status"] == "ok" and r["rms"] is not None and r["rms"] < target

    def limited(name: str) -> bool:
        return any(by.get((name, c), {}).get("effort") is not None for c in CONTROLLERS)

    def within(name: str) -> bool:
        rs = [by.get((name, c)) for c in CONTROLLERS]
        if any(r is None or r["status"] != "ok" for r in rs):
            return False
        return max(r["effort"] or 0.0 for r in rs) <= 1.0  # type: ignore[index]

    return {"robots": len(names),
            "nnftc": sum(good(n, "nnftc", NNFTC_TARGET) for n in names),
            "ftc": sum(good(n, "ftc", FTC_TARGET) for n in names),
            "all_ok": sum(all(by.get((n, c), {}).get("status") == "ok" for c in CONTROLLERS)
                          for n in names),
            "limited": sum(limited(n) for n in names),
            "within": sum(limited(n) and within(n) for n in names),
            "unheld": sum(any(by.get((n, c), {}).get("unheld", False) for c in CONTROLLERS)
                          for n in names)}


def render(before: list[dict[str, Any]], after: list[dict[str, Any]]) -> str:
    """The Markdown of docs/robots_table.md's tables from the two runs' rows."""
    names = list(dict.fromkeys(r["robot"] for r in after))
    lines = []
    for label, rows in (("before", before), ("after", after)):
        c = _counts(rows, names)
        lines.append(f"- **{label}**: NNFTC below 1e-2 on {c['nnftc']} of {c['robots']} robots, "
                     f"FTC below 5e-2 on {c['ftc']}, all six controllers `ok` on {c['all_ok']}; "
                     f"all six ok with their commands within the URDF effort limits on "
                     f"{c['within']} of the {c['limited']} robots whose URDF gives limits"
                     + (f" ({c['unheld']} of which cannot hold their own weight within them: "
                        "the run's header says so)" if c["unheld"] else ""))
    lines.append("")
    lines.append("| robot | joints | " + " | ".join(CONTROLLERS) + " |")
    lines.append("|---|---|" + "---|" * len(CONTROLLERS))
    b = {(r["robot"], r["controller"]): r for r in before}
    a = {(r["robot"], r["controller"]): r for r in after}
    for name in names:
        joints = next(r.get("joints", "") for r in after if r["robot"] == name)
        cells = []
        for c in CONTROLLERS:
            old = _cell(b[(name, c)]) if (name, c) in b else "–"
            cells.append(f"{old} → {_cell(a[(name, c)])}" if (name, c) in a else old)
        lines.append(f"| {name} | {joints} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the table (``--json`` rows) or render two runs' rows as Markdown (``--render``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", help="comma-separated example-robot-data names (default: all "
                                         "that load, one per distinct model)")
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--bare", action="store_true",
                        help="the defaults of ftnn run/compare instead of the issue's scenario")
    parser.add_argument("--json", type=Path, help="write the rows here")
    parser.add_argument("--render", nargs=2, type=Path, metavar=("BEFORE", "AFTER"),
                        help="print the Markdown table of two --json files")
    args = parser.parse_args(argv)
    if args.render:
        before, after = (json.loads(p.read_text()) for p in args.render)
        print(render(before, after), end="")
        return 0
    found = robots()
    if args.robots:
        wanted = args.robots.split(",")
        found = [r for r in found if r[0] in wanted]
    jobs = [(name, repair, c, args.duration, args.bare) for name, repair, _ in found
            for c in args.controllers.split(",")]
    rows = []
    with ProcessPoolExecutor(args.jobs) as pool:
        for row in pool.map(run_one, jobs):
            print(f"{row['robot']:28s} {row['controller']:16s} {_cell(row):32s} "
                  f"{row.get('wall', 0):.1f} s", file=sys.stderr, flush=True)
            rows.append(row)
            if args.json:
                args.json.write_text(json.dumps(rows, indent=1))
    if not args.json:
        print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
