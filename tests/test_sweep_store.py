"""A sweep's folder is its own (issue 29, item 4): ``plan.json`` records a digest of every input
and ``--resume`` refuses any change naming the key in full; rows are checked against the plan;
store files that are links are not followed; a second writer is refused; corrupt store files
give one line each.
"""

import hashlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ftnn.cli import main
from ftnn.errors import ParameterError, SweepRowWarning, SweepStoreError
from ftnn.robot.sources import bundled_robots
from ftnn.scenario import Scenario
from ftnn.sweep import RunStore, failed_row, plan
from ftnn.sweep.store import LOCK_FILE, PLAN_FILE, ROWS_FILE, differences, encode, scan_rows

ARM = bundled_robots()["two_link_planar"]


def tiny(robot=str(ARM), seeds=3, **changes):
    """A plan of ``seeds`` runs of computed torque on ``robot``, 0.02 s each."""
    base = Scenario(robot=robot, controller="computed-torque", duration=0.02, control_dt=1e-3,
                    **changes)
    return plan({"computed-torque": base}, seeds=seeds, levels=[0.0])


def ok_row(spec, rms=0.01):
    """A finished row of run ``spec``: a failed row's keys with status ok and metrics set."""
    r = failed_row(spec, "x")
    return {**r, "status": "ok", "mode": "single", "message": "", "wall_s": 0.1, "cpu_s": 0.1,
            **{k: rms for k in r if k in ("rms_error", "max_error", "iae", "itae", "isv",
                                          "chattering", "max_torque")}}


def unfinished(out, specs, rows):
    """A folder as an interrupted sweep of ``specs`` leaves it, with ``rows`` written."""
    with RunStore(out, specs.key(), resume=False, plan=specs) as store:
        store.append(rows)


def test_the_plan_records_a_digest_of_every_input_file_and_ftnn_version(tmp_path):
    nominal = tmp_path / "nominal.urdf"
    shutil.copy(bundled_robots()["two_link_planar_estimated"], nominal)
    inputs = tiny(nominal_urdf=str(nominal)).key()["inputs"]
    assert inputs["files"] == {
        str(ARM): "sha256:" + hashlib.sha256(ARM.read_bytes()).hexdigest(),
        str(nominal): "sha256:" + hashlib.sha256(nominal.read_bytes()).hexdigest()}
    import importlib.metadata
    assert inputs["ftnn"] == importlib.metadata.version("ftnn")


def test_resume_after_an_edited_urdf_is_refused_naming_the_file_in_full(tmp_path):
    arm = tmp_path / "a folder with a long name" / "arm.urdf"
    arm.parent.mkdir()
    shutil.copy(ARM, arm)
    specs = tiny(str(arm))
    before = hashlib.sha256(arm.read_bytes()).hexdigest()
    unfinished(tmp_path / "sw", specs, [ok_row(specs[0])])
    arm.write_text(arm.read_text().replace('<mass value="', '<mass value="1'))
    after = hashlib.sha256(arm.read_bytes()).hexdigest()
    with pytest.raises(ParameterError) as err:
        RunStore(tmp_path / "sw", tiny(str(arm)).key(), resume=True)
    assert str(err.value) == (
        f"--resume: {tmp_path / 'sw'} holds a different sweep; differing: "
        f'inputs.files["{arm}"]: "sha256:{before}" there, "sha256:{after}" now')


def test_resume_under_another_ftnn_version_is_refused(tmp_path, monkeypatch):
    specs = tiny()
    unfinished(tmp_path, specs, [])
    monkeypatch.setattr(sys.modules["ftnn.sweep.plan"], "ftnn_version", lambda: "99.0")
    with pytest.raises(ParameterError, match=r'differing: inputs.ftnn: "[^"]+" there, "99.0" now$'):
        RunStore(tmp_path, tiny().key(), resume=True)


def test_differences_name_each_leaf_key_in_full():
    old = {"runs": 4, "scenarios": {"fidc": {"control_dt": 0.001, "lock": []}},
           "inputs": {"files": {"/a.b/arm.urdf": "sha256:1"}}}
    new = {"runs": 4, "scenarios": {"fidc": {"control_dt": 0.0005, "lock": ["j1"]}},
           "inputs": {"files": {"/a.b/arm.urdf": "sha256:2"}}, "batch": True}
    got = [(k, a, b) for k, a, b in differences(old, new)]
    assert [k for k, _, _ in got] == ["batch", 'inputs.files["/a.b/arm.urdf"]',
                                      "scenarios.fidc.control_dt", "scenarios.fidc.lock"]
    assert got[2][1:] == (0.001, 0.0005) and got[3][1:] == ([], ["j1"])


def test_a_long_scenario_difference_is_named_not_truncated(tmp_path):
    unfinished(tmp_path, tiny(), [])
    with pytest.raises(ParameterError) as err:
        RunStore(tmp_path, tiny(lock=("joint1",)).key(), resume=True)
    assert str(err.value).endswith('differing: scenarios.computed-torque.lock: [] there, '
                                   '["joint1"] now')


def test_each_line_is_checked_against_the_plan():
    specs = tiny(seeds=4)
    good = [ok_row(specs[i]) for i in range(4)]
    lines = [
        good[0],                                   # line 1: kept
        {**good[1], "index": 99},                  # 2: not a run of this plan
        {**good[1], "seed": 7},                    # 3: index 1 is seed 1 here
        {**good[1], "controller": "fidc"},         # 4: another controller
        good[0],                                   # 5: a second row of a finished run
        failed_row(specs[2], "died"),              # 6: kept, then replaced by 7
        good[2],                                   # 7: a failed run run again: kept
        {k: v for k, v in good[3].items() if k != "status"},   # 8: no status
        {**good[3], "index": True},                # 9: a boolean is not an index
        {**good[3], "rms_error": "0.1"},           # 10: a metric that is a string
        {**good[3], "extra": [1]},                 # 11: a nested value
        "a row", [1, 2],                           # 12, 13: not objects
    ]
    data = b"".join(json.dumps(x).encode() + b"\n" for x in lines) + b"{\"ind"
    scan = scan_rows(data, specs)
    assert sorted(scan.rows) == [0, 2]
    assert scan.rows[2]["status"] == "ok" and scan.kept == [
        json.dumps(x).encode() + b"\n" for x in (good[0], lines[5], good[2])]
    assert scan.problems == [
        "line 2: run 99 is not in this sweep of 4 runs",
        "line 3: run 1 has seed 7, this sweep's 1",
        'line 4: run 1 has controller "fidc", this sweep\'s "computed-torque"',
        "line 5: a second row of run 0",
        "line 8: no 'status'",
        "line 9: 'index' is true, not an integer",
        "line 10: 'rms_error' is \"0.1\", not a number or null",
        "line 11: 'extra' is [1], not a JSON scalar",
        "line 12: a string, not a row object",
        "line 13: a list, not a row object",
        "line 14: torn (no newline: the sweep was killed while writing it)",
    ]
    assert scan.good == len(data) - len(b"{\"ind")


def test_resume_ignores_foreign_and_duplicated_rows_with_one_warning_and_rewrites(tmp_path):
    specs = tiny(seeds=4)
    good = [ok_row(specs[0], 0.0037), ok_row(specs[1], 0.0037)]
    unfinished(tmp_path, specs, [*good, {**good[0], "index": 99, "rms_error": 11.19}, good[1]])
    with pytest.warns(SweepRowWarning) as caught:
        store = RunStore(tmp_path, specs.key(), resume=True, plan=specs)
    store.close()
    (w,) = caught
    assert str(w.message) == (
        f"{tmp_path / ROWS_FILE}: 2 lines ignored, not rows of this sweep (their runs run "
        "again): line 3: run 99 is not in this sweep of 4 runs; line 4: a second row of run 1")
    assert sorted(store.kept) == [0, 1]
    assert all(r["rms_error"] == 0.0037 for r in store.kept.values())
    assert (tmp_path / ROWS_FILE).read_bytes() == encode(good)  # only this sweep's rows now


@pytest.mark.parametrize("name", [ROWS_FILE, PLAN_FILE, LOCK_FILE])
@pytest.mark.parametrize("resume", [True, False])
def test_a_store_file_that_is_a_link_is_refused_not_followed(tmp_path, name, resume):
    specs = tiny()
    out = tmp_path / "sw"
    unfinished(out, specs, [ok_row(specs[0])])
    outside = tmp_path / "outside"
    (out / name).rename(outside)
    (out / name).symlink_to(outside)
    before = outside.read_bytes()
    with pytest.raises(SweepStoreError, match=rf"^{out / name} is a symbolic link \(to "
                                              rf"{outside}\), not the sweep's own"):
        RunStore(out, specs.key(), resume=resume, plan=specs)
    assert outside.read_bytes() == before


def test_a_second_writer_is_refused_until_the_first_ends(tmp_path):
    specs = tiny()
    with RunStore(tmp_path, specs.key(), resume=False):
        with pytest.raises(SweepStoreError, match=rf"^{tmp_path} is being written by another "
                                                  rf"sweep \(pid {os.getpid()}, holding "):
            RunStore(tmp_path, specs.key(), resume=True)
    RunStore(tmp_path, specs.key(), resume=True).close()  # released by close


def test_a_killed_writer_leaves_no_lock_and_a_live_one_is_named(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom ftnn.sweep import RunStore\n"
         "RunStore(sys.argv[1], {'runs': 1}, resume=False)\nprint('held', flush=True)\n"
         "time.sleep(60)\n", str(tmp_path / "sw")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(SweepStoreError, match=rf"another sweep \(pid {holder.pid},"):
            RunStore(tmp_path / "sw", {"runs": 1}, resume=True)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=10)
    RunStore(tmp_path / "sw", {"runs": 1}, resume=True).close()


SMALL = ["sweep", "--robot", str(ARM), "--controllers", "computed-torque", "--seeds", "3",
         "--perturb", "0", "--duration", "0.02", "--control-dt", "0.001", "--workers", "1",
         "--no-bare"]


def corrupt(out, case):
    """Damage a finished sweep folder ``out`` as ``case`` says."""
    rows = out / ROWS_FILE
    if case == "plan.json is a list":
        (out / PLAN_FILE).write_text("[1, 2]\n")
    elif case == "plan.json is not JSON":
        (out / PLAN_FILE).write_text("{\"runs\": 3,\n")
    elif case == "rows.jsonl is a folder":
        rows.unlink()
        rows.mkdir()
    elif case == "rows.jsonl is missing":
        rows.unlink()
    else:
        lines = rows.read_bytes().splitlines(keepends=True)
        extra = {"a row without status": json.dumps({k: v for k, v in json.loads(lines[0])
                                                     .items() if k != "status"}),
                 "a line that is a string": '"hello"', "a line that is a list": "[1, 2]"}[case]
        rows.write_bytes(lines[0] + extra.encode() + b"\n" + lines[1])


REFUSED = {"plan.json is a list": "is not a sweep's plan (a list, not an object): remove it or "
                                  "choose another --out",
           "plan.json is not JSON": "is not a sweep's plan (not JSON: ",
           "rows.jsonl is a folder": "is a folder, not a sweep's rows file: remove it or choose "
                                     "another --out"}
IGNORED = {"a row without status": "1 line ignored, not rows of this sweep (their runs run "
                                   "again): line 2: no 'status'",
           "a line that is a string": "line 2: a string, not a row object",
           "a line that is a list": "line 2: a list, not a row object",
           "rows.jsonl is missing": "is missing: no run of the sweep is kept, every run runs"}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished tiny sweep's folder, copied by each test."""
    out = tmp_path_factory.mktemp("finished") / "sw"
    assert main([*SMALL, "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("case", [*REFUSED, *IGNORED])
def test_each_corrupt_store_file_is_one_line(case, finished, tmp_path, capsys):
    out = tmp_path / "sw"
    shutil.copytree(finished, out)
    (out / LOCK_FILE).unlink()
    corrupt(out, case)
    capsys.readouterr()
    status = main([*SMALL, "--out", str(out), "--resume"])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    store_lines = [line for line in err.splitlines() if str(out / "") in line
                   and "wrote" not in line]
    assert len(store_lines) == 1, err
    if case in REFUSED:
        assert status == 2 and err.count("\n") == 1
        assert store_lines[0].startswith("ftnn: error: ") and REFUSED[case] in store_lines[0]
    else:
        assert status == 0, err
        assert store_lines[0].startswith("ftnn: warning: ") and IGNORED[case] in store_lines[0]
        rows = [json.loads(line) for line in (out / ROWS_FILE).read_text().splitlines()]
        assert sorted(r["index"] for r in rows) == [0, 1, 2]  # the lost runs ran again
        assert all(not math.isnan(r["rms_error"]) for r in rows)


def test_a_sweep_on_a_folder_being_written_exits_2_naming_the_writer(tmp_path, capsys):
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom ftnn.sweep import RunStore\n"
         "RunStore(sys.argv[1], {'runs': 1}, resume=False)\nprint('held', flush=True)\n"
         "time.sleep(60)\n", str(tmp_path / "sw")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        t0 = time.monotonic()
        for resume in ([], ["--resume"]):
            assert main([*SMALL, "--out", str(tmp_path / "sw"), *resume]) == 2
            err = capsys.readouterr().err
            assert err == (f"ftnn: error: {tmp_path / 'sw'} is being written by another sweep "
                           f"(pid {holder.pid}, holding {tmp_path / 'sw' / LOCK_FILE}): wait "
                           "for it to end, or choose another --out\n")
        assert time.monotonic() - t0 < 30
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=10)
    assert not Path(tmp_path / "sw" / "runs.csv").exists()
