"""The viewer as a person uses it: replay on loopback only, the HTML export in a real browser
(framing, ghost colour, an instant), file size by display rate, ``ftnn replay`` and the files of
``--out``.
"""

import base64
import contextlib
import json
import os
import re
import shutil
import subprocess
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from ftnn import viz
from ftnn.cli import main
from ftnn.errors import MissingMeshWarning, ParameterError, ResultFileError
from ftnn.scenario import Scenario, build, simulate_setup
from ftnn.simulation import SimulationResult
from ftnn.viz import camera
from ftnn.viz import server as viz_server
from ftnn.viz.playback import load_run

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

umsgpack = pytest.importorskip("umsgpack")  # shipped with meshcat

ROOT = Path(__file__).resolve().parents[1]
#: Where the browser test's screenshots go: docs/img (README shows them) when this variable is
#: set, else the test's temporary folder (a test run leaves the tree as it was).
UPDATE_IMAGES = "FTNN_UPDATE_DOCS_IMAGES"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


# --------------------------------------------------------------------------- sockets, from /proc


def _listeners() -> dict[int, tuple[str, int]]:
    """Socket inode → (local address, port) of every TCP listener on the machine (/proc/net)."""
    found = {}
    for name, width in (("tcp", 8), ("tcp6", 32)):
        path = Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] != "0A":  # TCP_LISTEN
                continue
            hex_addr, hex_port = fields[1].split(":")
            raw = bytes.fromhex(hex_addr)
            if width == 8:
                addr = ".".join(str(b) for b in raw[::-1])
            else:  # four little-endian 32-bit words
                words = [raw[i:i + 4][::-1] for i in range(0, 16, 4)]
                addr = ":".join(b"".join(words).hex()[i:i + 4] for i in range(0, 32, 4))
            found[int(fields[9])] = (addr, int(hex_port, 16))
    return found


def _sockets_of(pid: int) -> set[int]:
    """Socket inodes held by process ``pid``."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(int(target[8:-1]))
    return inodes


LOOPBACK = {"127.0.0.1", "0000:0000:0000:0000:0000:0000:0000:0001"}


@pytest.fixture(scope="module")
def two_link_run():
    setup = build(Scenario(robot="two_link_planar", duration=0.4, controller="pd-gravity",
                           initial_offset=0.3, blend=0.0))
    return simulate_setup(setup), setup.robot


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc/net")
def test_replay_and_export_listen_on_loopback_only_and_leave_nothing(tmp_path, two_link_run,
                                                                      monkeypatch):
    result, robot = two_link_run
    seen = []  # (pid, [(addr, port)]) of each server, read from the OS while it runs
    served, pages = [], []  # what the live server's page address serves; its page file
    original = viz_server.start

    def spying_start(page=None):
        server = original(page)
        table = _listeners()
        seen.append((server.process.pid,
                     [table[i] for i in _sockets_of(server.process.pid) if i in table]))
        if page is not None:  # the live page: the caption, and meshcat's viewer script
            served.append(urllib.request.urlopen(server.web_url, timeout=30).read().decode())
            script = server.web_url.rstrip("/") + "/main.min.js"
            served.append(urllib.request.urlopen(script, timeout=30).status)
            pages.append(server.page)
        return server

    monkeypatch.setattr(viz_server, "start", spying_start)
    url = viz.replay(result, robot, speed=100.0, hold=0, show_reference=True)
    export = viz.export_html(result, robot, tmp_path / "run.html", show_reference=True)
    assert url.startswith("http://127.0.0.1:") and export.path.is_file()
    assert len(seen) == 2
    page, status = served
    assert "ftnn-caption" in page and f"robot {result.robot}" in page and "viewer.connect()" in page
    assert status == 200 and not pages[0].exists()  # the page file is removed with the server
    for pid, listening in seen:
        ports = {port for _, port in listening}
        assert len(ports) >= 2, listening  # meshcat's ZeroMQ port and its web port
        assert {addr for addr, _ in listening} <= LOOPBACK, listening
        assert not Path(f"/proc/{pid}").exists()  # the server is gone (killed and reaped)
        left = [(a, p) for a, p in _listeners().values() if p in ports]
        assert left == []  # and so are its ports


def test_ghost_is_one_colour_and_camera_faces_the_plane(tmp_path, panda, two_link_run):
    result, robot = two_link_run
    # The Panda's DAE meshes: the robot keeps them, the ghost is their triangles in one colour.
    res = simulate_setup(build(Scenario(robot="panda", duration=0.02, control_dt=0.01,
                                        controller="pd-gravity")))
    html = viz.export_html(res, panda, tmp_path / "p.html", show_reference=True,
                           fps=10).path.read_text()
    cmds = [umsgpack.unpackb(base64.b64decode(m)) for m in
            re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)]
    objects = {c["path"]: c["object"] for c in cmds if c["type"] == "set_object"}
    ghost = {p: o for p, o in objects.items() if p.startswith("/meshcat/reference/visuals/")}
    robot_meshes = [o for p, o in objects.items() if p.startswith("/meshcat/robot/visuals/")]
    assert len(ghost) == len(robot_meshes) == 11
    assert all(o["object"]["type"] == "_meshfile_object" for o in robot_meshes)
    r, g, b, a = viz.REFERENCE_COLOR
    colour = int(255 * r) * 65536 + int(255 * g) * 256 + int(255 * b)
    for obj in ghost.values():
        assert obj["geometries"][0]["type"] == "BufferGeometry"  # no file, so no own material
        (material,) = obj["materials"]
        assert (material["color"], material["opacity"], material["transparent"]) == (colour, a,
                                                                                        True)
    # Planar arm: every joint turns about world z, so the camera looks along z.
    q = result.q[0]
    assert camera.plane_normal(robot, q) == pytest.approx([0, 0, 1])
    assert camera.plane_normal(panda, panda.configuration(panda.home())) is None
    view = camera.frame_view(robot, result.q)
    assert view.planar and view.direction[2] == pytest.approx(np.cos(camera.TILT))
    # Reach of the bundled arm: link offsets 0.2 m + 0.15 m (+ the tool frame, 0.005 m).
    assert camera.reach(robot) == pytest.approx(0.355, abs=1e-9)
    assert 0.3 * view.reach <= view.radius / 1.15 <= view.reach


def test_fps_is_a_display_rate(tmp_path, two_link_run):
    result, robot = two_link_run
    with pytest.raises(ParameterError, match="fps must be at most 60"):
        viz.export_html(result, robot, tmp_path / "x.html", fps=1000)
    argv = ["run", "--robot", "two_link_planar", "--duration", "0.1", "--save",
            str(tmp_path / "r.npz"), "--html", str(tmp_path / "x.html"), "--fps", "100"]
    assert main(argv) == 2  # refused before the run: nothing written
    assert not list(tmp_path.iterdir())


@pytest.fixture(scope="module")
def panda_exports(tmp_path_factory, panda):
    """HTML exports of a 1 s and a 10 s Panda run (10 ms control period: cheap to simulate),
    starting 0.4 rad per joint off the reference (robot and ghost apart at first).
    """
    out = tmp_path_factory.mktemp("panda")
    files = {}
    for duration in (1.0, 10.0):
        res = simulate_setup(build(Scenario(robot="panda", duration=duration, control_dt=0.01,
                                            controller="pd-gravity", initial_offset=0.4,
                                            blend=0.0)))
        files[duration] = (res, viz.export_html(res, panda, out / f"panda_{duration:g}s.html",
                                                show_reference=True))
    return files


def test_export_size_grows_by_frames_not_samples(panda_exports):
    (_, short), (_, long) = panda_exports[1.0], panda_exports[10.0]
    assert (short.frames, long.frames) == (31, 301)  # 30 frames/s, both ends
    ratio = os.path.getsize(long.path) / os.path.getsize(short.path)
    assert ratio <= 1.5, ratio


# --------------------------------------------------------------------------- real browser


def _screenshot(html: Path, fragment: str, png: Path, tmp_path: Path) -> np.ndarray:
    """Headless Chromium's screenshot of ``html#fragment`` (software WebGL) as an RGB array."""
    import matplotlib.image

    profile = tmp_path / f"profile_{png.stem}"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--enable-unsafe-swiftshader",
           "--use-angle=swiftshader", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run",
           f"--user-data-dir={profile}", "--virtual-time-budget=10000", "--window-size=960,640",
           "--hide-scrollbars", f"--screenshot={png}", f"{html.as_uri()}#{fragment}"]
    subprocess.run(cmd, check=True, capture_output=True, timeout=240)
    shutil.rmtree(profile, ignore_errors=True)
    return (matplotlib.image.imread(png)[..., :3] * 255).astype(int)


def _ghost_pixels(img: np.ndarray) -> np.ndarray:
    """Pixels of the ghost's green over meshcat's blue background (green well above red, blue)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (g > r + 40) & (g > b + 20)


def _instant(result: SimulationResult) -> float:
    """The first instant, where the initial offset puts robot and reference apart (checked)."""
    assert np.all(np.abs(result.error[0]) >= 0.3 - 1e-9)  # rad, every joint
    return float(result.t[0])


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_exports_in_a_real_browser(tmp_path, two_link_run, panda_exports):
    result, robot = two_link_run
    two_link = viz.export_html(result, robot, tmp_path / "two_link.html", show_reference=True)
    cases = {"two_link": (two_link.path, _instant(result)),
             "panda": (panda_exports[1.0][1].path, _instant(panda_exports[1.0][0]))}
    img = ROOT / "docs" / "img" if os.environ.get(UPDATE_IMAGES) else tmp_path
    img.mkdir(parents=True, exist_ok=True)
    for name, (html, t) in cases.items():
        full = _screenshot(html, f"t={t:.3f}&controls=0", img / f"viewer_{name}.png", tmp_path)
        alone = _screenshot(html, f"t={t:.3f}&controls=0&only=reference",
                            tmp_path / f"{name}_reference.png", tmp_path)
        robot_px = np.abs(full - alone).sum(axis=2) > 30  # where the robot hides something
        share = robot_px.mean()
        assert 0.01 < share < 0.6, (name, share)  # present, and framed: neither a speck nor all
        assert _ghost_pixels(alone).mean() > 0.005, name  # the reference, in its colour
        assert _ghost_pixels(full).mean() > 0.001, name  # and visible beside the robot
        assert (_ghost_pixels(full) & ~robot_px).sum() > 0, name


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_an_instant_shows_the_robot_where_it_is_then(tmp_path, panda_exports):
    result, export = panda_exports[1.0]  # 0.4 rad per joint off at first, then converging
    t0, t1 = float(result.t[0]), float(result.t[-1])
    assert np.abs(result.q[-1] - result.q[0]).max() > 0.2  # the arm moves a lot in between
    first = _screenshot(export.path, f"t={t0:.3f}&controls=0", tmp_path / "first.png", tmp_path)
    last = _screenshot(export.path, f"t={t1:.3f}&controls=0", tmp_path / "last.png", tmp_path)
    moved = np.abs(first - last).sum(axis=2) > 30
    assert moved.mean() > 0.005, moved.mean()  # not only the caption's clock (~1e-4 of it)


def _tree_pixels(img: np.ndarray) -> np.ndarray:
    """Pixels of the kinematic tree's orange (viz.meshes.TREE_COLOR, lit) over meshcat's blue."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > b + 60) & (r > g + 20)


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_a_mesh_less_robot_is_drawn_in_a_real_browser(tmp_path):
    setup = build(Scenario(robot=str(BARE), duration=0.2, controller="pd-gravity",
                           initial_offset=0.4, blend=0.0))
    result = simulate_setup(setup)
    html = viz.export_html(result, setup.robot, tmp_path / "bare.html").path
    img = ROOT / "docs" / "img" if os.environ.get(UPDATE_IMAGES) else tmp_path
    img.mkdir(parents=True, exist_ok=True)
    shot = _screenshot(html, "t=0&controls=0", img / "viewer_kinematic_tree.png", tmp_path)
    share = _tree_pixels(shot).mean()
    assert 0.01 < share < 0.5, share  # the links are there, framed: neither a speck nor all
    # the same scene without the robot (hidden by the page's own switch) has no such pixel
    hidden = _screenshot(html, "t=0&controls=0&only=reference", tmp_path / "hidden.png", tmp_path)
    assert _tree_pixels(hidden).mean() < 0.001


#: The caption's box at the top left of a 960×640 screenshot: rows and columns it covers (at most).
CAPTION_ROWS, CAPTION_COLUMNS = 110, 620


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
@pytest.mark.parametrize("name", ["viewer_cartpole", "viewer_gantry", "viewer_meshy"])
def test_robots_whose_joint_frames_coincide_are_drawn_in_a_real_browser(tmp_path, name):
    # Every joint origin of the cart-pole and the gantry is at the root (no capsule has a length);
    # meshy's meshes are missing and its last link reaches above its last joint frame.
    setup = build(Scenario(robot=str(ROOT / "tests" / "fixtures" / f"{name}.urdf"), duration=0.2,
                           controller="pd-gravity"))
    result = simulate_setup(setup)
    with pytest.warns(MissingMeshWarning) if name == "viewer_meshy" else contextlib.nullcontext():
        html = viz.export_html(result, setup.robot, tmp_path / f"{name}.html").path
    full = _screenshot(html, "t=0&controls=0", tmp_path / f"{name}.png", tmp_path)
    alone = _screenshot(html, "t=0&controls=0&only=reference", tmp_path / f"{name}_hidden.png",
                        tmp_path)
    robot_px = np.abs(full - alone).sum(axis=2) > 30  # where the robot hides something
    assert 0.01 < robot_px.mean() < 0.5, robot_px.mean()  # there, framed: not a speck nor all
    rows, cols = np.nonzero(robot_px)
    assert rows.min() > 2 and rows.max() < robot_px.shape[0] - 3  # top and bottom in the picture
    under_caption = robot_px[:CAPTION_ROWS, :CAPTION_COLUMNS].sum()
    assert under_caption == 0, under_caption  # nothing of the robot behind the caption


# --------------------------------------------------------------------------- commands


BARE = ROOT / "tests" / "fixtures" / "saved_bare_arm.urdf"
MISSING = ROOT / "tests" / "fixtures" / "saved_missing_mesh.urdf"


def _set_objects(html: Path) -> set[str]:
    """The meshcat nodes an HTML export creates (its base64 msgpack commands decoded)."""
    found = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html.read_text())
    cmds = [umsgpack.unpackb(base64.b64decode(m)) for m in found]
    return {c["path"] for c in cmds if c["type"] == "set_object"}


def _saved_run(tmp_path: Path, urdf: Path) -> tuple[Path, Path]:
    """A run of a copy of ``urdf`` saved with ``ftnn run --save``: (the run, the copy)."""
    copy, npz = tmp_path / "arm" / "my_arm.urdf", tmp_path / "run.npz"
    copy.parent.mkdir()
    shutil.copy(urdf, copy)
    assert main(["run", "--robot", str(copy), "--duration", "0.1", "--controller", "pd-gravity",
                 "--save", str(npz)]) == 0
    return npz, copy


def test_a_saved_run_replays_after_its_urdf_is_deleted(tmp_path, capsys):
    npz, copy = _saved_run(tmp_path, BARE)
    capsys.readouterr()
    copy.unlink()
    html = tmp_path / "replay.html"
    assert main(["replay", str(npz), "--html", str(html)]) == 0
    err = capsys.readouterr().err
    assert f"ftnn: warning: {npz}: URDF file not found: {copy}; the URDF saved in the run" in err
    assert "drawn from the kinematic tree: 4 of 4 links had no mesh" in err
    nodes = _set_objects(html)
    for node in ("base_link_0", "link1_tree_0", "link2_tree_2", "link3_tree_4"):
        assert f"/meshcat/robot/visuals/{node}" in nodes  # the robot is in the scene
    assert "robot my_arm · controller pd-gravity" in html.read_text()  # named as before
    assert main(["replay", str(npz), "--hold", "0", "--speed", "50"]) == 0  # live: said too
    live = [e for e in capsys.readouterr().err.splitlines() if "meshcat viewer: http" in e]
    assert len(live) == 1 and "drawn from the kinematic tree: 4 of 4 links had no mesh" in live[0]
    # A file changed since the run: the run's own text is drawn (the changed file has other
    # joints, which the run could not be replayed on).
    copy.write_text(BARE.read_text().replace('"joint3"', '"elbow"'))
    assert main(["replay", str(npz), "--html", str(html)]) == 0
    assert f"{copy} has changed since the run" in capsys.readouterr().err
    # A run saved before the text was (the key removed): its robot_source, as before.
    old = tmp_path / "old.npz"
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    origin = json.loads(str(arrays["meta_provenance"]))
    del origin["urdf_text"]
    np.savez(old, **{**arrays, "meta_provenance": np.array(json.dumps(origin))})
    assert main(["replay", str(old), "--html", str(html)]) == 2
    assert "'elbow'" in capsys.readouterr().err  # loads the file as it is now: other joints
    copy.write_text(BARE.read_text())
    assert main(["replay", str(old), "--html", str(html)]) == 0
    assert "warning" not in capsys.readouterr().err


def test_relative_meshes_of_a_deleted_urdf_are_found_beside_it(tmp_path):
    from ftnn.errors import SavedUrdfWarning

    arm = tmp_path / "arm"
    (arm / "meshes").mkdir(parents=True)
    (arm / "meshes" / "tri.stl").write_text(
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\n"
        "vertex 0 0.1 0\nendloop\nendfacet\nendsolid t\n")
    urdf = arm / "mesh_arm.urdf"
    urdf.write_text(MISSING.read_text().replace(
        "package://saved_nowhere_description/meshes/link2.stl", "meshes/tri.stl"))
    setup = build(Scenario(robot=str(urdf), duration=0.05, controller="pd-gravity"))
    npz = simulate_setup(setup).save(tmp_path / "run.npz")
    urdf.unlink()
    with pytest.warns(SavedUrdfWarning, match="URDF file not found"):
        _, robot = load_run(npz)
    assert robot.urdf_path != urdf and robot.name == "mesh_arm"
    drawn = viz.scene_geometry(robot)  # no MissingMeshWarning (they are errors here)
    assert drawn.skipped == () and drawn.note() == ""
    (mesh,) = [o for o in drawn.model.geometryObjects if o.meshPath.endswith(".stl")]
    assert Path(mesh.meshPath) == (arm / "meshes" / "tri.stl").resolve()


def test_replay_robot_overrides_the_saved_urdf(tmp_path, capsys):
    npz, copy = _saved_run(tmp_path, BARE)
    longer = tmp_path / "longer.urdf"  # the same joints, another second link
    longer.write_text(BARE.read_text().replace('<origin xyz="0.3 0 0"', '<origin xyz="0.5 0 0"'))
    copy.unlink()
    capsys.readouterr()
    html = tmp_path / "replay.html"
    assert main(["replay", str(npz), "--robot", str(longer), "--html", str(html)]) == 0
    assert "warning" not in capsys.readouterr().err  # the saved text is not needed
    result, robot = load_run(npz, robot=longer)
    assert robot.urdf_path == longer.resolve()
    assert robot.full_model.jointPlacements[3].translation[0] == pytest.approx(0.5)
    assert main(["replay", str(npz), "--robot", "two_link_planar", "--html", str(html)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert (f"{npz}: robot 'two_link_planar' (--robot) loads the joints ['joint1', 'joint2'], "
            "the run has ['joint1', 'joint2', 'joint3']") in err
    assert main(["replay", str(npz), "--robot", str(tmp_path / "nope.urdf")]) == 2
    assert "URDF file not found" in capsys.readouterr().err


def test_one_warning_per_missing_mesh_naming_the_package_search(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    html = tmp_path / "run.html"
    argv = ["run", "--robot", str(MISSING), "--duration", "0.1", "--controller", "pd-gravity",
            "--html", str(html)]
    assert main(argv) == 0
    err = capsys.readouterr().err.splitlines()
    mesh = "package://saved_nowhere_description/meshes/link2.stl"
    (line,) = [e for e in err if mesh in e]  # once, from one place
    assert line.startswith(f"ftnn: warning: saved_missing_mesh.urdf: 1 mesh not found, drawn "
                           f"otherwise: link 'link2': '{mesh}' (package:// paths are looked up "
                           "in each --package-dir DIR")
    assert "ROS_PACKAGE_PATH" in line and "example-robot-data" in line
    assert any("drawn from the kinematic tree: 1 of 3 links had no mesh" in e for e in err)
    # a folder given by --package-dir, or by ROS_PACKAGE_PATH, finds it: no warning, no tree
    stl = tmp_path / "pkgs" / "saved_nowhere_description" / "meshes" / "link2.stl"
    stl.parent.mkdir(parents=True)
    stl.write_text("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\n"
                   "vertex 0 0.1 0\nendloop\nendfacet\nendsolid t\n")
    for extra, env in ((["--package-dir", str(tmp_path / "pkgs")], None),
                       ([], str(tmp_path / "pkgs"))):
        if env:
            monkeypatch.setenv("ROS_PACKAGE_PATH", env)
        assert main(argv + extra) == 0
        err = capsys.readouterr().err
        assert mesh not in err and "kinematic tree" not in err
        assert "/meshcat/robot/visuals/link2_0" in _set_objects(html)




def test_replay_command_and_out_folder(tmp_path, capsys):
    npz, out = tmp_path / "run.npz", tmp_path / "files"
    argv = ["run", "--robot", "two_link_planar", "--duration", "0.2", "--controller", "nnftc",
            "--save", str(npz), "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    saved = SimulationResult.load(npz)
    assert saved.provenance["robot_source"] == "two_link_planar"
    assert saved.provenance["controller"] == "nnftc"
    assert {p.name for p in out.iterdir()} == {"table.md", "table.csv", "error.png",
                                                "torque.png", "network_nnftc.png"}
    table = (out / "table.csv").read_text().splitlines()
    assert table[0].startswith("controller,joint,settle [s],IAE [rad·s],ITAE [rad·s²]")
    assert [row.split(",")[:2] for row in table[1:]] == [["nnftc", "joint1"], ["nnftc", "joint2"]]
    iae = float(table[1].split(",")[3])
    e = np.abs(saved.error[:, 0])  # eq. (48) by the trapezoidal rule, by hand
    assert iae == pytest.approx(np.sum(0.5 * (e[1:] + e[:-1]) * np.diff(saved.t)), rel=1e-9)
    html = tmp_path / "replay.html"
    assert main(["replay", str(npz), "--html", str(html), "--fps", "20"]) == 0
    err = capsys.readouterr().err
    assert f"wrote {html} (5 frames at 20 fps" in err
    assert "robot two_link_planar · controller nnftc · scenario perturb 0" in html.read_text()
    assert main(["replay", str(npz), "--hold", "0", "--speed", "50"]) == 0
    assert "meshcat viewer: http://127.0.0.1:" in capsys.readouterr().err
    # A result without provenance (saved from Python before this field) is refused clearly.
    bare = tmp_path / "bare.npz"
    with np.load(npz) as data:
        np.savez(bare, **{k: data[k] for k in data.files if k != "meta_provenance"})
    assert SimulationResult.load(bare).provenance == {}
    assert main(["replay", str(bare)]) == 2
    assert "saved without its robot's source" in capsys.readouterr().err
    with pytest.raises(ResultFileError):
        load_run(bare)


def test_compare_out_folder(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "--robot", "two_link_planar", "--duration", "0.1", "--controllers",
            "computed-torque,pd-gravity", "--out", str(out)]
    assert main(argv) == 0
    assert {p.name for p in out.iterdir()} == {"summary.md", "table.md", "table.csv",
                                                "error.png", "torque.png"}
    md = (out / "table.md").read_text()
    assert "| controller | joint | IAE [rad·s] |" in md and "| pd-gravity | joint2 |" in md
    lines = md.splitlines()
    assert len(lines) == 2 + 2 * 2  # header, rule, 2 controllers × 2 joints
    assert {line.count("|") for line in lines} == {9 + 1}  # 9 cells on every row
    assert (out / "summary.md").read_text().strip() in capsys.readouterr().out


def test_torque_figure_keeps_the_peaks_the_limits_and_a_clear_legend(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from ftnn.analysis.plotting import plot_joint_signals

    figures = []
    monkeypatch.setattr(plt, "close", figures.append)  # keep the figure to look at it
    runs = {name: simulate_setup(build(Scenario(robot="two_link_planar", duration=0.3,
                                                controller=name, initial_offset=0.3, blend=0.0)))
            for name in ("fidc", "pd-gravity")}
    peak = max(np.abs(r.tau_applied[r.t <= 0.05]).max() for r in runs.values())
    late = max(np.abs(r.tau_applied[r.t >= 0.05, 0]).max() for r in runs.values())
    assert peak > 3 * late  # the initial peak would be cut off by an axis fitted after 0.05 s
    limits = np.array([1.5 * late, 1e6])  # joint 1: near the data (drawn); joint 2: far (noted)
    plot_joint_signals(runs, "tau_applied", "τ [N·m]", "torque", tmp_path / "t.png",
                       ylim_after=0.05, limits=limits, transient=0.05)
    (fig,) = figures
    axes = np.array(fig.axes).reshape(2, 2)
    for i in range(2):
        lo, hi = axes[i, 0].get_ylim()  # the transient column shows the whole early range
        early = [r.tau_applied[r.t <= 0.05, i] for r in runs.values()]
        assert lo <= min(e.min() for e in early) and hi >= max(e.max() for e in early)
    dashed = [line.get_ydata()[0] for line in axes[0, 1].get_lines() if line.get_linestyle() == "--"]
    assert sorted(dashed) == pytest.approx([-limits[0], limits[0]])
    assert [t.get_text() for t in axes[1, 1].texts] == ["effort limit ±1e+06 N·m (off the axis)"]
    fig.canvas.draw()
    legend = fig.legends[0].get_window_extent()
    assert all(legend.y0 >= ax.get_window_extent().y1 for ax in fig.axes)  # above every panel
