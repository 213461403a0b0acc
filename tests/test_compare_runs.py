"""``ftnn compare RUN.npz RUN.npz ...``: saved runs of one robot side by side (the table and the
figures of ``ftnn compare``), labelled by their provenance; refused, in one line, when the runs
cannot be compared."""

import csv
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest

from ftnn.analysis import metrics
from ftnn.analysis.comparison import compare_runs, run_labels
from ftnn.analysis.report import table_markdown, table_rows
from ftnn.cli import main
from ftnn.errors import ParameterError, ResultFileError
from ftnn.simulation import SimulationResult

FIXTURES = Path(__file__).parent / "fixtures"
#: The three runs: file stem → flags of ``ftnn run`` (two-link arm, 0.3 s).
RUNS = {
    "a": ["--controller", "nnftc", "--perturb", "0.3"],
    "b": ["--controller", "fidc", "--perturb", "0.3"],
    "c": ["--controller", "nnftc", "--perturb", "0.1", "--disturbance", "sine"],
}
LABELS = {"a": "nnftc (perturb 0.3, disturbance none)", "b": "fidc",
          "c": "nnftc (perturb 0.1, disturbance sine)"}


def save_run(path, *flags, robot="two_link_planar", duration="0.3"):
    assert main(["run", "--robot", robot, "--duration", duration, *flags, "--save",
                 str(path)]) in (0, 3)
    return str(path)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    return {stem: save_run(folder / f"{stem}.npz", *flags) for stem, flags in RUNS.items()}


def row_of(text, label):
    line = next(x for x in text.splitlines() if x.startswith(f"| {label} |"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_labels_are_unique_and_say_what_differs(runs):
    comparison = compare_runs(list(runs.values()))
    assert list(comparison.runs) == [LABELS[s] for s in runs]
    assert comparison.files == {LABELS[s]: p for s, p in runs.items()}
    assert comparison.robot == "two_link_planar"


def test_the_table_holds_each_runs_sums(runs, capsys):
    assert main(["compare", *runs.values()]) == 0
    out = capsys.readouterr().out
    assert out.startswith("saved runs of robot two_link_planar: 3 runs; sums over joints\n")
    for stem, path in runs.items():
        res = SimulationResult.load(path)
        m = metrics.summary(res, settle=metrics.settle_window(res.duration, 1.0))
        cells = row_of(out, LABELS[stem])
        assert cells[1] == "ok"
        assert cells[2] == f"{sum(m['iae']):.4g}" and cells[4] == f"{sum(m['isv']):.4g}"
        assert cells[7] == f"{max(m['max_torque']):.4g}"
        assert f"  {LABELS[stem]}: {path} ({res.controller}; " in out  # the legend of files
    assert "Effective gains" not in out  # not saved with a run
    assert out.count("network: RMS(w − ŵ)/RMS(w)") == 2  # the two nnftc runs


def test_out_writes_the_tables_and_figures_of_every_run(runs, tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", *runs.values(), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    names = sorted(p.name for p in out.iterdir())
    assert names == ["error.png", "network_nnftc_perturb_0.1_disturbance_sine.png",
                     "network_nnftc_perturb_0.3_disturbance_none.png", "summary.md",
                     "table.csv", "table.md", "torque.png"]
    assert (out / "summary.md").read_text() == text
    results = {LABELS[s]: SimulationResult.load(p) for s, p in runs.items()}
    assert (out / "table.md").read_text() == table_markdown(table_rows(results, 1.0))
    table = list(csv.DictReader(io.StringIO((out / "table.csv").read_text())))
    assert [(r["controller"], r["joint"]) for r in table] == [
        (label, j) for label in results for j in ("joint1", "joint2")]
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_json_is_one_object_with_each_runs_provenance(runs, capsys):
    assert main(["compare", *runs.values(), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "ok" and out["robot"] == "two_link_planar"
    by_label = {r["controller"]: r for r in out["runs"]}
    assert set(by_label) == set(LABELS.values())
    first = by_label[LABELS["a"]]
    assert first["file"] == runs["a"] and first["run_controller"] == "nnftc"
    assert first["scenario"] == "perturb 0.3, friction urdf, disturbance none"
    res = SimulationResult.load(runs["a"])
    assert first["metrics"]["iae"] == pytest.approx(metrics.summary(res, settle=0.15)["iae"],
                                                    rel=1e-12)


def test_runs_sharing_controller_and_scenario_are_told_apart_by_file(runs, tmp_path):
    again = save_run(tmp_path / "again.npz", *RUNS["a"], "--seed", "4")
    labels = run_labels([SimulationResult.load(p) for p in (runs["a"], again)],
                        [runs["a"], again])
    assert labels == ["nnftc (a.npz)", "nnftc (again.npz)"]
    same = [SimulationResult.load(runs["a"])] * 2
    assert run_labels(same, [runs["a"]] * 2) == ["nnftc (a.npz) #1", "nnftc (a.npz) #2"]


def test_a_run_saved_after_diverging_is_a_row(runs, tmp_path, capsys):
    bad = save_run(tmp_path / "bad.npz", "--nominal", "two_link_planar_estimated",
                   "--controller", "fidc", "--control-dt", "0.002", "--param", "kp=1000",
                   "--param", "kd=500", duration="1")
    assert main(["compare", runs["a"], bad]) == 0
    cells = row_of(capsys.readouterr().out, "fidc")
    t = SimulationResult.load(bad).duration
    assert 0 < t < 1 and cells[1] == f"diverged (saved up to t = {t:.3f} s)"
    assert set(cells[2:]) == {"–"}


def one_line_error(capsys, argv):
    capsys.readouterr()  # what saving the runs printed
    assert main(argv) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.startswith("ftnn: error: ") and cap.err.count("\n") == 1
    return cap.err


def test_another_robot_is_refused(runs, tmp_path, capsys):
    other = save_run(tmp_path / "chain.npz", "--controller", "pd-gravity",
                     robot=str(FIXTURES / "light_chain5.urdf"), duration="0.05")
    err = one_line_error(capsys, ["compare", runs["a"], other])
    assert f"{other}: a run of robot " in err and "light_chain5.urdf" in err
    assert f"but {runs['a']} is of 'two_link_planar'" in err
    with pytest.raises(ResultFileError, match="only runs of one robot"):
        compare_runs([runs["a"], other])


def test_other_joints_are_refused(runs, tmp_path, capsys):
    locked = save_run(tmp_path / "locked.npz", "--controller", "pd-gravity", "--lock", "joint2")
    err = one_line_error(capsys, ["compare", runs["a"], runs["b"], locked])
    assert f"{locked}: joints ['joint1'], but {runs['a']} has ['joint1', 'joint2']" in err


def test_a_file_that_is_not_a_saved_run_is_refused(runs, tmp_path, capsys):
    text = tmp_path / "notes.npz"
    text.write_text("not an archive\n")
    other = tmp_path / "arrays.npz"
    np.savez(other, x=np.zeros(3))
    assert str(text) in one_line_error(capsys, ["compare", runs["a"], str(text)])
    err = one_line_error(capsys, ["compare", str(other), runs["a"]])
    assert re.search(rf"{re.escape(str(other))}: not a saved result: missing \[", err)
    assert "result file not found" in one_line_error(capsys, ["compare", runs["a"], "nope.npz"])


def test_one_run_or_live_flags_are_refused(runs, capsys):
    assert "two or more RUN.npz" in one_line_error(capsys, ["compare", runs["a"]])
    with pytest.raises(ParameterError, match="two or more"):
        compare_runs([runs["a"]])
    err = one_line_error(capsys, ["compare", runs["a"], runs["b"], "--robot", "panda",
                                  "--controllers", "ftc", "--lock", "joint1"])
    assert "takes --out, --settle and --json only, not --controllers, --robot, --lock" in err


def test_refusal_with_json_is_one_object(runs, tmp_path, capsys):
    locked = save_run(tmp_path / "locked.npz", "--controller", "pd-gravity", "--lock", "joint2")
    capsys.readouterr()
    assert main(["compare", runs["a"], locked, "--json"]) == 2
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "error" and out["failure"]["error"] == "ResultFileError"


GANTRY = FIXTURES / "viewer_gantry.urdf"


def _gantry_run(path, urdf, controller):
    return save_run(path, "--controller", controller, robot=str(urdf), duration="0.05")


def _without_saved_text(path, out):
    """A copy of the saved run ``path`` without its URDF text, as runs saved before it was."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    provenance = json.loads(str(arrays["meta_provenance"]))
    provenance.pop("urdf_text")
    arrays["meta_provenance"] = np.array(json.dumps(provenance))
    np.savez(out, **arrays)
    return str(out)


def test_runs_of_a_moved_urdf_are_matched_by_their_saved_text(tmp_path, capsys):
    # b was run from a byte copy of the gantry, deleted since: another path, the same robot.
    a = _gantry_run(tmp_path / "a.npz", GANTRY, "pd-gravity")
    copy = tmp_path / "moved" / "gtmp.urdf"
    copy.parent.mkdir()
    copy.write_text(GANTRY.read_text())
    b = _gantry_run(tmp_path / "b.npz", copy, "nnftc")
    copy.unlink()
    comparison = compare_runs([a, b])
    assert list(comparison.runs) == ["pd-gravity", "nnftc"]
    capsys.readouterr()
    assert main(["compare", a, b]) == 0
    assert "saved runs of robot viewer_gantry: 2 runs" in capsys.readouterr().out
    # runs saved before the text was: matched by their joints (names, units, effort limits)
    old = _without_saved_text(b, tmp_path / "old.npz")
    assert "urdf_text" not in SimulationResult.load(old).provenance
    assert list(compare_runs([a, old]).runs) == ["pd-gravity", "nnftc"]


def test_runs_of_another_urdf_text_are_refused_with_a_way_on(tmp_path, capsys):
    a = _gantry_run(tmp_path / "a.npz", GANTRY, "pd-gravity")
    heavier = tmp_path / "heavier.urdf"  # the same joints, another mass: another robot
    heavier.write_text(GANTRY.read_text().replace('<mass value="5"/>', '<mass value="6"/>'))
    b = _gantry_run(tmp_path / "b.npz", heavier, "nnftc")
    err = one_line_error(capsys, ["compare", a, b])
    assert f"{b}: a run of robot '{heavier}', but {a} is of '{GANTRY}'" in err
    assert "their saved URDF texts differ (line 3, column " in err
    assert 'mass value="6"' in err and 'mass value="5"' in err
    assert "save each run from one URDF (ftnn run --robot URDF --save RUN.npz)" in err
    assert "ftnn compare --robot URDF --controllers A,B" in err
    # without saved texts, the joints tell: here they are the same, so the runs are compared
    old_a, old_b = (_without_saved_text(p, tmp_path / f"old_{n}.npz") for n, p in (("a", a),
                                                                                   ("b", b)))
    assert len(compare_runs([old_a, old_b]).runs) == 2
    # and another arm without saved text is refused by its joints
    other = _without_saved_text(save_run(tmp_path / "chain.npz", "--controller", "pd-gravity",
                                         robot=str(FIXTURES / "light_chain5.urdf"),
                                         duration="0.05"), tmp_path / "old_chain.npz")
    with pytest.raises(ResultFileError, match=r"not both carry their URDF text, and their joints "
                                              r"differ: .*x \[m, effort 500\]"):
        compare_runs([old_a, other])


def test_runs_logged_at_other_periods_compare_on_every_instant(runs, tmp_path, capsys):
    """A run saved with --log-every 10 says its logging period, and its row's metrics are
    those of the same run logged every instant.
    """
    every = save_run(tmp_path / "a10.npz", *RUNS["a"], "--log-every", "10")
    res = SimulationResult.load(every)
    assert res.log_every == 10 and res.log_dt == pytest.approx(0.01) and len(res.t) == 31
    capsys.readouterr()
    assert main(["compare", runs["a"], every, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["runs"]
    assert [r["log_dt_s"] for r in rows] == [pytest.approx(0.001), pytest.approx(0.01)]
    for key in ("iae", "itae", "isv", "rms_error", "max_error", "chattering", "max_torque"):
        np.testing.assert_allclose(rows[1]["metrics"][key], rows[0]["metrics"][key], rtol=1e-12)
    assert main(["compare", runs["a"], every]) == 0
    assert "logged every 0.01 s" in capsys.readouterr().out
    html = tmp_path / "a10.html"  # replayed from its 31 rows, interpolated between them
    assert main(["replay", every, "--html", str(html)]) == 0
    assert f"ftnn: wrote {html}" in capsys.readouterr().err and html.stat().st_size > 0


def test_stream_writes_the_save_file_and_needs_it(tmp_path, capsys):
    path = tmp_path / "s.npz"
    save_run(path, "--controller", "pd-gravity", "--log-every", "5", "--stream")
    assert f"ftnn: wrote {path}" in capsys.readouterr().err.splitlines()
    assert not (tmp_path / "s.npz.partial").exists()
    res = SimulationResult.load(path)
    assert res.log_every == 5 and res.status == "ok" and res.provenance["scenario"]
    assert main(["run", "--robot", "two_link_planar", "--duration", "0.3", "--stream"]) == 2
    assert capsys.readouterr().err.strip().endswith(
        "--stream writes the run to its --save file as it goes: give --save FILE.npz")


def test_the_first_difference_of_two_texts_shows_where_they_differ():
    from ftnn.analysis.comparison import _first_difference

    head = "<!-- autogenerated by xacro from /tmp/" + "a" * 80 + "/"
    said = _first_difference(head + "panda.urdf.xacro -->", head + "ur5.urdf.xacro -->")
    assert said.startswith(f"line 1, column {len(head) + 1}: ")
    assert "panda" in said and "ur5" in said  # a long common prefix no longer hides them
    assert _first_difference("x\ny", "x\nz") == "line 2, column 1: 'y' vs 'z'"
    assert _first_difference("x", "x\ny") == "line 2: one text ends there"
