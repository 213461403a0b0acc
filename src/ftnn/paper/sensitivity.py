"""Sensitivity study: the Section 5.1 comparison rerun under each variation of our choices."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from .runner import run_paper
from .table import joint_numbers, ordering, table1

#: Sensitivity study: label → (Scenario changes for both controllers, NNFTC parameter changes).
SENSITIVITY: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "as chosen (baseline)": ({}, {}),
    "Γ = 10": ({}, {"gamma": 10.0}),
    "Γ = 1000": ({}, {"gamma": 1000.0}),
    "K3 = 0.1": ({}, {"k3": 0.1}),
    "K3 = 10": ({}, {"k3": 10.0}),
    "RBF: 5 nodes, σ = 1": ({}, {"widths": 1.0}),
    "RBF: 5 nodes, σ = 3": ({}, {"widths": 3.0}),
    "RBF: ftnn default (per-joint 5 x 5 on the reference's state)": (
        {}, {"network": "ftnn"}),
    "RBF: state input x = [q; q̇] (5⁴ grid)": ({}, {"network": "state-grid"}),
    "boundary reading z/max(‖z‖, δ) and the ftnn gains (Γ, K1, K2, K3, δ derived)": (
        {}, {"network": "ftnn", "boundary": "linear", "gamma": None, "k1": None, "k2": None,
             "k3": None, "delta": None}),
    "λ = Δ = 0.01": ({}, {"lam": 0.01, "Delta": 0.01}),
    "boundary layer z/max(‖z‖, δ)": ({}, {"boundary": "linear"}),
    "δ = 0.1": ({}, {"delta": 0.1}),
    "control period 0.5 ms": ({"control_dt": 5e-4}, {}),
    "control period 1 ms": ({"control_dt": 1e-3}, {}),
    "physics step 0.05 ms": ({"control_dt": 1e-4, "physics_dt": 5e-5}, {}),
}


def sensitivity(variations: Mapping[str, tuple[dict[str, Any], dict[str, Any]]] = SENSITIVITY,
                progress: Callable[[str], Callable[[int, int], None] | None] | None = None,
                ) -> list[dict[str, Any]]:
    """Run the Section 5.1 comparison under each variation of our choices.

    ``progress(label)`` gives each run's progress callback, as in :func:`run_paper`.

    FIDC is rerun only where the scenario itself changes (its law has none of NNFTC's choices).
    Returns one row per variation: NNFTC's and FIDC's IAE, ITAE, ISV per joint, how many of these
    (3 per joint) NNFTC has lower, and the status of each run.
    """
    rows, fidc_cache = [], {}
    for label, (scenario_changes, nn_changes) in variations.items():
        key = tuple(sorted(scenario_changes.items()))
        if key not in fidc_cache:
            fidc_cache[key] = run_paper(("fidc",), progress=_named(progress, label),
                                        **scenario_changes)
        nn = run_paper(("nnftc",), controller_params=nn_changes,
                       progress=_named(progress, label), **scenario_changes)
        both = {**nn.results, **fidc_cache[key].results}
        table = table1(both)
        wins = ordering(table)
        by = {(r["controller"], r["joint"]): r for r in table}
        row: dict[str, Any] = {"variation": label}
        for name in ("nnftc", "fidc"):
            for j in joint_numbers(table):
                for k in ("iae", "itae", "isv"):
                    row[f"{name}_{k}_{j}"] = by[(name, j)][k]
            row[f"{name}_status"] = both[name].status
        row["nnftc_wins"] = sum(wins.values())
        rows.append(row)
    return rows


def _named(progress: Callable[[str], Callable[[int, int], None] | None] | None, variation: str,
           ) -> Callable[[str], Callable[[int, int], None] | None] | None:
    """``progress`` with each run's label prefixed by its variation."""
    return None if progress is None else (lambda name: progress(f"{variation}: {name}"))


def sensitivity_markdown(rows: list[dict[str, Any]]) -> str:
    """The sensitivity rows as a Markdown table (NNFTC / FIDC per cell)."""
    joints = sorted({int(key.rsplit("_", 1)[1]) for r in rows for key in r
                     if key.startswith("nnftc_iae_")})
    indices = [(k, j) for k in ("iae", "itae", "isv") for j in joints]
    head = ("| variation | " + " | ".join(f"{k.upper()} j{j}" for k, j in indices) +
            " | NNFTC lower |\n" + "|---" * (len(indices) + 2) + "|\n")
    body = []
    for r in rows:
        cells = [f"{r[f'nnftc_{k}_{j}']:.3g} / {r[f'fidc_{k}_{j}']:.3g}" for k, j in indices]
        status = "" if r["nnftc_status"] == r["fidc_status"] == "ok" else (
            f" (nnftc {r['nnftc_status']}, fidc {r['fidc_status']})")
        body.append(f"| {r['variation']}{status} | " + " | ".join(cells) +
                    f" | {r['nnftc_wins']}/{len(indices)} |")
    return head + "\n".join(body) + "\n"
