"""examples/tutorial.ipynb runs top to bottom (nbclient, a fresh kernel) and shows what it says.

The notebook is committed without outputs (checked here), so what a reader sees is what this
test produced.
"""

import html
import json
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "tutorial.ipynb"


def _outputs(cell):
    """Every text the cell's outputs carry, by MIME type (stream text as ``text/plain``)."""
    out: dict[str, str] = {}
    for o in cell.outputs:
        if o.output_type == "stream":
            out["text/plain"] = out.get("text/plain", "") + o.text
        elif o.output_type == "error":
            raise AssertionError(f"cell failed: {o.ename}: {o.evalue}")
        for mime, data in o.get("data", {}).items():
            out[mime] = out.get(mime, "") + (data if isinstance(data, str) else json.dumps(data))
    return out


def _cell(nb, text):
    (cell,) = [c for c in nb.cells if c.cell_type == "code" and text in c.source]
    return _outputs(cell)


def test_committed_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)


@pytest.mark.slow
def test_tutorial_runs_top_to_bottom_and_shows_each_step(tmp_path):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    for cell in nb.cells:
        if cell.cell_type == "code":
            _outputs(cell)  # no cell raised
    assert "panda: 7 actuated joints" in _cell(nb, "ftnn.load_robot")["text/plain"]
    assert "controlled joints: 7" in _cell(nb, "report.format()")["text/plain"]
    assert _cell(nb, "ftnn.simulate(")["text/plain"] == "('ok', 2000)"
    summary = _cell(nb, "metrics.summary(")["text/plain"]
    assert "iae [rad·s]" in summary and "panda_joint7" in summary
    table = _cell(nb, "report.table_markdown")["text/markdown"].splitlines()
    assert table[0].startswith("| controller | joint | IAE [rad·s] | ITAE [rad·s²]")
    assert sum(line.startswith("| nnftc | panda_joint") for line in table) == 7
    figures = _cell(nb, "write_report(")
    assert figures["image/png"]  # the error and the network figures
    scene = _cell(nb, "viz.show(")["text/html"]
    assert scene.startswith('<iframe class="ftnn-scene" srcdoc="')
    page = html.unescape(scene.split('srcdoc="', 1)[1])
    assert "new MeshCat.Viewer(" in page and "robot panda · controller nnftc" in page
    paper = _cell(nb, "paper.table1(")["text/markdown"].splitlines()
    assert sum(line.startswith(("| nnftc-state |", "| fidc |")) for line in paper) == 4
    ordering = _cell(nb, "ordering_line")
    assert "nnftc-state below fidc on" in ordering["text/plain"] and ordering["image/png"]
    # the executed notebook stays small: the inline scene's meshes are decimated (viz.notebook)
    executed = len(nbformat.writes(nb).encode("utf-8"))
    assert executed < 2_000_000, f"the executed tutorial is {executed / 1e6:.2f} MB"
