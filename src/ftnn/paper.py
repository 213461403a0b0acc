"""Liu & Zhang (2013) presets: the Section 5.1 simulation and the Section 5.2 experiment setting.

What the paper gives is used as given (arm, p1..p4, friction, reference, q(0), disturbance, Γ, α,
K1, K2, FIDC gains). What it does not give is chosen here, once, and documented in
``docs/reproduction.md``: see :data:`CHOICES`.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics
from .errors import SimulationDiverged
from .scenario import Scenario, run
from .simulation import SimulationResult, atomic_write

#: The paper's NNFTC parameters (Section 5.1) and our choices for what it leaves out.
NNFTC_PARAMS: dict[str, Any] = {
    "gamma": 100.0,  # Γ (paper)
    "alpha": 0.8,  # α (paper)
    "k1": 50.0,  # K1 = diag(50, 50) (paper)
    "k2": 50.0,  # K2 = diag(50, 50) (paper)
    "delta": 0.01,  # the lost "= 0.01" symbol, read as the boundary layer δ of Remark 6
    # Not in the paper (our choice, docs/reproduction.md): 5 wide Gaussians on the raw input
    # x = [e; ė], centres on the diagonal at -1, -0.5, 0, 0.5, 1, width σ = 10, the layout
    # common in this literature's RBF controllers.
    "nodes": 5,
    "span": (1.0, 1.0),
    "widths": 10.0,
}

#: NNFTC parameters that FTC (the same law without the network) does not have.
NETWORK_KEYS = ("gamma", "nodes", "span", "widths", "centers", "layout", "input", "leakage",
                "boundary")

#: FIDC (Su & Zheng), eq. (52), as in the paper; F0 is the estimated arm's friction.
FIDC_PARAMS: dict[str, Any] = {"kp": 1000.0, "kd": 500.0, "alpha1": 0.7}

#: The choices the paper leaves open, as used by the presets (documented in docs/reproduction.md).
CHOICES: dict[str, str] = {
    "control_dt": "0.1 ms for Section 5.1 (FIDC's paper gains are unstable under a 1 ms hold); "
                  "2 ms for Section 5.2 as the paper states",
    "physics_dt": "0.1 ms RK4",
    "sample sums": "taken at 1 ms sampling (Table 1's magnitudes are ~1000x the integrals)",
    "initial velocity": "q̇(0) = 0",
    "nnftc K3, λ, Δ": "the nnftc defaults: K3 = 1, λ = Δ = 1e-4 (see ftnn.controllers.ftc)",
    "RBF layout": "5 nodes, centres -1..1 on the diagonal of the raw [e; ė] space, σ = 10",
    "'= 0.01'": "read as δ, the boundary layer of eq. (39)",
    "FIDC F0": "the estimated arm's viscous + Coulomb friction",
    "NNFTC friction": "none in the law: friction is part of the uncertainty ρ (eq. 43)",
}

#: Table 1 as printed: (controller, joint) → (IAE, ITAE, ISV [10⁴ V²]).
PAPER_TABLE1: dict[tuple[str, int], tuple[float, float, float]] = {
    ("nnftc", 1): (4.3674, 0.9415, 1.958),
    ("fidc", 1): (14.2281, 8.9317, 15.223),
    ("nnftc", 2): (1.6020, 1.3855, 0.296),
    ("fidc", 2): (4.5272, 9.8730, 4.447),
}


def scenario(controller: str, *, experiment: bool = False, **changes: Any) -> Scenario:
    """The paper's setting for ``controller`` ("nnftc", "fidc", or any other registered name).

    Section 5.1 (default): the actual two-link arm with its friction, the estimated arm as the
    nominal model, ``q_d = sin 2πt``, ``q(0) = [0.2, 0.2]``, ``τd = [0.2, 0.1] sin 10t``, 5 s.
    ``experiment=True``: Section 5.2, ``q_d = sin πt``, 2 ms control period, no external
    disturbance (the paper's uncertainties there are the model error and the friction).
    ``changes`` override Scenario fields; ``controller_params`` entries are merged.
    """
    params: dict[str, Any] = {"nnftc": NNFTC_PARAMS, "ftc": NNFTC_PARAMS,
                              "fidc": FIDC_PARAMS}.get(controller, {})
    if controller == "ftc":
        params = {k: v for k, v in params.items() if k not in NETWORK_KEYS}
    params = {**params, **changes.pop("controller_params", {})}
    base = Scenario(
        robot="two_link_planar",
        nominal_urdf="two_link_planar_estimated",
        controller=controller,
        controller_params=params,
        duration=5.0,
        control_dt=2e-3 if experiment else 1e-4,
        physics_dt=1e-4,
        friction="urdf",
        nominal_friction="nominal_urdf" if controller == "fidc" else "none",
        disturbance={"type": "none"} if experiment else
        {"type": "sine", "amplitude": [0.2, 0.1], "omega": 10.0},
        reference={"type": "sinusoid", "amplitude": 1.0, "omega": np.pi if experiment else
                   2 * np.pi, "offset": [0.0, 0.0]},
        initial_offset=0.2,
    )
    return base.replace(**changes)


@dataclass(frozen=True)
class PaperRun:
    """Results of one paper setting.

    Attributes:
        results: Controller → result (for a diverged run, the partial result up to the fault).
        wall: Controller → wall time of the run [s].
        diverged: Controller → the divergence message, for runs that blew up.
        experiment: True for the Section 5.2 setting.

    """

    results: Mapping[str, SimulationResult]
    wall: Mapping[str, float]
    diverged: Mapping[str, str]
    experiment: bool


def run_paper(controllers: tuple[str, ...] = ("nnftc", "fidc"), *, experiment: bool = False,
              **changes: Any) -> PaperRun:
    """Simulate the paper's setting for each controller (same plant, same nominal model).

    A run that diverges does not stop the others: its partial result is kept and the reason
    recorded in :attr:`PaperRun.diverged`.
    """
    results, wall, diverged = {}, {}, {}
    for name in controllers:
        start = time.perf_counter()
        try:
            results[name] = run(scenario(name, experiment=experiment, **dict(changes)))
        except SimulationDiverged as exc:
            results[name], diverged[name] = exc.result, str(exc)
        wall[name] = time.perf_counter() - start
    return PaperRun(results, wall, diverged, experiment)


#: Sampling period of the sample-sum convention of Table 1 [s] (or the control period if longer).
SAMPLE_DT = 1e-3


def table1(results: Mapping[str, SimulationResult]) -> list[dict[str, Any]]:
    """Rows of Table 1 per (controller, joint): integrals, sample sums, and the paper's values.

    A diverged run (``status == "diverged"``) gets NaN indices: partial integrals would not be
    comparable.
    """
    rows = []
    res: SimulationResult | None
    for joint in (0, 1):
        for name, res in results.items():
            if res.status != "ok":
                res = None
            sums = metrics.sample_sums(res, max(SAMPLE_DT, res.control_dt)) if res else {}
            paper = PAPER_TABLE1.get((name, joint + 1), (np.nan,) * 3)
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


def table1_markdown(rows: list[dict[str, Any]]) -> str:
    """Table 1 as Markdown (integrals as eqs. 48–50, then sample sums, then the paper's values)."""
    lines = [TABLE_HEADER, "|" + "---|" * 12]
    for r in rows:
        lines.append(
            f"| {r['controller']} | {r['joint']} | {r['status']} | {r['iae']:.4g} | {r['itae']:.4g} | "
            f"{r['isv']:.4g} | {r['iae_sum']:.4g} | {r['itae_sum']:.4g} | {r['isv_sum']:.4g} | "
            f"{r['paper_iae']:g} | {r['paper_itae']:g} | {r['paper_isv_1e4']:g} |"
        )
    return "\n".join(lines) + "\n"


def table1_csv(rows: list[dict[str, Any]]) -> str:
    """Table 1 as CSV with a header row."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def ordering(rows: list[dict[str, Any]], a: str = "nnftc", b: str = "fidc") -> dict[str, bool]:
    """For each index and joint, whether controller ``a`` has the lower value than ``b``
    (False where ``a`` diverged, True where only ``b`` did).
    """
    by = {(r["controller"], r["joint"]): r for r in rows}
    out = {}
    for joint in (1, 2):
        for key in ("iae", "itae", "isv"):
            va, vb = by[(a, joint)][key], by[(b, joint)][key]
            out[f"{key}_joint{joint}"] = bool(va < vb or (np.isfinite(va) and np.isnan(vb)))
    return out


def experiment_summary(results: Mapping[str, SimulationResult], after: float = 0.2) -> str:
    """Section 5.2: max |e| per joint after ``after`` seconds (paper: below 0.005 rad)."""
    lines = [f"max |e| after {after:g} s [rad] (paper, on hardware: < 0.005)"]
    for name, res in results.items():
        if res.status != "ok":
            lines.append(f"  {name:8s} diverged: {res.message}")
            continue
        err = metrics.max_error(res, settle=after)
        lines.append(f"  {name:8s} " + "  ".join(f"joint{i + 1} {e:.5f}" for i, e in
                                                   enumerate(err)))
    return "\n".join(lines) + "\n"


def write_outputs(paper: PaperRun, out_dir: str | Path) -> dict[str, Path]:
    """Write Fig. 3 and Fig. 4 (PNG), Table 1 (Markdown, CSV) and the results (npz)."""
    from .plotting import plot_joint_signals

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tag = "experiment" if paper.experiment else "simulation"
    files = {
        "fig3": plot_joint_signals(paper.results, "error", "e [rad]",
                                   f"Fig. 3 ({tag}): tracking error", out / f"fig3_{tag}.png"),
        "fig4": plot_joint_signals(paper.results, "tau_applied", "τ [N·m]",
                                   f"Fig. 4 ({tag}): control torque (axis from t ≥ 0.05 s)",
                                   out / f"fig4_{tag}.png", ylim_after=0.05),
    }
    rows = table1(paper.results)
    md, cs = out / f"table1_{tag}.md", out / f"table1_{tag}.csv"
    atomic_write(md, lambda f: f.write(table1_markdown(rows).encode()))
    atomic_write(cs, lambda f: f.write(table1_csv(rows).encode()))
    files.update(table_md=md, table_csv=cs)
    for name, res in paper.results.items():
        files[f"npz_{name}"] = res.save(out / f"{tag}_{name}.npz")
    return files


#: Sensitivity study: label → (Scenario changes for both controllers, NNFTC parameter changes).
SENSITIVITY: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "as chosen (baseline)": ({}, {}),
    "Γ = 10": ({}, {"gamma": 10.0}),
    "Γ = 1000": ({}, {"gamma": 1000.0}),
    "K3 = 0.1": ({}, {"k3": 0.1}),
    "K3 = 10": ({}, {"k3": 10.0}),
    "RBF: 5 nodes, σ = 1": ({}, {"widths": 1.0}),
    "RBF: 5 nodes, σ = 3": ({}, {"widths": 3.0}),
    "RBF: ftnn default (7 nodes, normalised input)": (
        {}, {"nodes": 7, "span": None, "widths": None}),
    "RBF: state input x = [q; q̇]": ({}, {"input": "state", "span": None, "widths": None}),
    "λ = Δ = 0.01": ({}, {"lam": 0.01, "Delta": 0.01}),
    "boundary layer z/max(‖z‖, δ)": ({}, {"boundary": "linear"}),
    "δ = 0.1": ({}, {"delta": 0.1}),
    "control period 0.5 ms": ({"control_dt": 5e-4}, {}),
    "control period 1 ms": ({"control_dt": 1e-3}, {}),
    "physics step 0.05 ms": ({"control_dt": 1e-4, "physics_dt": 5e-5}, {}),
}


def sensitivity(variations: Mapping[str, tuple[dict[str, Any], dict[str, Any]]] = SENSITIVITY,
                ) -> list[dict[str, Any]]:
    """Run the Section 5.1 comparison under each variation of our choices.

    FIDC is rerun only where the scenario itself changes (its law has none of NNFTC's choices).
    Returns one row per variation: NNFTC's and FIDC's IAE, ITAE, ISV per joint, how many of the
    six NNFTC wins, and the status of each run.
    """
    rows, fidc_cache = [], {}
    for label, (scenario_changes, nn_changes) in variations.items():
        key = tuple(sorted(scenario_changes.items()))
        if key not in fidc_cache:
            fidc_cache[key] = run_paper(("fidc",), **scenario_changes)
        nn = run_paper(("nnftc",), controller_params=nn_changes, **scenario_changes)
        both = {**nn.results, **fidc_cache[key].results}
        table = table1(both)
        wins = ordering(table)
        by = {(r["controller"], r["joint"]): r for r in table}
        row: dict[str, Any] = {"variation": label}
        for name in ("nnftc", "fidc"):
            for j in (1, 2):
                for k in ("iae", "itae", "isv"):
                    row[f"{name}_{k}_{j}"] = by[(name, j)][k]
            row[f"{name}_status"] = both[name].status
        row["nnftc_wins"] = sum(wins.values())
        rows.append(row)
    return rows


def sensitivity_markdown(rows: list[dict[str, Any]]) -> str:
    """The sensitivity rows as a Markdown table (NNFTC / FIDC per cell)."""
    head = ("| variation | IAE j1 | IAE j2 | ITAE j1 | ITAE j2 | ISV j1 | ISV j2 | NNFTC lower |\n"
            "|---|---|---|---|---|---|---|---|\n")
    body = []
    for r in rows:
        cells = [f"{r[f'nnftc_{k}_{j}']:.3g} / {r[f'fidc_{k}_{j}']:.3g}"
                 for k in ("iae", "itae", "isv") for j in (1, 2)]
        status = "" if r["nnftc_status"] == r["fidc_status"] == "ok" else (
            f" (nnftc {r['nnftc_status']}, fidc {r['fidc_status']})")
        body.append(f"| {r['variation']}{status} | " + " | ".join(cells) +
                    f" | {r['nnftc_wins']}/6 |")
    return head + "\n".join(body) + "\n"
