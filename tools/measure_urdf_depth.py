#!/usr/bin/env python3
r"""Measure how deep a kinematic chain Pinocchio's URDF builder takes before it crashes.

The builder (urdfdom, then Pinocchio) recurses once per level of the link tree, so a chain deep
enough overflows the thread's stack and the process dies with SIGSEGV (exit 139 from a shell).
Each try runs in a subprocess; the depth is bisected between one that builds and one that
crashes, for a chain of moving joints and for a chain of fixed joints ending in one revolute::

    python tools/measure_urdf_depth.py                 # the main thread (RLIMIT_STACK)
    python tools/measure_urdf_depth.py --stack-mib 2   # a thread with a 2 MiB stack

:data:`ftnn.robot.checks.STACK_PER_LEVEL` and :data:`~ftnn.robot.checks.MAX_DEPTH` come from
its output (docs/urdf.md).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

_INERTIAL = ('<inertial><mass value="0.1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" '
             'iyz="0" izz="1e-3"/></inertial>')


def chain(moving: int, fixed: int = 0) -> str:
    """A URDF chain of ``fixed`` fixed joints, then ``moving`` revolute ones (depth the sum)."""
    lines = ['<?xml version="1.0"?>', '<robot name="chain">', '<link name="l0"/>']
    for k in range(1, fixed + moving + 1):
        kind = "fixed" if k <= fixed else "revolute"
        motion = ('<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="2"/>'
                  if kind == "revolute" else "")
        lines += [f'<joint name="j{k}" type="{kind}"><parent link="l{k - 1}"/>'
                  f'<child link="l{k}"/><origin xyz="0 0 0.1"/>{motion}</joint>',
                  f'<link name="l{k}">{_INERTIAL}</link>']
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def builds(text: str, stack_mib: float | None) -> bool:
    """Whether ``pin.buildModelFromUrdf`` returns on ``text`` (in a subprocess)."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "chain.urdf"
        path.write_text(text)
        call = f"pin.buildModelFromUrdf({str(path)!r})"
        if stack_mib is None:
            code = f"import pinocchio as pin; {call}"
        else:
            code = ("import threading, pinocchio as pin\n"
                    f"threading.stack_size({int(stack_mib * 2**20)})\n"
                    f"t = threading.Thread(target=lambda: {call}); t.start(); t.join()\n")
        return subprocess.run([sys.executable, "-c", code], capture_output=True).returncode == 0


def bisect(kind: str, low: int, high: int, stack_mib: float | None) -> tuple[int, int]:
    """(deepest that built, shallowest that crashed), ``high - low`` ≤ 1 % apart."""
    def make(n: int) -> str:
        return chain(n) if kind == "moving" else chain(1, n - 1)

    if not builds(make(low), stack_mib) or builds(make(high), stack_mib):
        raise SystemExit(f"{kind}: {low} must build and {high} crash; widen the range")
    while high - low > max(1, low // 100):
        mid = (low + high) // 2
        low, high = (mid, high) if builds(make(mid), stack_mib) else (low, mid)
    return low, high


def main(argv: list[str] | None = None) -> int:
    """Print the depth bracket for each chain kind; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stack-mib", type=float, help="run the builder in a thread with this "
                        "stack [MiB] (default: the main thread)")
    parser.add_argument("--low", type=int, default=100)
    parser.add_argument("--high", type=int, default=8000)
    args = parser.parse_args(argv)
    for kind in ("moving", "fixed"):
        built, crashed = bisect(kind, args.low, args.high, args.stack_mib)
        print(f"{kind} joints: {built} deep builds, {crashed} deep crashes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
