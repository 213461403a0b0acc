"""Write a paper run to disk: Figs. 3 and 4, Table 1 (Markdown, CSV), the result arrays."""

from __future__ import annotations

from pathlib import Path

from ..io.files import write_text
from .runner import PaperRun
from .table import table1, table1_csv, table1_markdown


def write_outputs(paper: PaperRun, out_dir: str | Path) -> dict[str, Path]:
    """Write Fig. 3 and Fig. 4 (PNG), Table 1 (Markdown, CSV) and the results (npz)."""
    from ..analysis.plotting import plot_joint_signals

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tag = "experiment" if paper.experiment else "simulation"
    files = {
        "fig3": plot_joint_signals(paper.results, "error", "e [rad]",
                                   f"Fig. 3 ({tag}): tracking error", out / f"fig3_{tag}.png"),
        "fig4": plot_joint_signals(paper.results, "tau_applied", "τ [N·m]",
                                   f"Fig. 4 ({tag}): control torque",
                                   out / f"fig4_{tag}.png", ylim_after=0.05, transient=0.05),
    }
    rows = table1(paper.results)
    md, cs = out / f"table1_{tag}.md", out / f"table1_{tag}.csv"
    write_text(md, table1_markdown(rows))
    write_text(cs, table1_csv(rows))
    files.update(table_md=md, table_csv=cs)
    for name, res in paper.results.items():
        files[f"npz_{name}"] = res.save(out / f"{tag}_{name}.npz")
    return files


def write_sensing(table: str, out_dir: str | Path) -> Path:
    """Write a :func:`~ftnn.paper.experiment.sensing_markdown` table to
    ``experiment_sensing.md`` in ``out_dir``.
    """
    return write_text(Path(out_dir) / "experiment_sensing.md", table)
