"""Table 1 of the paper: rows per (controller, joint), Markdown and CSV, and the index ordering.

Pure functions of simulation results (no file output: see :mod:`ftnn.paper.output`).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..analysis import metrics
from ..simulation import SimulationResult
from .presets import PAPER_TABLE1, VARIANTS

#: Sampling period of the sample-sum convention of Table 1 [s] (or the control period if longer).
SAMPLE_DT = 1e-3


def table1(results: Mapping[str, SimulationResult]) -> list[dict[str, Any]]:
    """Rows of Table 1 per (controller, joint): integrals, sample sums, and the paper's values.

    A diverged run (``status == "diverged"``) gets NaN indices: partial integrals would not be
    comparable.
    """
    rows = []
    res: SimulationResult | None
    joints = max((len(r.joint_names) for r in results.values()), default=0)
    for joint in range(joints):
        for name, res in results.items():
            if res.status != "ok":
                res = None
            sums = metrics.sample_sums(res, max(SAMPLE_DT, res.control_dt)) if res else {}
            controller = VARIANTS.get(name, (name, {}))[0]
            paper = PAPER_TABLE1.get((controller, joint + 1), (np.nan,) * 3)
            nan = float("nan")
            rows.append({
                "controller": name,
                "joint": joint + 1,
                "status": "ok" if res else "diverged",
                "iae": float(metrics.iae(res)[joint]) if res else nan,
                "itae": float(metrics.itae(res)[joint]) if res else nan,
                "isv": float(metrics.isv(res)[joint]) if res else nan,
                "iae_sum": float(sums["iae_sum"][joint]) if res else nan,
                "itae_sum": float(sums["itae_sum"][joint]) if res else nan,
                "isv_sum": float(sums["isv_sum"][joint]) if res else nan,
                "paper_iae": paper[0],
                "paper_itae": paper[1],
                "paper_isv_1e4": paper[2],
            })
    return rows


TABLE_HEADER = ("| controller | joint | status | IAE [rad·s] | ITAE [rad·s²] | ISV [N²m²s] | Σ\\|e\\| [rad] "
                "| Σ t\\|e\\| [rad·s] | Σ τ² [N²m²] | paper IAE | paper ITAE | paper ISV [10⁴ V²] |")


#: The line under Table 1: why our values and the paper's differ in magnitude, and where it is said.
MAGNITUDE_NOTE = ("Magnitudes differ by construction: ours are the integrals of eqs. (48)–(50) "
                  "(and 1 ms sample sums); the paper's values match neither (FIDC's lie between "
                  "the two) and its ISV is of the motor command [10⁴ V²]: compare the orderings, "
                  "not the values (docs/reproduction.md, \"Magnitudes cannot be matched\").")


def table1_markdown(rows: list[dict[str, Any]]) -> str:
    """Table 1 as Markdown (integrals as eqs. 48–50, then sample sums, then the paper's values),
    followed by :data:`MAGNITUDE_NOTE`.
    """
    lines = [TABLE_HEADER, "|" + "---|" * 12]
    for r in rows:
        lines.append(
            f"| {r['controller']} | {r['joint']} | {r['status']} | {r['iae']:.4g} | {r['itae']:.4g} | "
            f"{r['isv']:.4g} | {r['iae_sum']:.4g} | {r['itae_sum']:.4g} | {r['isv_sum']:.4g} | "
            f"{r['paper_iae']:g} | {r['paper_itae']:g} | {r['paper_isv_1e4']:g} |"
        )
    return "\n".join(lines) + "\n\n" + MAGNITUDE_NOTE + "\n"


def table1_csv(rows: list[dict[str, Any]]) -> str:
    """Table 1 as CSV with a header row."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def joint_numbers(rows: list[dict[str, Any]]) -> list[int]:
    """The joint numbers (1-based) that appear in Table 1 rows, in order."""
    return sorted({int(r["joint"]) for r in rows})


def ordering(rows: list[dict[str, Any]], a: str = "nnftc", b: str = "fidc") -> dict[str, bool]:
    """For each index and joint, whether run ``a`` has the lower value than ``b``.

    False where ``a`` diverged, True where only ``b`` did.
    """
    by = {(r["controller"], r["joint"]): r for r in rows}
    out = {}
    for joint in joint_numbers(rows):
        for key in ("iae", "itae", "isv"):
            va, vb = by[(a, joint)][key], by[(b, joint)][key]
            out[f"{key}_joint{joint}"] = bool(va < vb or (np.isfinite(va) and np.isnan(vb)))
    return out


def experiment_summary(results: Mapping[str, SimulationResult], after: float = 0.2) -> str:
    """Section 5.2: max ``|e|`` per joint after ``after`` seconds (paper: below 0.005 rad)."""
    lines = [f"max |e| after {after:g} s [rad] (paper, on hardware: < 0.005)"]
    for name, res in results.items():
        if res.status != "ok":
            lines.append(f"  {name:8s} diverged: {res.message}")
            continue
        err = metrics.max_error(res, settle=after)
        lines.append(f"  {name:8s} " + "  ".join(f"joint{i + 1} {e:.5f}" for i, e in
                                                   enumerate(err)))
    return "\n".join(lines) + "\n"


def ordering_line(rows: list[dict[str, Any]], a: str, b: str = "fidc") -> str:
    """``"a below b on N/6 indices (IAE, ITAE, ISV per joint)"``, naming the indices where not."""
    wins = ordering(rows, a, b)
    losses = [k for k, below in wins.items() if not below]
    return (f"{a} below {b} on {len(wins) - len(losses)}/{len(wins)} indices (IAE, ITAE, ISV per "
            "joint)" + (f"; not on {', '.join(losses)}" if losses else ""))
