"""A sweep keeps what it computed: rows on disk as they finish, SIGINT/SIGTERM stop it with what
finished written and no process left, a dead worker costs at most its own job (process pool and
Dask), ``--resume`` ends with the files of an uninterrupted sweep, and a plan of a billion runs is
refused up front in flat memory (issue 23, items 1 and 2).
"""

import json
import math
import os
import signal
import subprocess
import sys
import time
import tracemalloc
import warnings
from pathlib import Path

import psutil
import pytest

from ftnn.cli import main
from ftnn.errors import ParameterError, SweepRowWarning, SweepTooLargeError, WorkerDiedWarning
from ftnn.scenario import Scenario
from ftnn.sweep import RunStore, check_sweep_fits, plan, run_jobs, summarize, summary_markdown
from ftnn.sweep.runs import job_rows
from ftnn.sweep.store import ROWS_FILE, encode, read_rows

#: A small but not tiny sweep of the two-link arm: 80 runs of 0.2 s in jobs of 2 (~5 s on two
#: cores), long enough to be signalled after its first rows and before its end.
SWEEP = ["sweep", "--robot", "two_link_planar", "--controllers", "computed-torque,fidc",
         "--seeds", "20", "--perturb", "0,0.1", "--duration", "0.2", "--control-dt", "0.001",
         "--workers", "2", "--max-batch", "2", "--no-bare"]
PLANNED = 80
#: Runs of the signalled sweeps lengthened so that, on an idle machine too, the signal comes
#: after the first rows and well before the end (the lockstep batches take ~20 ms a job at 0.2 s).
LONGER = ["--duration", "2.0"]


def start(out, *extra):
    """``ftnn sweep`` in its own session (a process group, as a terminal's foreground job)."""
    return subprocess.Popen([sys.executable, "-m", "ftnn", *SWEEP, "--out", str(out), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def wait_for_rows(proc, out, timeout=90.0):
    """Wait until the sweep has written a row; returns its worker processes (psutil)."""
    rows = Path(out) / ROWS_FILE
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if rows.exists() and rows.read_bytes().count(b"\n") >= 1:
            return psutil.Process(proc.pid).children(recursive=True)
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError("no row written in time")


def survivors(procs, grace=10.0):
    """The processes of ``procs`` still running ``grace`` seconds after the parent exited (a
    helper such as multiprocessing's resource tracker exits once the parent's pipe closes)."""
    _, alive = psutil.wait_procs(procs, timeout=grace)
    out = []
    for p in alive:
        try:
            if p.status() != psutil.STATUS_ZOMBIE:
                out.append((p.pid, p.cmdline()))
        except psutil.NoSuchProcess:
            continue
    return out


def csv_rows(path):
    return Path(path).read_text().splitlines()


def metric_columns(path):
    """runs.csv without its wall and CPU time columns (they differ between sessions by
    nature)."""
    lines = [line.split(",") for line in csv_rows(path)]
    drop = {lines[0].index("wall_s"), lines[0].index("cpu_s")}
    return [[c for i, c in enumerate(line) if i not in drop] for line in lines]


@pytest.mark.parametrize("signum, engine", [(signal.SIGINT, "process"),
                                            (signal.SIGTERM, "process"),
                                            (signal.SIGINT, "dask")])
def test_a_signalled_sweep_keeps_its_rows_and_leaves_no_process(signum, engine, tmp_path):
    out = tmp_path / "sw"
    proc = start(out, "--engine", engine, *LONGER)
    workers = wait_for_rows(proc, out)
    assert workers  # the pool's processes
    t0 = time.monotonic()
    if signum == signal.SIGINT:  # Ctrl-C: the terminal signals the whole group, twice here
        os.killpg(proc.pid, signal.SIGINT)
        time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGINT)
    else:
        os.kill(proc.pid, signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=30)
    stopped = time.monotonic() - t0
    assert proc.returncode == 128 + signum, stderr
    assert "Traceback" not in stderr and "Traceback" not in stdout
    assert stopped < 15, stopped  # seconds, not the rest of the sweep
    assert survivors(workers) == []
    rows, _ = read_rows(out / ROWS_FILE)
    saved = json.loads((out / "sweep.json").read_text())
    assert 1 <= len(rows) < PLANNED
    assert len(saved["runs"]) == len(rows) and saved["missing"] == PLANNED - len(rows)
    assert saved["interrupted"] == signal.Signals(signum).name
    assert len(csv_rows(out / "runs.csv")) == 1 + len(rows)
    assert f"{len(rows)} of {PLANNED} runs finished, {PLANNED - len(rows)} missing" in stderr
    if signum != signal.SIGINT or engine != "process":
        return
    # --resume runs only the missing runs (on one worker now: the jobs stay the first session's)
    assert main([*SWEEP, *LONGER, "--workers", "1", "--out", str(out), "--resume"]) == 0
    resumed = json.loads((out / "sweep.json").read_text())
    assert resumed["resumed_from"] == len(rows) and resumed["missing"] == 0
    again, _ = read_rows(out / ROWS_FILE)
    assert sorted(again) == list(range(PLANNED))
    assert {i: again[i]["rms_error"] for i in rows} == {i: r["rms_error"] for i, r in rows.items()}


def test_a_resumed_sweep_ends_with_the_files_of_an_uninterrupted_one(tmp_path):
    """What an interrupted sweep leaves (its plan, the rows of the jobs that finished, a torn
    line), resumed with another number of workers, ends with the files of a whole sweep."""
    small = [*SWEEP[:SWEEP.index("--seeds") + 1], "4", *SWEEP[SWEEP.index("--seeds") + 2:]]
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert main([*small, "--out", str(whole)]) == 0
    cut.mkdir()
    (cut / "plan.json").write_bytes((whole / "plan.json").read_bytes())
    lines = (whole / ROWS_FILE).read_bytes().splitlines(keepends=True)
    finished = sorted(lines, key=lambda line: json.loads(line)["index"])[:6]  # 3 jobs of 2
    (cut / ROWS_FILE).write_bytes(b"".join(finished) + lines[-1][:40])
    assert main([*small, "--workers", "1", "--out", str(cut), "--resume"]) == 0
    assert json.loads((cut / "sweep.json").read_text())["resumed_from"] == 6
    for name in ("summary.csv", "robustness.png", "plan.json"):
        assert (cut / name).read_bytes() == (whole / name).read_bytes(), name
    assert metric_columns(cut / "runs.csv") == metric_columns(whole / "runs.csv")
    rows, good = read_rows(cut / ROWS_FILE)
    assert sorted(rows) == list(range(16)) and good == (cut / ROWS_FILE).stat().st_size


def test_a_killed_pool_worker_costs_nothing_but_a_rerun(tmp_path):
    out = tmp_path / "sw"
    proc = start(out)
    workers = wait_for_rows(proc, out)
    parent = psutil.Process(proc.pid).cmdline()
    pool = [p for p in workers if p.cmdline() == parent]  # forked workers, not helpers
    assert pool
    pool[0].kill()
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert "Traceback" not in stderr
    assert "warning: a worker process of the sweep died" in stderr
    rows, _ = read_rows(out / ROWS_FILE)
    assert sorted(rows) == list(range(PLANNED))
    assert all(r["status"] == "ok" for r in rows.values())


def _die_on_three(job):
    """A job function whose job 3 kills its own worker process, every time; each attempt leaves
    a file, so that the attempts can be counted."""
    index, folder = job
    Path(folder, f"attempt-{index}-{time.monotonic_ns()}").touch()
    if index == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    return index * 10


@pytest.mark.parametrize("engine", ["process", "dask"])
def test_a_job_that_kills_its_worker_is_retried_once_then_recorded(engine, tmp_path):
    if engine == "dask":  # the worker processes are spawned: send this function by value
        cloudpickle = pytest.importorskip("cloudpickle")
        cloudpickle.register_pickle_by_value(sys.modules[__name__])
    done, failed = {}, {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WorkerDiedWarning)
        run_jobs(_die_on_three, ((i, str(tmp_path)) for i in range(8)), engine, workers=2,
                 done=lambda job, r: done.__setitem__(job[0], r),
                 failed=lambda job, why: failed.__setitem__(job[0], why))
    assert done == {i: 10 * i for i in range(8) if i != 3}
    assert list(failed) == [3] and "died twice" in failed[3]
    attempts = len(list(tmp_path.glob("attempt-3-*")))
    assert attempts == 2  # once, and once again


def test_rows_file_ignores_a_torn_last_line_and_resume_cuts_it(tmp_path):
    base = Scenario(robot="two_link_planar", duration=0.05, control_dt=1e-3)
    specs = plan({"computed-torque": base}, seeds=3, levels=[0.0])
    key = specs.key()
    store = RunStore(tmp_path, key, resume=False)
    rows = [{"index": i, "controller": "computed-torque", "perturb": 0.0, "amplitude": None,
             "seed": i, "status": "ok" if i else "diverged", "rms_error": math.nan if not i
             else 0.1 * i} for i in range(2)]
    store.append(rows)
    store.close()
    path = tmp_path / ROWS_FILE
    with open(path, "ab") as f:
        f.write(encode([{**rows[1], "index": 2}])[:-7])  # killed mid-write
    with pytest.warns(SweepRowWarning, match=r"1 line ignored.*line 3: torn \(no newline"):
        got, good = read_rows(path)
    assert sorted(got) == [0, 1] and math.isnan(got[0]["rms_error"])
    assert good == len(encode(rows))
    with pytest.raises(ParameterError, match=r"unfinished sweep \(2 of 3 runs\).*--resume"):
        RunStore(tmp_path, key, resume=False)
    other = plan({"computed-torque": base.replace(duration=0.1)}, seeds=4, levels=[0.0]).key()
    with pytest.raises(ParameterError, match=r"different sweep; differing: runs: 3 there, 4 now; "
                                             r"scenarios.computed-torque.duration: 0.05 there, "
                                             r"0.1 now; seeds: 3 there, 4 now$"):
        RunStore(tmp_path, other, resume=True)
    with pytest.warns(SweepRowWarning, match="line 3: torn"):
        again = RunStore(tmp_path, key, resume=True)
    again.close()
    assert path.read_bytes() == encode(rows) and sorted(again.kept) == [0, 1]
    path.write_bytes(b"not a row\n" + encode(rows))
    with pytest.warns(SweepRowWarning, match="line 1: not JSON"):
        assert sorted(read_rows(path)[0]) == [0, 1]


def test_a_billion_run_plan_is_lazy():
    base = Scenario(robot="two_link_planar", duration=0.05, control_dt=1e-3)
    tracemalloc.start()
    specs = plan({"computed-torque": base, "fidc": base.replace(controller="fidc")},
                 seeds=10**9, levels=[0.0, 0.1])
    last = specs[-1]
    first_job = next(specs.chunks(workers=2, max_batch=128))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert len(specs) == 4 * 10**9 and peak < 2e6, peak
    assert (last.index, last.label, last.perturb, last.seed) == (4 * 10**9 - 1, "fidc", 0.1,
                                                                 10**9 - 1)
    assert last.scenario.seed == 10**9 - 1 and last.scenario.controller == "fidc"
    assert first_job == list(range(128))
    assert [s.index for s in specs[5:8]] == [5, 6, 7]


def test_the_billion_seed_sweep_is_refused_up_front_with_its_size(tmp_path):
    # the command's own peak memory (RUSAGE_CHILDREN would be the largest child the test
    # session ever waited for, e.g. a notebook kernel), written by a wrapper on its way out
    rss = tmp_path / "peak_kb"
    wrapper = ("import resource, sys\nfrom ftnn.cli import main\ntry:\n    code = main(sys.argv[2:])\n"
               "finally:\n    open(sys.argv[1], 'w').write(str(resource.getrusage("
               "resource.RUSAGE_SELF).ru_maxrss))\nsys.exit(code)\n")
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", wrapper, str(rss), "sweep", "--robot",
                           "two_link_planar", "--controllers", "computed-torque", "--seeds",
                           "1000000000", "--perturb", "0", "--duration", "0.05", "--no-bare",
                           "--out", str(tmp_path / "sw")], capture_output=True, text=True,
                          timeout=60)
    took = time.monotonic() - t0
    peak_kb = int(rss.read_text())
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "a sweep of 1000000000 runs" in proc.stderr and "GB" in proc.stderr
    # flat: ~190 MB with a warm kernel cache, ~690 MB in a fresh install (CI), far from the
    # ~480 GB a plan built up front would need
    assert took < 30 and peak_kb < 1_500_000, (took, peak_kb)
    assert not (tmp_path / "sw" / ROWS_FILE).exists()


def test_the_size_check_names_disk_memory_and_time():
    with pytest.raises(SweepTooLargeError, match=r"needs about 1.5e\+03 GB"):
        check_sweep_fits(10**9, "/", run_seconds=1.0)
    with pytest.raises(SweepTooLargeError, match=r"holds about 3 GB of rows .* 1 GB of memory"):
        check_sweep_fits(10**6, "/", run_seconds=1.0, free_memory=10**9)
    with pytest.raises(SweepTooLargeError, match=r"takes at least 2.78 h on 2 workers.*"
                                                 r"--max-hours 1.*--max-hours 0"):
        check_sweep_fits(10, "/", run_seconds=10**4, cost=2.0, workers=2, max_hours=1)
    check_sweep_fits(10, "/", run_seconds=10**4, cost=2.0, workers=2, max_hours=0)


def test_diverged_runs_are_counted_never_a_nan_statistic(tmp_path, capsys):
    status = main(["sweep", "--robot", "two_link_planar", "--controllers", "computed-torque",
                   "--seeds", "2", "--perturb", "0", "--duration", "0.1", "--control-dt", "0.001",
                   "--disturbance", "sine", "--disturbance-amplitude", "0.1,1e7", "--workers",
                   "1", "--no-bare", "--out", str(tmp_path)])
    text = capsys.readouterr().out
    assert status == 0
    assert "nan" not in text.lower()
    assert "no run ok" in text and "2 diverged of 4 runs: left out of the statistics" in text
    assert "nan" not in (tmp_path / "summary.csv").read_text().lower()
    rows = [{"controller": "c", "perturb": 0.0, "amplitude": None, "status": "failed",
             **dict.fromkeys(("rms_error", "max_error", "iae", "itae", "isv", "chattering",
                              "max_torque"), math.nan)}]
    (entry,) = summarize(rows)
    assert entry["failed"] == 1 and entry["rms_error_mean"] is None
    assert "nan" not in summary_markdown([entry]) and "(+1 failed)" in summary_markdown([entry])


def test_a_sweep_longer_than_max_hours_is_refused_after_the_bare_loop(tmp_path, capsys):
    status = main(["sweep", "--robot", "two_link_planar", "--controllers", "computed-torque",
                   "--seeds", "3", "--perturb", "0", "--duration", "0.05", "--max-hours", "1e-9",
                   "--out", str(tmp_path / "sw")])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1, err
    assert "a sweep of 3 runs (0.15 simulated s) takes at least" in err
    assert "more than --max-hours 1e-09" in err and "--max-hours 0 for no bound" in err
    assert not (tmp_path / "sw" / ROWS_FILE).exists()


def _stop_on_three(job):
    """A job function whose job 3 stops its own worker (SIGSTOP, never continued), every time;
    each attempt leaves a file."""
    index, folder = job
    Path(folder, f"attempt-{index}-{time.monotonic_ns()}").touch()
    if index == 3:
        os.kill(os.getpid(), signal.SIGSTOP)
    return index * 10


@pytest.mark.parametrize("engine, stall", [("process", 1.0), ("dask", 3.0)])
def test_a_job_that_stops_its_worker_is_rerun_once_then_failed(engine, stall, tmp_path):
    if engine == "dask":
        cloudpickle = pytest.importorskip("cloudpickle")
        cloudpickle.register_pickle_by_value(sys.modules[__name__])
    done, failed = {}, {}
    me = psutil.Process()
    t0 = time.monotonic()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WorkerDiedWarning)
        run_jobs(_stop_on_three, ((i, str(tmp_path)) for i in range(8)), engine, workers=2,
                 done=lambda job, r: done.__setitem__(job[0], r),
                 failed=lambda job, why: failed.__setitem__(job[0], why), stall=stall)
    took = time.monotonic() - t0
    assert done == {i: 10 * i for i in range(8) if i != 3}
    assert list(failed) == [3] and f"made no progress for {stall:g} s" in failed[3]
    assert len(list(tmp_path.glob("attempt-3-*"))) == 2  # once, and once again
    assert took > 2 * stall and took < 90, took
    stopped = [p for p in me.children(recursive=True) if p.status() == psutil.STATUS_STOPPED]
    assert stopped == []  # the stopped workers were killed


def test_a_stall_must_be_a_positive_number_of_seconds():
    for bad in (0, -1.0, math.nan, math.inf):
        with pytest.raises(ParameterError, match="stall must be a finite number of seconds > 0"):
            run_jobs(_stop_on_three, [], "process", done=lambda job, r: None, stall=bad)


def test_a_sweep_whose_stopped_worker_never_continues_finishes(tmp_path):
    out = tmp_path / "sw"
    # 10 s: a fresh worker's first job is silent for ~3 s on a loaded 2-core machine (its
    # first call of each kernel) before its first progress report
    proc = start(out, *LONGER, "--stall-timeout", "10")
    workers = wait_for_rows(proc, out)
    parent = psutil.Process(proc.pid).cmdline()
    pool = [p for p in workers if p.cmdline() == parent]
    t0 = time.monotonic()
    pool[0].suspend()
    stdout, stderr = proc.communicate(timeout=120)
    took = time.monotonic() - t0
    assert proc.returncode == 0, stderr
    assert "Traceback" not in stderr
    assert "made no progress for 10 s (stopped or hung) and was killed" in stderr
    rows, _ = read_rows(out / ROWS_FILE)
    assert sorted(rows) == list(range(PLANNED))
    assert all(r["status"] == "ok" for r in rows.values())
    assert survivors(workers) == []
    assert took < 90, took


@pytest.mark.parametrize("engine", ["process", "dask"])
def test_killing_the_parent_kills_its_workers(engine, tmp_path):
    out = tmp_path / "sw"
    proc = start(out, "--engine", engine, *LONGER)
    workers = wait_for_rows(proc, out)
    assert workers
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    assert survivors(workers, grace=10) == []


def _die_on_first(job):
    """A sweep's job function (``ftnn.sweep.job_rows``) whose job of run 0 kills its worker."""
    if job.specs[0].index == 0:
        os.kill(os.getpid(), signal.SIGKILL)
    return job_rows(job)


def test_a_sweep_with_failed_runs_exits_nonzero_saying_how_many(tmp_path, capsys, monkeypatch):
    import ftnn.sweep

    monkeypatch.setattr(ftnn.sweep, "job_rows", _die_on_first)  # the forked workers see it
    status = main(["sweep", "--robot", "two_link_planar", "--controllers", "computed-torque",
                   "--seeds", "3", "--perturb", "0", "--duration", "0.02", "--control-dt",
                   "0.001", "--workers", "1", "--max-batch", "1", "--no-bare",
                   "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert status == 4, err
    assert ("ftnn: 1 of 3 runs failed (their worker process died or made no progress, twice; "
            "the rows' message says which): run them again with the same command and "
            "--resume") in err.splitlines()
    rows, _ = read_rows(tmp_path / ROWS_FILE)
    assert [rows[i]["status"] for i in range(3)] == ["failed", "ok", "ok"]
    assert "died twice" in rows[0]["message"]
    assert json.loads((tmp_path / "sweep.json").read_text())["failed"] == 1


def test_a_dask_sweep_prints_only_ftnn_lines_on_stderr_when_a_worker_dies(tmp_path):
    out = tmp_path / "sw"
    proc = start(out, "--engine", "dask", *LONGER)
    workers = wait_for_rows(proc, out)
    dask_workers = [p for p in workers if "spawn_main" in " ".join(p.cmdline())]
    assert dask_workers
    dask_workers[0].kill()
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert lines and all(line.startswith("ftnn: ") for line in lines), stderr


def test_quiet_loggers_reach_the_loggers_dask_configures_on_their_own():
    """distributed.client has its own level (dask's config: warning), which the 'distributed'
    logger's level does not override: quieting must reach it (a lost key's 'Couldn't gather'
    warning came through), and restore it after.
    """
    import logging

    pytest.importorskip("distributed")
    from ftnn.sweep.engines import _quiet_loggers

    client = logging.getLogger("distributed.client")
    before = client.level
    with _quiet_loggers():
        assert client.getEffectiveLevel() == logging.CRITICAL
    assert client.level == before
