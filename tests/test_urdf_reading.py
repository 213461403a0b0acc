"""One reading of a URDF: what ftnn checks is what the model's parser (urdfdom) builds, or it is
refused up front; parser complaints become errors; large chains are checked in linear memory.
"""

import math
import time
import tracemalloc
from pathlib import Path

import pytest

from ftnn.errors import UrdfError
from ftnn.robot import load_robot
from ftnn.robot.checks import inspect_urdf

TWO_LINK = Path(__file__).parent.parent / "robots" / "two_link_planar.urdf"
MASS = '<mass value="0.600438276113952"/>'


def variant(tmp_path, old, new, name="v.urdf", text=None):
    source = TWO_LINK.read_text() if text is None else text
    assert old in source
    path = tmp_path / name
    path.write_text(source.replace(old, new, 1), encoding="utf-8")
    return path


def load_or_refuse(path, capfd):
    """Load ``path``: (robot or None, one-line error or None); the C++ stderr must stay empty."""
    try:
        robot, error = load_robot(path), None
    except UrdfError as exc:
        robot, error = None, str(exc)
        assert "\n" not in error and error.startswith(str(path))
    assert capfd.readouterr().err == ""  # no parser complaint left on the terminal
    return robot, error


# Python's float() reads every one of these; urdfdom reads some differently or not at all.
NUMBER_FORMS = [" 0.6", "0.6 ", " 0.6 ", "0_6", "０.６", "٠.٦", "६", "+0.6", "6e-1", "6E-1", ".6",
                "6.", "00.6", "0x1p-1", "1,5", "0.6e", "6e-1f", "inf", "nan", "1e400", "1e-400",
                "1e-310", "0.6&#9;", "&#x660;.6", "0.6\t", "0.6\n"]


# "1e-400" reads as mass 0: a massless link with an inertia, repaired with its warning (the
# repair is tested in tests/test_robot.py; here only that the file loads).
@pytest.mark.filterwarnings("ignore:.*mass 0 with a non-zero rotational:ftnn.errors.UrdfRepairWarning")
@pytest.mark.parametrize("form", NUMBER_FORMS)
def test_each_number_form_is_refused_or_read_identically(tmp_path, capfd, form):
    path = variant(tmp_path, MASS, f'<mass value="{form}"/>')
    robot, error = load_or_refuse(path, capfd)
    if robot is None:
        assert ("link 'link1'" in error and "mass" in error
                or "line 33: an attribute value holds a tab or line break" in error), error
        return
    # Loaded: the model's mass is the number the file says, read once.
    link1 = robot.full_model.inertias[robot.full_model.getJointId("joint1")].mass
    assert link1 == float(form.replace("&#9;", "").strip()) > 0 or form == "1e-400"


@pytest.mark.parametrize(("attr", "form"), [
    ('ixy="0.0"', 'ixy=" 0.004 "'), ('ixy="0.0"', 'ixy="0_0"'), ('ixy="0.0"', 'ixy="０"'),
    ('<origin xyz="0.0925 0.0 0.0"', '<origin xyz="0.0925 0_0 0.0"'),
    ('<origin xyz="0.0925 0.0 0.0"', '<origin xyz="0.0925\t0.0 0.0"'),
    ('<axis xyz="0.0 0.0 1.0"/>', '<axis xyz="0.0 0.0 １.0"/>'),
    ('effort="20.0"', 'effort="2_0"'), ('damping="0.534684"', 'damping="0.5 "'),
])
def test_numbers_in_other_attributes_are_refused_by_name(tmp_path, capfd, attr, form):
    robot, error = load_or_refuse(variant(tmp_path, attr, form), capfd)
    assert robot is None and error is not None
    assert any(w in error for w in ("must be", "tab or line break")), error


def test_vectors_are_split_as_urdfdom_splits_them(tmp_path, capfd):
    """Several spaces between (and around) the numbers: both readers skip the empty pieces."""
    path = variant(tmp_path, '<origin xyz="0.0925 0.0 0.0"', '<origin xyz="  0.0925   0.0 0.0 "')
    robot, error = load_or_refuse(path, capfd)
    assert error is None
    reference = load_robot(TWO_LINK)
    assert robot.full_model.inertias[1].lever.tolist() == reference.full_model.inertias[1].lever.tolist()


def test_a_dtd_entity_as_a_joint_name_is_refused(tmp_path, capfd):
    text = TWO_LINK.read_text().replace(
        '<robot name="two_link_planar">',
        '<!DOCTYPE robot [<!ENTITY jn "joint9">]>\n<robot name="two_link_planar">')
    path = variant(tmp_path, 'name="joint2"', 'name="&jn;"', text=text)
    robot, error = load_or_refuse(path, capfd)
    assert robot is None and "DOCTYPE" in error and "entities" in error


@pytest.mark.parametrize(("encoding", "words"), [
    ("latin-1", "encoding 'ISO-8859-1' declared"),
    ("utf-16", "UTF-16"),
])
def test_encodings_other_than_utf8_are_refused(tmp_path, capfd, encoding, words):
    text = TWO_LINK.read_text().replace('link name="link1"', 'link name="lïnk1"').replace(
        'link="link1"', 'link="lïnk1"')
    if encoding == "latin-1":
        text = text.replace('<?xml version="1.0"?>', '<?xml version="1.0" encoding="ISO-8859-1"?>')
    path = tmp_path / "enc.urdf"
    path.write_bytes(text.encode(encoding))
    robot, error = load_or_refuse(path, capfd)
    assert robot is None and words in error


def test_invalid_utf8_is_refused_with_its_line(tmp_path, capfd):
    path = tmp_path / "bad.urdf"
    path.write_bytes(TWO_LINK.read_bytes().replace(b'name="link2"', b'name="link\xff2"'))
    robot, error = load_or_refuse(path, capfd)
    assert robot is None and "not valid UTF-8 at line" in error


def test_an_unparseable_visual_is_an_error_not_a_message(tmp_path, capfd):
    """ftnn does not check colours; urdfdom does, and used to complain on stderr and go on."""
    path = variant(tmp_path, 'rgba="0.2 0.3 0.8 1.0"', 'rgba="0.2 0.3 0_8 1.0"')
    robot, error = load_or_refuse(path, capfd)
    assert robot is None and "the URDF parser refused part of the file" in error
    assert "0_8" in error


def test_an_overflowing_axis_is_an_axis_problem(tmp_path, capfd):
    path = variant(tmp_path, '<axis xyz="0.0 0.0 1.0"/>', '<axis xyz="1e308 1e308 0"/>')
    robot, error = load_or_refuse(path, capfd)
    assert robot is None and "joint 'joint1': <axis>" in error and "normalised" in error
    assert "without mass" not in error


def chain(n):
    parts = ['<?xml version="1.0"?>', '<robot name="chain">', '<link name="base"/>']
    for i in range(n):
        parent = "base" if i == 0 else f"l{i - 1}"
        parts.append(
            f'<link name="l{i}"><inertial><origin xyz="0 0 0.05"/><mass value="0.5"/>'
            '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>'
            f'</link><joint name="j{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="l{i}"/><origin xyz="0 0 0.1" rpy="{i % 2 * 1.5708} 0 0"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts)


def test_a_1024_joint_chain_is_inspected_in_seconds_and_linear_memory(tmp_path):
    peaks = {}
    for n in (256, 1024):
        path = tmp_path / f"c{n}.urdf"
        path.write_text(chain(n))
        tracemalloc.start()
        start = time.perf_counter()
        info = inspect_urdf(path)
        elapsed = time.perf_counter() - start
        peaks[n] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert len(info.moving_joints) == n and elapsed < 10.0
    assert peaks[1024] < 5 * peaks[256]  # linear (4×), not quadratic (16×)
    assert peaks[1024] < 100e6
    start = time.perf_counter()
    with pytest.raises(UrdfError, match=r"too large: with 1024 degrees of freedom one Pinocchio "
                                        r"Data takes about 68\.7 GB"):
        load_robot(tmp_path / "c1024.urdf")
    assert time.perf_counter() - start < 20.0


def test_a_small_chain_still_loads_with_the_masses_of_the_file(tmp_path):
    path = tmp_path / "c12.urdf"
    path.write_text(chain(12))
    robot = load_robot(path)
    assert robot.nv == 12
    assert math.isclose(sum(i.mass for i in robot.full_model.inertias), 6.0)
