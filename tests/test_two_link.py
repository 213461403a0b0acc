"""The two-link planar arm URDFs reproduce the paper's eq. (51) exactly (Section 5.1)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

REPO = Path(__file__).resolve().parents[1]
ROBOTS = REPO / "robots"
GENERATOR = REPO / "tools" / "make_two_link_urdf.py"

# name -> (p1..p4, fv, fc), as printed in the paper.
PAPER = {
    "two_link_planar": (
        (0.0398, 0.0026, -0.0015, 0.0081),
        (0.534684, 0.001),
        (0.81958, 0.002),
    ),
    "two_link_planar_estimated": (
        (0.0286, 0.01624, -0.00045, 0.004923),
        (0.634384, 0.01196),
        (0.91748, 0.044647),
    ),
}
NAMES = sorted(PAPER)


def eq51_M(p, q):
    p1, p2, p3, p4 = p
    c, s = np.cos(q[1]), np.sin(q[1])
    m11 = p1 + p2 + 2 * p3 * c - 2 * p4 * s
    m12 = p2 + p3 * c - p4 * s
    return np.array([[m11, m12], [m12, p2]])


def eq51_Cv(p, q, v):
    _, _, p3, p4 = p
    b = p3 * np.sin(q[1]) + p4 * np.cos(q[1])
    C = np.array([[-2 * b * v[1], -b * v[1]], [b * v[0], 0.0]])
    return C @ v


def load(name):
    model = pin.buildModelFromUrdf(str(ROBOTS / f"{name}.urdf"))
    return model, model.createData()


@pytest.mark.parametrize("name", NAMES)
def test_model_structure(name):
    model, _ = load(name)
    assert model.name == name
    assert model.nq == model.nv == 2
    assert list(model.names)[1:] == ["joint1", "joint2"]
    assert model.existFrame("tool")
    np.testing.assert_allclose(model.effortLimit, [20.0, 20.0])
    np.testing.assert_allclose(model.velocityLimit, [20.0, 20.0])
    np.testing.assert_allclose(model.lowerPositionLimit, [-3.14159, -3.14159])
    np.testing.assert_allclose(model.upperPositionLimit, [3.14159, 3.14159])


@pytest.mark.parametrize("name", NAMES)
def test_tool_frame_at_tip(name):
    model, data = load(name)
    q = np.array([0.4, -1.1])
    pin.framesForwardKinematics(model, data, q)
    tip = data.oMf[model.getFrameId("tool")].translation
    l1, l2 = 0.185, 0.170
    expected = [l1 * np.cos(q[0]) + l2 * np.cos(q.sum()), l1 * np.sin(q[0]) + l2 * np.sin(q.sum())]
    np.testing.assert_allclose(tip[:2], expected, atol=1e-14)
    assert abs(tip[2]) < 1e-14


@pytest.mark.parametrize("name", NAMES)
def test_dynamics_equal_eq51(name):
    p = PAPER[name][0]
    model, data = load(name)
    rng = np.random.default_rng(20130551)
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.uniform(-10.0, 10.0, 2)
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(M, eq51_M(p, q), rtol=0, atol=1e-10)
        Cv = pin.rnea(model, data, q, v, np.zeros(2))
        np.testing.assert_allclose(Cv, eq51_Cv(p, q, v), rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", NAMES)
def test_gravity_is_zero(name):
    model, data = load(name)
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, 2)
        g = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(g, np.zeros(2), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_friction_matches_paper(name):
    _, fv, fc = PAPER[name]
    model, _ = load(name)
    np.testing.assert_array_equal(model.damping, np.array(fv))
    np.testing.assert_array_equal(model.friction, np.array(fc))


@pytest.mark.parametrize("name", NAMES)
def test_inertias_physically_consistent(name):
    model, _ = load(name)
    assert len(model.inertias) == 3  # universe (welded base) + two links
    for inertia in model.inertias:
        assert inertia.mass > 0.0
        Ic = np.asarray(inertia.inertia)  # rotational inertia about the COM
        np.testing.assert_allclose(Ic, Ic.T, rtol=0, atol=0)
        eig = np.linalg.eigvalsh(Ic)
        assert np.all(eig > 0.0)
        a, b, c = eig
        assert a + b >= c and b + c >= a and a + c >= b  # triangle inequality


def test_generator_reproduces_committed_files(tmp_path):
    subprocess.run([sys.executable, str(GENERATOR), "--out", str(tmp_path)], check=True)
    for name in NAMES:
        generated = (tmp_path / f"{name}.urdf").read_bytes()
        committed = (ROBOTS / f"{name}.urdf").read_bytes()
        assert generated == committed, f"{name}.urdf differs from the generator's output"
