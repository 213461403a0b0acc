"""Huge and deep models, and the messages the hostile probe of issue 29 found wrong.

Pinocchio's URDF builder recurses once per level of the link tree: a chain deep enough kills
the process with SIGSEGV (exit 139 from a shell, no message). ``inspect_urdf`` refuses a tree
deeper than half of what the thread's stack holds before Pinocchio sees it; the tests check the
refusal, that the limit itself builds (in a subprocess, on the main thread and on a 1 MiB
thread), and the real crash case end to end.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from ftnn.cli.main import main
from ftnn.cli.parsing import MAX_ERROR_LINE, one_line
from ftnn.errors import ResultFileError, RobotNotFoundError, UrdfError
from ftnn.robot import checks
from ftnn.robot.checks import STACK_PER_LEVEL, depth_limit, inspect_urdf
from ftnn.validation import path_kind

ROOT = Path(__file__).resolve().parents[1]
INERTIAL = ('<inertial><mass value="0.1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" '
            'iyz="0" izz="1e-3"/></inertial>')


def chain(moving: int, fixed: int = 0, children: int = 0) -> str:
    """``fixed`` fixed joints, then ``moving`` revolute ones (depth: their sum), then
    ``children`` fixed leaves on the last link (width without depth).
    """
    lines = ['<?xml version="1.0"?>', '<robot name="chain">', '<link name="l0"/>']
    for k in range(1, fixed + moving + 1):
        kind = "fixed" if k <= fixed else "revolute"
        motion = ('<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="2"/>'
                  if kind == "revolute" else "")
        lines += [f'<joint name="j{k}" type="{kind}"><parent link="l{k - 1}"/>'
                  f'<child link="l{k}"/><origin xyz="0 0 0.1"/>{motion}</joint>',
                  f'<link name="l{k}">{INERTIAL}</link>']
    last = fixed + moving
    for c in range(children):
        lines += [f'<joint name="leaf{c}" type="fixed"><parent link="l{last}"/>'
                  f'<child link="leaf{c}"/></joint>', f'<link name="leaf{c}">{INERTIAL}</link>']
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def python(code: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=timeout, env=env)


# ------------------------------------------------------------------------------ depth

def test_the_limit_is_half_of_what_the_stack_holds_and_at_most_the_cap():
    limit = depth_limit()
    assert limit == min(checks.MAX_DEPTH, checks._stack_bytes() // (2 * STACK_PER_LEVEL))
    assert 1000 <= limit <= checks.MAX_DEPTH  # Linux's default 8 MiB: 1,823
    seen = []
    threading.stack_size(2**20)
    try:
        worker = threading.Thread(target=lambda: seen.append(depth_limit()))
        worker.start()
        worker.join()
    finally:
        threading.stack_size(0)
    assert seen == [2**20 // (2 * STACK_PER_LEVEL)] == [227]


@pytest.mark.parametrize("kind", ["moving", "fixed"])
def test_a_tree_one_deeper_than_the_limit_is_refused_before_pinocchio(tmp_path, monkeypatch,
                                                                      kind):
    import pinocchio as pin

    from ftnn.robot import load_robot

    def never(*_):
        raise AssertionError("Pinocchio was given the file")

    monkeypatch.setattr(pin, "buildModelFromUrdf", never)
    limit = depth_limit()
    path = tmp_path / "deep.urdf"
    path.write_text(chain(limit + 1) if kind == "moving" else chain(1, limit))
    with pytest.raises(UrdfError) as info:
        load_robot(path)
    said = str(info.value)
    assert (f"the kinematic tree is {limit + 1:,} joints deep (root 'l0' to link "
            f"'l{limit + 1}'), more than the {limit:,} allowed") in said
    assert "crashes the process at about" in said
    assert said.startswith(f"{path}: ") and "\n" not in said


def test_a_wide_tree_is_not_deep(tmp_path):
    path = tmp_path / "wide.urdf"
    path.write_text(chain(2, 0, children=3 * depth_limit()))
    assert len(inspect_urdf(path).moving_joints) == 2


def test_fuzz_random_trees_are_refused_exactly_when_too_deep(tmp_path):
    """Seeded random trees (each link hung on a random earlier one, some long runs of chain),
    fixed and moving joints mixed: refused, naming their depth, exactly when the depth counted
    here is over the limit; never anything else.
    """
    rng = random.Random(int(os.environ.get("FTNN_FUZZ_SEED", "29")))
    limit = depth_limit()
    verdicts = set()
    for case in range(8):
        n = rng.randint(limit // 2, 2 * limit)
        chained = rng.choice([0.0, 0.5, 0.99, 0.999, 1.0])  # the chance a link hangs on the last
        parent, depth = [0], [0]
        lines = ['<robot name="tree">', '<link name="l0"/>']
        for k in range(1, n + 1):
            up = k - 1 if rng.random() < chained else rng.randrange(k)
            parent.append(up)
            depth.append(depth[up] + 1)
            moving = rng.random() < 0.3
            motion = ('type="revolute"><axis xyz="0 1 0"/><limit lower="-1" upper="1" '
                      'effort="10" velocity="2"/>' if moving else 'type="fixed">')
            lines += [f'<joint name="j{k}" {motion}<parent link="l{up}"/><child link="l{k}"/>'
                      '</joint>', f'<link name="l{k}">{INERTIAL}</link>']
        lines += ['<joint name="last" type="revolute"><parent link="l0"/><child link="end"/>'
                  '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="2"/>'
                  f'</joint><link name="end">{INERTIAL}</link>', "</robot>"]
        path = tmp_path / f"tree{case}.urdf"
        path.write_text("\n".join(lines))
        deepest = max(depth)
        try:
            inspect_urdf(path)
            verdicts.add("loaded")
            assert deepest <= limit, (case, deepest)
        except UrdfError as exc:
            verdicts.add("refused")
            assert deepest > limit, (case, deepest, str(exc))
            assert f"the kinematic tree is {deepest:,} joints deep" in str(exc)
    assert verdicts == {"loaded", "refused"}  # the seed draws both


def test_the_limit_itself_builds_on_the_main_thread_and_on_a_small_stack(tmp_path):
    """The margin: a chain at the limit is built by Pinocchio without crashing, in a fresh
    process, on the main thread and on a thread with a 1 MiB stack (limit 227; the builder
    crashed there at 468 when measured).
    """
    main_path, small_path = tmp_path / "main.urdf", tmp_path / "small.urdf"
    main_path.write_text(chain(depth_limit()))
    small_path.write_text(chain(227))
    code = f"""
import threading, pinocchio as pin
from ftnn.robot.checks import depth_limit, inspect_urdf
print(pin.buildModelFromUrdf({str(main_path)!r}).nv)
threading.stack_size(2**20)
out = []
def build():
    inspect_urdf({str(small_path)!r})
    out.append(depth_limit())
    out.append(pin.buildModelFromUrdf({str(small_path)!r}).nv)
t = threading.Thread(target=build); t.start(); t.join(); print(out)
"""
    done = python(code)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == [str(depth_limit()), "[227,", "227]"]


@pytest.mark.parametrize(("moving", "fixed"), [(4000, 0), (1, 5000)])
def test_the_chains_that_crashed_the_process_are_one_line(tmp_path, moving, fixed):
    """The issue's crash cases, end to end in a subprocess: exit 139 before, now exit 2."""
    path = tmp_path / "crash.urdf"
    path.write_text(chain(moving, fixed))
    done = python(f"import sys; from ftnn.cli.main import main; "
                  f"sys.exit(main(['inspect', {str(path)!r}]))")
    assert done.returncode == 2, (done.returncode, done.stderr[-500:])
    assert done.stderr.count("\n") == 1
    assert f"the kinematic tree is {moving + fixed:,} joints deep" in done.stderr


def test_a_saved_runs_urdf_text_goes_through_the_same_check(tmp_path, capsys):
    """replay loads the URDF text a run saved (its robot file gone) through inspect_urdf: a
    deep text is refused in one line, not built.
    """
    robot = tmp_path / "arm.urdf"
    robot.write_text(chain(2))
    saved = tmp_path / "run.npz"
    assert main(["run", "--robot", str(robot), "--controller", "pd-gravity", "--duration", "0.02",
                 "--save", str(saved)]) == 0
    data = dict(np.load(saved, allow_pickle=False))
    origin = json.loads(str(data["meta_provenance"]))
    deep = depth_limit() + 5
    text = chain(2, deep - 2).replace('name="j', 'name="x').replace(
        f'name="x{deep - 1}"', 'name="j1"').replace(f'name="x{deep}"', 'name="j2"')
    origin["urdf_text"] = text
    data["meta_provenance"] = np.array(json.dumps(origin))
    np.savez(saved, **data)
    robot.unlink()
    capsys.readouterr()
    assert main(["replay", str(saved), "--html", str(tmp_path / "r.html")]) == 2
    err = [line for line in capsys.readouterr().err.splitlines()
           if not line.startswith("ftnn: warning:")]
    assert len(err) == 1 and f"the kinematic tree is {deep:,} joints deep" in err[0]


def test_a_urdf_larger_than_the_cap_is_refused_unread(tmp_path, monkeypatch):
    path = tmp_path / "big.urdf"
    path.write_text(chain(3))
    monkeypatch.setattr(checks, "MAX_URDF_BYTES", 2**20 // 4)
    path.write_text(chain(3) + "<!--" + "x" * 2**20 + "-->\n")
    with pytest.raises(UrdfError, match=r"the file is 1 MiB, more than the 0 MiB a URDF may be"):
        inspect_urdf(path)


# --------------------------------------------------------------------------- messages

def test_a_mimic_cycle_is_named_as_one(tmp_path):
    text = chain(3).replace('velocity="2"/></joint>\n<link name="l1">',
                            'velocity="2"/><mimic joint="j3"/></joint>\n<link name="l1">')
    text = text.replace('velocity="2"/></joint>\n<link name="l3">',
                        'velocity="2"/><mimic joint="j1"/></joint>\n<link name="l3">')
    path = tmp_path / "cycle.urdf"
    path.write_text(text)
    with pytest.raises(UrdfError) as info:
        inspect_urdf(path)
    assert str(info.value) == (f"{path}: joints 'j1', 'j3' mimic each other in a cycle "
                               "(j1 → j3 → j1): nothing drives them; make one of them a driver "
                               "(no <mimic>)")


def test_a_mimic_chain_without_a_cycle_is_not_one(tmp_path):
    text = chain(3).replace('velocity="2"/></joint>\n<link name="l1">',
                            'velocity="2"/><mimic joint="j2"/></joint>\n<link name="l1">')
    text = text.replace('velocity="2"/></joint>\n<link name="l2">',
                        'velocity="2"/><mimic joint="j3"/></joint>\n<link name="l2">')
    path = tmp_path / "follow.urdf"
    path.write_text(text)
    assert [j.name for j in inspect_urdf(path).mimic_joints] == ["j1", "j2"]


@pytest.fixture
def odd_paths(tmp_path):
    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.npz"
    folder.mkdir()
    return {"fifo": fifo, "folder": folder, "device": Path("/dev/zero")}


def test_what_a_path_is_is_said(odd_paths, tmp_path):
    assert path_kind(odd_paths["fifo"]) == "a FIFO (named pipe)"
    assert path_kind(odd_paths["folder"]) == "a directory"
    assert path_kind(odd_paths["device"]) == "a character device"
    assert path_kind(tmp_path / "none") == "missing"
    assert path_kind(tmp_path / ("n" * 300)) == "unreadable (File name too long)"


@pytest.mark.parametrize("kind", ["fifo", "folder", "device"])
def test_a_saved_run_that_is_not_a_file_says_what_it_is(odd_paths, kind):
    from ftnn.simulation import SimulationResult

    path = odd_paths[kind]
    with pytest.raises(ResultFileError) as info:
        SimulationResult.load(path)  # a FIFO would block if it were opened
    assert str(info.value) == f"{path}: is {path_kind(path)}, not a saved run (.npz)"


def test_a_urdf_that_is_a_device_is_not_called_a_directory():
    from ftnn.robot import load_robot

    with pytest.raises(RobotNotFoundError, match=r"^/dev/zero: is a character device, not a "
                                                 r"URDF file$"):
        load_robot("/dev/zero")


def test_a_billion_laughs_in_a_saved_urdf_is_refused_unexpanded(tmp_path, capsys):
    saved = tmp_path / "run.npz"
    assert main(["run", "--robot", "two_link_planar", "--controller", "pd-gravity",
                 "--duration", "0.02", "--save", str(saved)]) == 0
    data = dict(np.load(saved, allow_pickle=False))
    origin = json.loads(str(data["meta_provenance"]))
    dtd = ('<!DOCTYPE robot [<!ENTITY a0 "ha">' + "".join(
        f'<!ENTITY a{i} "{f"&a{i - 1};" * 10}">' for i in range(1, 7)) + "]>")
    origin["urdf_text"] = dtd + origin["urdf_text"].split("?>", 1)[-1].replace(
        'name="joint1"', 'name="&a6;"')
    data["meta_provenance"] = np.array(json.dumps(origin))
    np.savez(saved, **data)
    capsys.readouterr()
    for argv in (["replay", str(saved), "--html", str(tmp_path / "r.html")],
                 ["compare", str(saved), str(saved)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err == (f"ftnn: error: {saved}: provenance 'urdf_text' has a <!DOCTYPE> (DTD): a "
                       "URDF ftnn saved never has one, and its entities are not expanded\n")


def test_an_error_line_is_capped_and_flat():
    rng = random.Random(29)
    text = "".join(rng.choice("ab \n") for _ in range(10 * MAX_ERROR_LINE))
    line = one_line(text)
    assert "\n" not in line and len(line) < MAX_ERROR_LINE + 60
    assert line.endswith("characters)") and line.startswith(" ".join(text.split())[:100])
    assert one_line("short") == "short"
