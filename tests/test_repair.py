"""ftnn.robot.repair: the nearest physical inertia tensor, and the tolerance bands of the policy."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_urdf_check import joint, link, robot

from ftnn.errors import UrdfError
from ftnn.robot import (
    INERTIA_REPAIR_RTOL,
    INERTIA_RTOL,
    inertia_violation,
    inspect_urdf,
    nearest_physical_inertia,
    project_moments,
)

moment = st.floats(-1.0, 1.0, allow_nan=False)
triples = st.tuples(moment, moment, moment)


def physical(lam, tol=1e-12, scale=None):
    """Triangle inequalities up to rounding (relative to ``scale``, default the largest |λ|)."""
    lam = np.sort(np.asarray(lam))
    scale = max(abs(lam).max(), 1e-300) if scale is None else scale
    return lam[0] >= -tol * scale and lam[0] + lam[1] >= lam[2] - tol * scale


def rotation(angles):
    a, b, c = angles
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rx = np.array([[1, 0, 0], [0, np.cos(c), -np.sin(c)], [0, np.sin(c), np.cos(c)]])
    return rz @ ry @ rx


def test_violation_measure():
    assert inertia_violation([0.0, 0.0, 0.0]) == 0.0
    assert inertia_violation([1.0, 2.0, 3.0]) == 0.0  # a lamina: on the boundary
    assert inertia_violation([1.0, 1.0, 3.0]) == pytest.approx(1 / 3)
    assert inertia_violation([-1e-6, 0.004, 0.004]) == pytest.approx(2.5e-4)


def test_physical_moments_unchanged_and_known_projections():
    np.testing.assert_array_equal(project_moments([1.0, 2.0, 2.5]), [1.0, 2.0, 2.5])
    # One active face (a + b >= c): move along its normal (1, 1, -1) by the deficit / 3.
    np.testing.assert_allclose(project_moments([1.0, 1.0, 2.3]), [1.1, 1.1, 2.2])
    # A thin rod printed with a negative moment: only that moment moves, to exactly 0.
    assert list(project_moments([-2e-6, 0.004, 0.004])) == [0.0, 0.004, 0.004]
    # Everything negative: the nearest physical tensor is the zero one.
    np.testing.assert_array_equal(project_moments([-1.0, -1.0, -1.0]), [0.0, 0.0, 0.0])


@settings(max_examples=300, deadline=None)
@given(triples, triples)
def test_projection_is_physical_and_nearest(lam, other):
    p = project_moments(lam)
    assert physical(p, scale=max(abs(np.asarray(lam)).max(), 1e-300))
    mu = project_moments(other)  # an arbitrary physical point
    assert np.linalg.norm(np.asarray(lam) - p) <= np.linalg.norm(np.asarray(lam) - mu) + 1e-12
    np.testing.assert_allclose(project_moments(p), p, atol=1e-12)  # idempotent


@settings(max_examples=200, deadline=None)
@given(triples, st.tuples(*[st.floats(-3.2, 3.2)] * 3), triples,
       st.tuples(*[st.floats(-3.2, 3.2)] * 3))
def test_tensor_projection_keeps_axes_and_is_nearest_in_frobenius(lam, angles, other, angles2):
    r = rotation(angles)
    tensor = r @ np.diag(lam) @ r.T
    fixed = nearest_physical_inertia(tensor)
    assert physical(np.linalg.eigvalsh(fixed), tol=1e-9, scale=max(abs(np.asarray(lam)).max(), 1e-300))
    np.testing.assert_allclose(fixed @ tensor, tensor @ fixed, atol=1e-12)  # same eigenvectors
    r2 = rotation(angles2)
    candidate = r2 @ np.diag(project_moments(other)) @ r2.T  # any physical tensor
    assert np.linalg.norm(tensor - fixed) <= np.linalg.norm(tensor - candidate) + 1e-9


def _one_link(tmp_path, ixx, iyy, izz):
    inertial = (f'<inertial><mass value="1"/><inertia ixx="{ixx!r}" ixy="0" ixz="0" '
                f'iyy="{iyy!r}" iyz="0" izz="{izz!r}"/></inertial>')
    p = tmp_path / "band.urdf"
    p.write_text(robot(link("base"), link("l1", inertial), joint("j1", "base", "l1")))
    return p


@pytest.mark.parametrize("violation, outcome", [
    (0.5 * INERTIA_RTOL, "unchanged"),
    (2.0 * INERTIA_RTOL, "repaired"),
    (0.99 * INERTIA_REPAIR_RTOL, "repaired"),
    (1.01 * INERTIA_REPAIR_RTOL, "refused"),
])
def test_tolerance_bands(tmp_path, violation, outcome):
    a, b = 0.01, 0.02
    p = _one_link(tmp_path, a, b, (a + b) / (1 - violation))
    if outcome == "refused":
        with pytest.raises(UrdfError, match="beyond the 1 % repaired at load"):
            inspect_urdf(p)
        return
    repairs = inspect_urdf(p).repairs
    assert len(repairs) == (outcome == "repaired")
    if repairs:
        assert physical(repairs[0].after)
        with pytest.raises(UrdfError, match="strict loading refuses it"):
            inspect_urdf(p, strict=True)
    else:
        inspect_urdf(p, strict=True)
