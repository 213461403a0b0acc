"""Saved runs are validated on load: each class of corrupt file gives one ResultFileError naming
the file (never another exception, never a silent load of inconsistent arrays).
"""

import io
import struct
import zipfile

import numpy as np
import pytest

from ftnn.cli import main
from ftnn.errors import ResultFileError
from ftnn.io.result_file import read_arrays
from ftnn.scenario import Scenario
from ftnn.simulation import SimulationResult


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    from ftnn.scenario import Scenario, run

    result = run(Scenario(robot="two_link_planar", controller="nnftc", duration=0.05))
    path = result.save(tmp_path_factory.mktemp("run") / "good.npz")
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    return path, arrays


def rewrite(saved, tmp_path, name="bad.npz", **changes):
    """A copy of the saved run with arrays replaced (``None``: removed)."""
    _, arrays = saved
    arrays = dict(arrays)
    for key, value in changes.items():
        if value is None:
            arrays.pop(key)
        else:
            arrays[key] = value
    path = tmp_path / name
    np.savez_compressed(path, **arrays)
    return path


def refused(path, *words):
    with pytest.raises(ResultFileError) as info:
        SimulationResult.load(path)
    message = str(info.value)
    assert message.startswith(str(path)) and "\n" not in message, message
    for w in words:
        assert w in message, message
    return message


def test_the_good_file_loads(saved):
    back = SimulationResult.load(saved[0])
    assert back.q.shape == (51, 2) and back.status == "ok" and back.diagnostics


@pytest.mark.parametrize("keep", [0, 10, 22, 100, 1000, 0.5, 0.9, -1, -22, -100])
def test_truncated_files(saved, tmp_path, keep):
    data = saved[0].read_bytes()
    n = int(len(data) * keep) if isinstance(keep, float) else keep % len(data)
    bad = tmp_path / "cut.npz"
    bad.write_bytes(data[:n])
    refused(bad, "not a saved result")


def test_bit_flips_are_refused_or_change_nothing(saved, tmp_path):
    data = saved[0].read_bytes()
    rng = np.random.default_rng(23)
    original = SimulationResult.load(saved[0])
    outcomes = {"refused": 0, "same": 0}
    for i, offset in enumerate(rng.integers(0, len(data), 60)):
        flipped = bytearray(data)
        flipped[offset] ^= 1 << int(rng.integers(8))
        bad = tmp_path / f"flip{i}.npz"
        bad.write_bytes(bytes(flipped))
        try:
            back = SimulationResult.load(bad)
        except ResultFileError as exc:
            assert str(exc).startswith(str(bad)) and "\n" not in str(exc)
            outcomes["refused"] += 1
            continue
        # A flip the archive cannot see (the zip's comment or timestamps): the same arrays.
        for name in ("t", "q", "tau", "effort_limit"):
            np.testing.assert_array_equal(getattr(back, name), getattr(original, name))
        outcomes["same"] += 1
    assert outcomes["refused"] >= 50, outcomes  # the CRC and the zip structure catch nearly all


@pytest.mark.parametrize(("changes", "words"), [
    ({"q": np.zeros((50, 2))}, ["'q'", "(50, 2)", "(51, 2)"]),
    ({"tau": np.zeros((51, 3))}, ["'tau'", "(51, 3)"]),
    ({"t": np.zeros((51, 1))}, ["'t'", "1-D"]),
    ({"q": np.zeros((51, 5))}, ["'q'", "nq"]),
    ({"q": np.zeros((51, 2), dtype=int)}, ["'q'", "real floats", "int"]),
    ({"q": np.zeros((51, 2), dtype=complex)}, ["'q'", "real floats", "complex"]),
    ({"v": np.full((51, 2), "x")}, ["'v'", "real floats"]),
    ({"joint_names": np.array(["j", "j"])}, ["joint_names", "distinct"]),
    ({"joint_names": np.array([1.0, 2.0])}, ["joint_names", "text"]),
    ({"effort_limit": np.array([1.0, 2.0, 3.0])}, ["'effort_limit'", "(3,)", "(2,)"]),
    ({"effort_limit": np.array([1.0, np.nan])}, ["'effort_limit'", "≥ 0"]),
    ({"effort_limit": np.array([1.0, -2.0])}, ["'effort_limit'", "≥ 0"]),
    ({"diag_z": np.zeros((7, 2))}, ["diagnostic 'z'", "51 rows"]),
    ({"meta_control_dt": np.array(0.0)}, ["'control_dt'", "> 0", "0.0"]),
    ({"meta_control_dt": np.array(-1.0)}, ["'control_dt'", "> 0", "-1.0"]),
    ({"meta_control_dt": np.array(np.nan)}, ["'control_dt'", "nan"]),
    ({"meta_control_dt": np.array("fast")}, ["'control_dt'", "real float", "fast"]),
    ({"meta_control_dt": np.array(0.002)}, ["'t' must advance by control_dt"]),
    ({"meta_physics_dt": np.array(np.inf)}, ["'physics_dt'", "inf"]),
    ({"meta_physics_dt": np.array(0.5)}, ["physics_dt", "longer than control_dt"]),
    ({"meta_wall_time": np.array(-3.0)}, ["'wall_time'", "≥ 0"]),
    ({"meta_status": np.array("weird")}, ["status must be one of", "weird"]),
    ({"meta_robot": np.array(3.0)}, ["'robot'", "text"]),
    ({"meta_message": np.array(["a", "b"])}, ["'message'", "single value"]),
    ({"meta_provenance": np.array("{not json")}, ["provenance", "not valid JSON"]),
    ({"meta_provenance": np.array("[1, 2]")}, ["provenance", "JSON object", "list"]),
    ({"meta_control_dt": None}, ["missing", "meta_control_dt"]),
    ({"tau": None}, ["missing", "'tau'"]),
    ({"surprise": np.zeros(3)}, ["unknown arrays", "surprise"]),
])
def test_inconsistent_arrays_and_metadata(saved, tmp_path, changes, words):
    refused(rewrite(saved, tmp_path, **changes), *words)


def test_bad_time_axes(saved, tmp_path):
    t = saved[1]["t"].copy()
    t[10] = np.nan
    refused(rewrite(saved, tmp_path, "nan.npz", t=t), "'t'", "non-finite", "nan")
    t = saved[1]["t"].copy()
    t[[10, 11]] = t[[11, 10]]
    refused(rewrite(saved, tmp_path, "back.npz", t=t), "'t' must increase", "t[11]")
    q = saved[1]["q"].copy()
    q[3, 1] = np.inf
    refused(rewrite(saved, tmp_path, "inf.npz", q=q), "'q'", "non-finite", "(3, 1)")


def test_object_arrays_are_refused_not_unpickled(saved, tmp_path):
    _, arrays = saved
    path = tmp_path / "pickle.npz"
    np.savez(path, **{**arrays, "q": np.array([{"a": 1}] * 51, dtype=object)})
    refused(path, "q", "pickle")


def npy_header(shape, dtype="<f8"):
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buf.getvalue()


def test_a_declared_huge_array_is_refused_before_reading(saved, tmp_path):
    good, arrays = saved
    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(path, "w") as dst:
        for info in src.infolist():
            if info.filename == "q.npy":  # 1.46 TiB declared, 16 bytes given
                dst.writestr("q.npy", npy_header((100_000_000_000, 2)) + b"\0" * 16)
            else:
                dst.writestr(info, src.read(info))
    message = refused(path, "declares", "GiB")
    assert "1.49e+03 GiB" in message
    # The cap applies to the zip's own declared sizes too.
    with pytest.raises(ResultFileError, match="more than the"):
        read_arrays(good, limit=1000)


def test_a_lying_zip_size_is_caught(saved, tmp_path):
    """A member whose central-directory size is patched to 2**31 (the data stays small)."""
    good, _ = saved
    data = bytearray(good.read_bytes())
    start = data.rfind(b"PK\x05\x06")
    cd_offset = struct.unpack_from("<I", data, start + 16)[0]
    struct.pack_into("<I", data, cd_offset + 24, 2**31)  # uncompressed size of the first entry
    bad = tmp_path / "lying.npz"
    bad.write_bytes(bytes(data))
    refused(bad, "declares 2147483648 bytes", "bytes)")


def test_replay_of_a_bad_file_is_one_line_and_writes_nothing(saved, tmp_path, capsys):
    bad = rewrite(saved, tmp_path, meta_control_dt=np.array(0.0))
    html = tmp_path / "x.html"
    assert main(["replay", str(bad), "--html", str(html)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(bad) in err and "control_dt" in err
    assert not html.exists()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(saved[0].read_bytes()[:500])
    assert main(["replay", str(cut), "--html", str(html)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cut.npz" in err and not html.exists()


def _with_provenance(saved, tmp_path, **keys):
    """A copy of the saved run whose provenance has ``keys`` set (``None``: removed)."""
    import json

    _, arrays = saved
    origin = json.loads(str(arrays["meta_provenance"]))
    for key, value in keys.items():
        if value is None:
            origin.pop(key, None)
        else:
            origin[key] = value
    return rewrite(saved, tmp_path, meta_provenance=np.array(json.dumps(origin)))


def test_the_saved_run_carries_its_urdf(saved):
    from ftnn.robot import bundled_robots

    origin = SimulationResult.load(saved[0]).provenance
    assert origin["urdf_text"] == bundled_robots()["two_link_planar"].read_text()
    assert "nominal_urdf_text" not in origin  # a perturbed copy: its perturbation is recorded
    assert (origin["perturb"], origin["seed"]) == (Scenario.perturb, Scenario.seed)


@pytest.mark.parametrize(("text", "words"), [
    ("<robot name='x'", ["provenance 'urdf_text'", "not a URDF", "not XML"]),
    ("<sdf><model/></sdf>", ["provenance 'urdf_text'", "root element is <sdf>"]),
    ("<robot name='other'><link name='a'/><link name='b'/><joint name='joint1' type='revolute'>"
     "<parent link='a'/><child link='b'/></joint></robot>",
     ["provenance 'urdf_text'", "robot 'other'", "no moving joint ['joint2']", "['joint1']"]),
    (42, ["provenance 'urdf_text' must be a URDF's text", "int"]),
])
def test_a_saved_urdf_that_is_not_the_runs_is_refused(saved, tmp_path, text, words):
    refused(_with_provenance(saved, tmp_path, urdf_text=text), *words)
    refused(_with_provenance(saved, tmp_path, nominal_urdf_text=text),
            *[w.replace("'urdf_text'", "'nominal_urdf_text'") for w in words])


def test_a_second_urdf_for_the_nominal_is_carried_too():
    from ftnn.robot import bundled_robots
    from ftnn.scenario import Scenario, run

    origin = run(Scenario(robot="two_link_planar", nominal_urdf="two_link_planar_estimated",
                          duration=0.01, controller="pd-gravity", initial_offset=0)).provenance
    urdfs = bundled_robots()
    assert origin["urdf_text"] == urdfs["two_link_planar"].read_text()
    assert origin["nominal_urdf_text"] == urdfs["two_link_planar_estimated"].read_text()
    assert origin["urdf_text"] != origin["nominal_urdf_text"]
