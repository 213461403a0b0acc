"""Hostile names and mesh paths (issue 29): every shareable output escapes what came from a
file, and the viewer reads a mesh only where its policy allows (docs/viewer.md).

The escaping functions are checked against what reads their output: a CommonMark renderer with
raw HTML on, Python's HTML parser, the CSV reader and matplotlib; then a URDF and a saved run
with markup in every name they can carry go through every file of ``run --html/--out``,
``compare --out`` and ``replay --html``. The mesh paths are fuzzed against the policy's
invariant. Every random case comes from a seed written here.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from ftnn import viz
from ftnn.cli import main
from ftnn.errors import MeshRefusedWarning, MissingMeshWarning
from ftnn.io.escape import CSV_FORMULA_STARTS, csv_cell, html_text, markdown_text, mpl_text
from ftnn.robot import load_robot
from ftnn.viz import meshes

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

#: Pieces of hostile names: markup of each format, formula starts, control characters, and
#: ordinary text.
PIECES = ("<img src=x onerror=alert(1)>", "<script>alert(1)</script>", "|", "\\", "`", "*",
          "_", "[a](javascript:alert(1))", "![i](x)", "&lt;", "&", "$", "$x^$", r"$\frac$",
          "=", "+", "-", "@", "\t", "\n", "\r", "~~", "#", "é", "  ", "a", "b1", '"', "'",
          "<!--", "]]>", "\x00", "\x1b[31m")
#: The seeds of the fuzzed names (one name each).
NAME_SEEDS = range(300)


def _name(seed: int) -> str:
    rng = np.random.default_rng(seed)
    return "".join(PIECES[k] for k in rng.integers(0, len(PIECES), size=rng.integers(1, 6)))


def _plain(text: str) -> str:
    """The name as it should read: control characters as spaces, whitespace runs as one."""
    return " ".join(re.sub(r"[\x00-\x1f\x7f-\x9f]", " ", text).split())


class _Tags(HTMLParser):
    """The start tags, attributes and text of an HTML fragment."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[str] = []
        self.attrs: list[dict[str, str | None]] = []
        self.text: list[str] = []
        self.comments: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        self.attrs.append(dict(attrs))

    def handle_data(self, data: str) -> None:
        self.text.append(data)

    def handle_comment(self, data: str) -> None:
        self.comments.append(data)


def _parse(fragment: str) -> _Tags:
    parser = _Tags()
    parser.feed(fragment)
    parser.close()
    return parser


@pytest.mark.parametrize("seed", NAME_SEEDS)
def test_each_escape_makes_markup_inert_and_keeps_the_name_readable(seed):
    import matplotlib.text
    from markdown_it import MarkdownIt

    name = _name(seed)
    # HTML: as text and as an attribute value, one element only, the name as its text
    page = _parse(f'<p title="{html_text(name)}">{html_text(name)}</p>')
    assert page.tags == ["p"] and page.comments == [], name
    assert _plain("".join(page.text)) == _plain(name)
    assert _plain(str(page.attrs[0]["title"])) == _plain(name)
    # Markdown: a table cell and a line, rendered with raw HTML allowed (the worst renderer)
    md = MarkdownIt("commonmark", {"html": True}).enable("table").enable("strikethrough")
    for source, allowed in ((f"| h |\n|---|\n| {markdown_text(name)} |\n",
                             {"table", "thead", "tr", "th", "tbody", "td"}),
                            (f"robot {markdown_text(name)} runs\n", {"p"})):
        rendered = _parse(md.render(source))
        assert set(rendered.tags) <= allowed, (name, md.render(source))
        assert rendered.comments == [], name
        said = _plain("".join(rendered.text))
        assert _plain(name) in said, (name, said)
    # CSV: read back as the same cell, defused if it starts as a formula
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([csv_cell(name), "1.5"])
    (row,) = list(csv.reader(io.StringIO(buf.getvalue())))
    plain = re.sub(r"[\x00-\x1f\x7f-\x9f]", " ", name)
    assert row == [("'" + plain) if plain.startswith(CSV_FORMULA_STARTS) else plain, "1.5"]
    assert not row[0].startswith(CSV_FORMULA_STARTS)
    # matplotlib: no mathtext, drawn as written
    text = matplotlib.text.Text(0, 0, mpl_text(name))
    shown, math = text._preprocess_math(text.get_text())
    assert math is False and _plain(shown) == _plain(name)


def test_a_figure_titled_with_broken_mathtext_is_drawn(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for seed in range(40):  # the figure actually rendered, with names that hold formulas
        fig, ax = plt.subplots()
        name = _name(seed) + r"$x^$"
        ax.plot([0, 1], [0, 1], label=mpl_text(name))
        ax.legend()
        fig.suptitle(mpl_text(name))
        fig.savefig(tmp_path / "f.png")
        plt.close(fig)
    with pytest.raises(ValueError):  # the same title unescaped fails the figure
        fig, ax = plt.subplots()
        fig.suptitle(r"a$x^$")
        try:
            fig.savefig(tmp_path / "g.png")
        finally:
            plt.close(fig)


def test_markdown_escape_leaves_ordinary_names_alone():
    for name in ("panda_joint1", "link 3", "ur5e (tool0)", "joint-2.b", "0.5 N·m", "a/b"):
        assert markdown_text(name) == name
    assert markdown_text("_x_") == r"\_x\_" and markdown_text("a|b") == r"a\|b"
    assert csv_cell("-x") == "'-x" and csv_cell("x-") == "x-"
    assert html_text('<a href="x">') == "&lt;a href=&quot;x&quot;&gt;"
    assert mpl_text("a$b$") == r"a\$b\$"


# --------------------------------------------------------------------------- every output

#: Markup that runs script if any output carries it raw.
MARKUP = "<img src=x onerror=alert(1)>"
#: What each name of the hostile robot carries: markup, a formula start, a mathtext formula, a
#: Markdown cell break.
HOSTILE = f"{MARKUP}$x^$|*b*"


def _hostile_urdf(folder: Path) -> Path:
    """saved_bare_arm with markup in the robot's, every link's and every joint's name, and a
    tool frame (markup too) 0.25 m beyond its last joint, for a task-space circle.
    """
    tree = ET.parse(FIXTURES / "saved_bare_arm.urdf")
    root = tree.getroot()
    root.set("name", f"arm{HOSTILE}")
    renamed = {}
    for link in root.iter("link"):
        renamed[link.get("name")] = f"{link.get('name')}{HOSTILE}"
        link.set("name", renamed[link.get("name")])
    for joint in root.iter("joint"):
        joint.set("name", f"={joint.get('name')}{HOSTILE}")
        for end in ("parent", "child"):
            el = joint.find(end)
            el.set("link", renamed[el.get("link")])
    tool = ET.SubElement(root, "link", name=f"tip{HOSTILE}")
    assert tool is not None
    fixed = ET.SubElement(root, "joint", name=f"tool{HOSTILE}", type="fixed")
    ET.SubElement(fixed, "parent", link=renamed["link3"])
    ET.SubElement(fixed, "child", link=f"tip{HOSTILE}")
    ET.SubElement(fixed, "origin", xyz="0.25 0 0", rpy="0 0 0")
    path = folder / f"arm{HOSTILE}.urdf"  # the robot's name is its file's stem
    tree.write(path)
    return path


def _no_live_markup(text: str, where: str) -> None:
    """No tag made from the names: ``<img``, ``<script>alert``, ``onerror=`` only escaped."""
    assert "<img" not in text and "<script>alert" not in text, where
    assert "onerror" not in text or all("<img" not in line for line in text.splitlines()), where


def _markdown_ok(path: Path) -> None:
    """``path`` rendered as Markdown (raw HTML on) makes no element from a name, and each name
    reads as written.
    """
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark", {"html": True}).enable("table")
    page = _parse(md.render(path.read_text()))
    assert not {"img", "script", "em", "strong", "a"} & set(page.tags), (path, page.tags)
    assert MARKUP in "".join(page.text), path  # the name, readable, as characters


def _csv_ok(path: Path) -> None:
    rows = list(csv.reader(path.open()))
    width = len(rows[0])
    assert all(len(r) == width for r in rows), path  # no cell break from a name
    names = [c for r in rows[1:] for c in r[:2]]
    assert any(MARKUP in c for c in names), path
    assert not any(c.startswith(CSV_FORMULA_STARTS) for c in names), path


def _html_ok(path: Path, *said: str) -> None:
    """The page's own text outside meshcat's scripts: no element from a name, each of
    ``said`` in the caption as readable text.
    """
    text = path.read_text()
    caption = text[text.index('<div id="ftnn-caption"'):]
    page = _parse(caption)
    assert not {"img", "iframe", "object", "embed"} & set(page.tags), page.tags
    assert all(not any(k.startswith("on") for k in a) for a in page.attrs)
    shown = "".join(page.text)
    for s in said:
        assert s in shown, (s, shown[:500])
    title = re.search(r"<title>(.*?)</title>", text, re.S)
    assert title is not None and "<" not in title.group(1)
    assert html.unescape(title.group(1)).startswith("robot arm" + MARKUP)


@pytest.fixture(scope="module")
def hostile_run(tmp_path_factory):
    """``ftnn run`` of the hostile robot (task-space circle): --html, --out, --save."""
    tmp = tmp_path_factory.mktemp("hostile")
    urdf = _hostile_urdf(tmp)
    args = ["run", "--robot", str(urdf), "--duration", "0.6", "--controller", "nnftc",
            "--reference", "circle", "--reference-param", "radius=0.02",
            "--reference-param", "orientation=free", "--reference-param", "start=[0.3,0.5,0.5]",
            "--html", str(tmp / "run.html"), "--out", str(tmp / "out"),
            "--save", str(tmp / "run.npz")]
    assert main(args) == 0
    return tmp


def test_every_output_of_a_run_escapes_the_names_of_its_urdf(hostile_run):
    out = hostile_run / "out"
    written = sorted(p.name for p in out.iterdir())
    assert written == ["error.png", "network_nnftc.png", "table.csv", "table.md", "task.csv",
                       "task.md", "task.png", "torque.png"]
    for name in ("table.md", "task.md"):
        _markdown_ok(out / name)
    for name in ("table.csv", "task.csv"):
        _csv_ok(out / name)
    assert (out / "task.md").read_text().count("\n") == 3  # header, rule, one row: no break
    _html_ok(hostile_run / "run.html", f"trace of tip{MARKUP}$x^$|*b*", f"robot arm{MARKUP}")


def _tamper(npz: Path, dest: Path, **changes: str) -> Path:
    """A copy of a saved run with ``meta_controller`` and provenance keys set to ``changes``."""
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    origin = json.loads(str(arrays["meta_provenance"]))
    if "controller" in changes:
        arrays["meta_controller"] = np.array(changes.pop("controller"))
    origin.update(changes)
    np.savez(dest, **{**arrays, "meta_provenance": np.array(json.dumps(origin))})
    return dest


def test_every_output_of_a_comparison_and_a_replay_escapes_a_saved_runs_strings(hostile_run,
                                                                               capsys):
    npz = hostile_run / "run.npz"
    a = _tamper(npz, hostile_run / "a.npz", controller=f"nnftc{MARKUP}",
                plant=f"pinocchio{MARKUP}", scenario=f"perturb 0.1, {MARKUP}, 0.6 s",
                task_frame=f"frame{MARKUP}")
    b = _tamper(npz, hostile_run / "b.npz", controller=f"nnftc{MARKUP}",
                plant=f"pinocchio{MARKUP}", scenario=f"perturb 0.2, =1+1{MARKUP}, 0.6 s",
                task_frame=f"frame{MARKUP}")
    out = hostile_run / "compared"
    assert main(["compare", str(a), str(b), "--out", str(out)]) == 0
    capsys.readouterr()
    written = sorted(p.name for p in out.iterdir())
    assert [n for n in written if not n.startswith("network_")] == [
        "error.png", "summary.md", "table.csv", "table.md", "task.csv", "task.md", "task.png",
        "torque.png"]
    networks = [n for n in written if n.startswith("network_")]  # one per run, a safe name
    assert len(networks) == 2 and all(re.fullmatch(r"network_[A-Za-z0-9._-]+\.png", n)
                                      for n in networks)
    for name in ("summary.md", "table.md", "task.md"):
        _markdown_ok(out / name)
    for name in ("table.csv", "task.csv"):
        _csv_ok(out / name)
    page = hostile_run / "replay.html"
    assert main(["replay", str(a), "--html", str(page)]) == 0
    _html_ok(page, f"controller nnftc{MARKUP}", f"plant pinocchio{MARKUP}",
             f"trace of frame{MARKUP}")


def test_the_live_viewers_page_escapes_the_names(hostile_run):
    from ftnn.simulation import SimulationResult
    from ftnn.viz import scene

    result = SimulationResult.load(_tamper(hostile_run / "run.npz", hostile_run / "live.npz",
                                           controller=f"c{MARKUP}", task_frame=f"f{MARKUP}"))
    page = scene._live_page(result, scene.caption(result), True, f"note{MARKUP}")
    path = hostile_run / "live.html"
    path.write_text(page)
    _html_ok(path, f"controller c{MARKUP}", f"trace of f{MARKUP}", f"note{MARKUP}")


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_no_element_is_made_from_a_name_in_a_real_browser(hostile_run, tmp_path):
    # The page as the browser builds it, meshcat's scene tree (its control panel) included:
    # no <img> element anywhere, and the names are there as text.
    profile = tmp_path / "profile"
    done = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--enable-unsafe-swiftshader",
                           "--use-angle=swiftshader", "--disable-background-networking",
                           "--disable-component-update", "--disable-sync", "--no-first-run",
                           f"--user-data-dir={profile}", "--virtual-time-budget=8000",
                           "--dump-dom", (hostile_run / "run.html").as_uri()],
                          capture_output=True, text=True, timeout=240)
    dom = done.stdout
    assert 'id="ftnn-caption"' in dom and "meshcat" in dom  # the page was built
    assert "<img" not in dom
    assert html.escape(f"trace of tip{MARKUP}", quote=False) in dom  # readable, as text
    assert html.escape(f"link1{MARKUP}", quote=False) in dom  # the scene tree's name, as text


# --------------------------------------------------------------------------- mesh paths

_STL = ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\n"
        "vertex 0 0.1 0\nendloop\nendfacet\nendsolid t\n")


@pytest.fixture
def workspace(tmp_path):
    """A catkin-like tree: the robot's package (with package.xml, urdf/ beside meshes/), a
    sibling package, a folder that is no package, and a readable mesh outside them all.
    """
    pkg = tmp_path / "ws" / "src" / "arm_description"
    for folder in (pkg / "urdf", pkg / "meshes", tmp_path / "ws" / "src" / "other_pkg" / "meshes",
                   tmp_path / "ws" / "src" / "plain" / "meshes", tmp_path / "outside"):
        folder.mkdir(parents=True)
    (pkg / "package.xml").write_text("<package/>")
    (tmp_path / "ws" / "src" / "other_pkg" / "package.xml").write_text("<package/>")
    for mesh in (pkg / "meshes" / "ok.stl", tmp_path / "ws" / "src" / "other_pkg" / "meshes" /
                 "ok.stl", tmp_path / "ws" / "src" / "plain" / "meshes" / "x.stl",
                 tmp_path / "outside" / "secret.stl", tmp_path / "ws" / "secret.stl"):
        mesh.write_text(_STL)
    (pkg / "meshes" / "notes.txt").write_text("not a mesh\n")
    (pkg / "meshes" / "junk.stl").write_bytes(b"\x01" * 300)
    (tmp_path / "outside" / "key.txt").write_text("a secret\n")
    (pkg / "meshes" / "link.stl").symlink_to(tmp_path / "outside" / "key.txt")  # in a package
    return tmp_path


def _robot_with_mesh(workspace: Path, filename: str) -> Path:
    """saved_missing_mesh (its link2 names a mesh) in the robot's package, naming ``filename``."""
    text = (FIXTURES / "saved_missing_mesh.urdf").read_text().replace(
        "package://saved_nowhere_description/meshes/link2.stl", html.escape(filename))
    path = workspace / "ws" / "src" / "arm_description" / "urdf" / "arm.urdf"
    path.write_text(text)
    return path


def _meshes_drawn(robot) -> list[str]:
    g = viz.scene_geometry(robot)
    return [o.meshPath for o in g.model.geometryObjects if o.meshPath.endswith(".stl")]


@pytest.mark.parametrize(("filename", "why"), [
    ("package://../outside/secret.stl",
     "refused: '..' is not a package name (package://NAME/PATH)"),
    ("package://arm_description/../../../outside/secret.stl",
     "refused: the path '../../../outside/secret.stl' leaves package 'arm_description' or is empty"),
    ("package://arm_description/%2e%2e/%2e%2e/secret.stl",
     "refused: the path '../../secret.stl' leaves package 'arm_description' or is empty"),
    ("package://arm_description//etc/passwd",
     "refused: the path '/etc/passwd' leaves package 'arm_description' or is empty"),
    ("../../../../outside/secret.stl",
     "refused: {ws}/outside/secret.stl is outside the robot's folder "
     "{ws}/ws/src/arm_description (a relative path may not leave it)"),
    ("{ws}/outside/secret.stl",
     "refused: {ws}/outside/secret.stl is outside the robot's folder {ws}/ws/src/arm_description "
     "and the package search path (allow its folder with --allow-mesh-path DIR, mesh_dirs= in "
     "Python)"),
    ("file://{ws}/outside/secret.stl",
     "refused: {ws}/outside/secret.stl is outside the robot's folder {ws}/ws/src/arm_description "
     "and the package search path (allow its folder with --allow-mesh-path DIR, mesh_dirs= in "
     "Python)"),
    ("../meshes/notes.txt",
     "refused: {ws}/ws/src/arm_description/meshes/notes.txt is not a mesh file (the viewer "
     "reads .dae, .stl, .obj, .ply, .off, .3ds, .glb, .gltf)"),
    ("../meshes",
     "refused: {ws}/ws/src/arm_description/meshes is not a regular file"),
    ("../meshes/link.stl",  # a symlink named as a mesh, to a file that is none
     "refused: {ws}/ws/src/arm_description/meshes/link.stl is not a mesh file (the viewer "
     "reads .dae, .stl, .obj, .ply, .off, .3ds, .glb, .gltf)"),
    ("package://plain/meshes/x.stl", "not found"),  # an ancestor's folder that is no package
])
def test_a_mesh_path_out_of_the_policy_is_refused_in_one_line(workspace, filename, why):
    ws = str(workspace)
    robot = load_robot(_robot_with_mesh(workspace, filename.format(ws=ws)))
    category = MissingMeshWarning if why == "not found" else MeshRefusedWarning
    with pytest.warns(category) as caught:
        drawn = _meshes_drawn(robot)
    assert drawn == []  # link2 is drawn from the kinematic tree instead
    said = [str(w.message) for w in caught if issubclass(w.category, MissingMeshWarning)]
    expected = f"arm.urdf: link 'link2': mesh '{filename.format(ws=ws)}' {why.format(ws=ws)}"
    if why == "not found":  # the robot's one missing-mesh warning lists it
        expected = f"arm.urdf: 1 mesh not found, drawn otherwise: link 'link2': '{filename}'"
    assert len(said) == 1 and said[0].split(" (package:// paths")[0] == expected
    assert "\n" not in said[0]


@pytest.mark.parametrize("filename", ["../meshes/ok.stl", "package://arm_description/meshes/ok.stl",
                                      "package://other_pkg/meshes/ok.stl",
                                      "file://{ws}/ws/src/arm_description/meshes/ok.stl"])
def test_a_mesh_inside_the_policy_is_drawn(workspace, filename):
    robot = load_robot(_robot_with_mesh(workspace, filename.format(ws=str(workspace))))
    (drawn,) = _meshes_drawn(robot)  # no warning: any would fail the test
    assert Path(drawn).name == "ok.stl"


def test_an_absolute_mesh_is_read_from_a_folder_allowed_explicitly(workspace, capsys):
    secret = workspace / "outside" / "secret.stl"
    robot = load_robot(_robot_with_mesh(workspace, str(secret)))
    g = viz.scene_geometry(robot, mesh_dirs=[workspace / "outside"])
    assert [o.meshPath for o in g.model.geometryObjects if o.meshPath.endswith(".stl")] == [
        str(secret.resolve())]
    # the same through the command line: --allow-mesh-path DIR
    html_file = workspace / "allowed.html"
    assert main(["run", "--robot", str(robot.urdf_path), "--duration", "0.05", "--controller",
                 "pd-gravity", "--html", str(html_file), "--allow-mesh-path",
                 str(workspace / "outside")]) == 0
    assert "refused" not in capsys.readouterr().err
    assert "/meshcat/robot/visuals/link2_0" in _mesh_files(html_file)


def _mesh_files(page: Path) -> set[str]:
    """The meshcat nodes of an HTML export that embed a mesh file."""
    import umsgpack

    found = set()
    for m in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)",
                        page.read_text()):
        cmd = umsgpack.unpackb(base64.b64decode(m))
        if cmd.get("type") == "set_object" and any(
                str(g.get("type", "")).startswith("_meshfile")
                for g in cmd["object"].get("geometries", [])):
            found.add(cmd["path"])
    return found


def test_an_unreadable_or_too_large_mesh_is_refused_in_one_line(workspace, monkeypatch):
    robot = load_robot(_robot_with_mesh(workspace, "../meshes/junk.stl"))
    with pytest.warns(MeshRefusedWarning) as caught:
        assert _meshes_drawn(robot) == []
    (said,) = [str(w.message) for w in caught]
    junk = (workspace / "ws" / "src" / "arm_description" / "meshes" / "junk.stl").resolve()
    assert said.startswith(f"arm.urdf: link 'link2': mesh '../meshes/junk.stl' refused: {junk}: "
                           "a mesh loader cannot read it (")
    assert "\n" not in said
    # a file over the limit (the limit lowered here rather than a 33 MiB file written)
    monkeypatch.setattr(meshes, "MAX_MESH_BYTES", 100)
    robot = load_robot(_robot_with_mesh(workspace, "../meshes/ok.stl"))
    ok = workspace / "ws" / "src" / "arm_description" / "meshes" / "ok.stl"
    with pytest.warns(MeshRefusedWarning, match=re.escape(
            f"refused: {ok} has 0.0 MiB, more than the 9.53674e-05 MiB a mesh or texture file "
            "may have")):
        assert _meshes_drawn(robot) == []
    monkeypatch.setattr(meshes, "MAX_MESH_BYTES", 32 * 2**20)
    monkeypatch.setattr(meshes, "MAX_SCENE_BYTES", 100)  # the robot's total
    with pytest.warns(MeshRefusedWarning, match="the robot's meshes pass the 9.53674e-05 MiB"):
        assert _meshes_drawn(robot) == []


def _dae(texture: str) -> str:
    """A one-triangle Collada mesh naming ``texture`` as its image."""
    return f"""<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
 <library_images><image id="i"><init_from>{texture}</init_from></image></library_images>
 <library_geometries><geometry id="g"><mesh>
  <source id="p"><float_array id="pa" count="9">0 0 0 0.1 0 0 0 0.1 0</float_array>
   <technique_common><accessor source="#pa" count="3" stride="3"><param name="X" type="float"/>
   <param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common>
  </source>
  <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
  <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
 </mesh></geometry></library_geometries>
 <library_visual_scenes><visual_scene id="s"><node><instance_geometry url="#g"/></node>
 </visual_scene></library_visual_scenes><scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


def test_a_collada_texture_out_of_the_policy_refuses_its_mesh(workspace):
    meshes_dir = workspace / "ws" / "src" / "arm_description" / "meshes"
    (workspace / "outside" / "key.png").write_bytes(b"\x89PNG secret")
    (meshes_dir / "leak.dae").write_text(_dae(str(workspace / "outside" / "key.png")))
    (meshes_dir / "text.dae").write_text(_dae("../package.xml"))
    for mesh, why in (("leak.dae", f"its texture {workspace}/outside/key.png is outside "
                                   f"{workspace}/ws/src/arm_description"),
                      ("text.dae", f"its texture {workspace}/ws/src/arm_description/package.xml "
                                   "is not an image (the viewer reads .png, .jpg, .jpeg, .bmp, "
                                   ".gif, .tga)")):
        robot = load_robot(_robot_with_mesh(workspace, f"../meshes/{mesh}"))
        with pytest.warns(MeshRefusedWarning) as caught:
            g = viz.scene_geometry(robot)
        assert not [o for o in g.model.geometryObjects if o.meshPath.endswith(".dae")]
        (said,) = [str(w.message) for w in caught]
        assert said.endswith(f"{(meshes_dir / mesh).resolve()}: {why}"), said


def test_a_replay_confines_the_meshes_of_the_urdf_text_it_saved(workspace, capsys):
    urdf = _robot_with_mesh(workspace, "../../../../outside/secret.stl")
    npz = workspace / "run.npz"
    assert main(["run", "--robot", str(urdf), "--duration", "0.05", "--controller",
                 "pd-gravity", "--save", str(npz)]) == 0
    urdf.unlink()  # the replay draws the text saved in the run, as beside the old file
    page = workspace / "replay.html"
    assert main(["replay", str(npz), "--html", str(page)]) == 0
    err = capsys.readouterr().err
    refused = [line for line in err.splitlines() if "refused" in line]
    assert len(refused) == 1 and "is outside the robot's folder" in refused[0], err
    assert f"{workspace}/ws/src/arm_description" in refused[0]
    assert _mesh_files(page) == set()


#: The seeds of the fuzzed mesh paths (one filename each).
PATH_SEEDS = range(1000)
_SCHEMES = ("", "", "file://", "package://", "package://arm_description/",
            "package://other_pkg/", "package://plain/", "package://ws/", "~/", "/")
_PARTS = ("..", ".", "", "meshes", "ok.stl", "secret.stl", "notes.txt", "outside", "ws", "src",
          "arm_description", "other_pkg", "%2e%2e", "%2f", "urdf", "x.stl", "{ws}", "\\",
          "..%2f..", "junk.stl", "meshes/ok.stl", "../meshes/ok.stl", "src/other_pkg/meshes/ok.stl",
          "arm_description/meshes/ok.stl", "{ws}/ws/src/arm_description/meshes/ok.stl")


#: How a fuzzed path ends: files that exist (inside and outside the policy) and some that do not.
_TAILS = ("meshes/ok.stl", "ok.stl", "../meshes/ok.stl", "secret.stl", "meshes/notes.txt",
          "meshes/junk.stl", "meshes/x.stl", "outside/secret.stl", "meshes")


def _mesh_path(seed: int, ws: str) -> str:
    rng = np.random.default_rng(seed)
    parts = [_PARTS[k] for k in rng.integers(0, len(_PARTS), size=rng.integers(0, 3))]
    parts.append(_TAILS[rng.integers(0, len(_TAILS))])
    return (_SCHEMES[rng.integers(0, len(_SCHEMES))] + "/".join(parts)).replace("{ws}", ws)


def test_fuzzed_mesh_paths_never_leave_the_allowed_folders(workspace):
    ws = str(workspace)
    robot = load_robot(_robot_with_mesh(workspace, "../meshes/ok.stl"))
    places = meshes.mesh_places(robot)
    pkg = workspace / "ws" / "src" / "arm_description"
    allowed = [pkg, workspace / "ws" / "src" / "other_pkg"]
    outcomes = {"found": 0, "not found": 0, "refused": 0}
    for seed in PATH_SEEDS:
        filename = _mesh_path(seed, ws)
        path, why = meshes.find_mesh(filename, places)
        if path is None:
            assert why == "not found" or why.startswith("refused: "), (seed, filename, why)
            assert "\n" not in why
            outcomes["not found" if why == "not found" else "refused"] += 1
            continue
        outcomes["found"] += 1
        assert any(path == a or a in path.parents for a in allowed), (seed, filename, path)
        assert path.suffix == ".stl" and path.name != "secret.stl", (seed, filename, path)
    assert min(outcomes.values()) >= 20, outcomes  # the fuzzer reaches each outcome


def test_inspect_says_which_mesh_the_viewer_refuses(workspace, capsys):
    urdf = _robot_with_mesh(workspace, "package://../outside/secret.stl")
    assert main(["inspect", str(urdf)]) == 0
    out = capsys.readouterr().out
    assert ("  mesh 'package://../outside/secret.stl' refused: '..' is not a package name "
            "(package://NAME/PATH)") in out.splitlines()


def test_a_sweeps_tables_and_figure_escape_what_came_from_a_file(tmp_path):
    """A sweep of the hostile robot: its figure (titled with the robot's name, which carries
    broken mathtext) is drawn, and runs.csv / summary.csv keep one row per line with no cell
    starting as a formula.
    """
    urdf = _hostile_urdf(tmp_path)
    out = tmp_path / "sweep"
    assert main(["sweep", "--robot", str(urdf), "--controllers", "pd-gravity", "--seeds", "2",
                 "--perturb", "0,0.1", "--duration", "0.05", "--workers", "1", "--no-bare",
                 "--out", str(out)]) == 0
    assert (out / "robustness.png").stat().st_size > 0
    for name in ("runs.csv", "summary.csv"):
        rows = list(csv.reader((out / name).open()))
        assert len({len(r) for r in rows}) == 1, name
        assert not any(c.startswith(CSV_FORMULA_STARTS) for r in rows[1:] for c in r
                       if not c.lstrip("-").replace(".", "", 1).replace("e", "", 1).isdigit()), name


def test_a_sweep_table_defuses_a_text_cell_that_starts_as_a_formula():
    from ftnn.sweep.summary import _csv

    text = _csv([{"controller": "=HYPERLINK(\"x\")", "perturb": -0.5, "status": "ok"}],
                ["controller", "perturb", "status"])
    rows = list(csv.reader(text.splitlines()))
    assert rows[1] == ["'=HYPERLINK(\"x\")", "-0.5", "ok"]  # numbers stay numbers


#: What a terminal acts on: ESC sequences (retitle the window, clear the screen, colour), the C1
#: CSI (U+009B), a bell, a carriage return that overwrites the line.
ANSI = "\x1b]0;pwned\x07\x1b[2J\x9b31m\rX"


def test_the_terminal_gets_a_saved_runs_escape_sequences_as_text(hostile_run, capsys):
    """``ftnn compare`` prints a saved run's controller and scenario in its tables (stdout) and
    its warnings and errors on stderr: every control character but the line break and the tab
    is printed as its ``\\xNN`` escape, so nothing reaches the terminal as a sequence."""
    npz = hostile_run / "run.npz"
    a = _tamper(npz, hostile_run / "ansi_a.npz", controller=f"nnftc{ANSI}",
                scenario=f"perturb 0.1, {ANSI}")
    b = _tamper(npz, hostile_run / "ansi_b.npz", controller=f"ftc{ANSI}",
                scenario=f"perturb 0.2, {ANSI}")
    assert main(["compare", str(a), str(b)]) == 0
    out, err = capsys.readouterr()
    assert "nnftc" in out  # its tables write control characters as spaces (markdown_text)
    for stream in (out, err):
        assert not any(c in stream for c in "\x1b\x9b\x07\r")
    missing = hostile_run / f"missing{ANSI}.urdf"  # the error names the path as given
    assert main(["run", "--robot", str(missing), "--duration", "0.1"]) == 2
    out, err = capsys.readouterr()
    assert "ftnn: error:" in err and "missing\\x1b]0;pwned\\x07" in err
    assert not any(c in out + err for c in "\x1b\x9b\x07\r")
