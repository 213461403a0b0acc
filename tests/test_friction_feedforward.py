"""FTC/NNFTC's friction feed-forward on the reference velocity (issue 30).

The fixture is a two-joint horizontal chain written here, whose URDF damping (300 N·m·s/rad) and
Coulomb friction (8 N·m) dwarf its inertia (M_ii ≈ 3e-3 and 1e-3 kg·m²): ``fv dt/m`` is 90 and
290 at 1 ms, so each joint is a velocity source, ``q̇ ≈ (τ − fc sgn q̇)/fv`` within a period, the
regime of the Allegro hand's fingers. Its links are heavy enough that the plant's 1 ms step
stays accurate (``h² fc/(2m)`` ≤ 4e-3 rad per step; the same runs at a 10 µs physics step agree).

Measured before the feed-forward (the law of commit 699e537, default gains, the scenario below):
NNFTC's worst RMS error after 1 s was 1.38e-2 rad (above the issue's 1e-2), FTC's 0.116 rad;
with it, 5.7e-6 and 5.8e-6 rad. ``friction_feedforward=False`` gives the old numbers exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from ftnn.scenario import Scenario, build, simulate_setup

LINK = """  <link name="l{i}">
    <inertial><origin xyz="0.05 0 0"/><mass value="{mass}"/>
      <inertia ixx="6e-4" iyy="6e-4" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>"""
JOINT = """  <joint name="j{i}" type="revolute">
    <parent link="l{p}"/><child link="l{i}"/>
    <origin xyz="{x} 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="100" velocity="5"/>
    <dynamics damping="300" friction="8"/>
  </joint>"""


@pytest.fixture(scope="module")
def damped_chain(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The URDF path of the friction-dominated two-joint chain (module docstring)."""
    parts = [LINK.format(i=i, mass=1.0 if i == 0 else 0.05) for i in range(3)]
    parts += [JOINT.format(i=i, p=i - 1, x=0.0 if i == 1 else 0.1) for i in (1, 2)]
    path = tmp_path_factory.mktemp("urdf") / "damped_chain.urdf"
    path.write_text('<?xml version="1.0"?>\n<robot name="damped_chain">\n'
                    + "\n".join(parts) + "\n</robot>\n")
    return str(path)


def worst_rms(robot: str, controller: str, **params: object) -> float:
    """The worst joint's RMS error after 1 s of a 2 s run: 30 % inertia error (seed 0), the
    URDF's friction, default gains [rad].
    """
    s = Scenario(robot=robot, controller=controller, duration=2.0, perturb=0.3, seed=0,
                 friction="urdf", controller_params=params)
    result = simulate_setup(build(s))
    after = result.t >= 1.0
    return float(np.max(np.sqrt(np.mean(result.error[after] ** 2, axis=0))))


@pytest.mark.parametrize("controller", ["nnftc", "ftc"])
def test_tracks_a_friction_dominated_chain(damped_chain: str, controller: str) -> None:
    """Default gains track below 1e-2 rad (NNFTC was at 1.38e-2, FTC at 0.116 before)."""
    assert worst_rms(damped_chain, controller) < 1e-3


# the old law commands 110 N·m on the 100 N·m joint j1 for 77 ms (the plant applies it unclipped)
@pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")
def test_without_the_feedforward_the_chain_is_not_tracked(damped_chain: str) -> None:
    """``friction_feedforward=False`` (the paper's law) is the law before: NNFTC misses 1e-2
    rad (1.38e-2), FTC stays stuck (0.116 rad).
    """
    assert worst_rms(damped_chain, "nnftc", friction_feedforward=False) > 1e-2
    assert worst_rms(damped_chain, "ftc", friction_feedforward=False) > 5e-2


def test_feedforward_is_the_nominal_friction_on_the_reference_velocity(damped_chain: str) -> None:
    """τ_f = fv q̇r + fc sgn(q̇d), q̇r = q̇d − K1 Sig(e)^α; K3 drops the fed-forward Coulomb share."""
    from ftnn.references.trajectories import TrajectoryPoint

    s = Scenario(robot=damped_chain, controller="ftc", duration=0.1, friction="urdf")
    c = build(s).controller
    assert np.allclose(c.ff_viscous, 300.0) and np.allclose(c.ff_coulomb, 8.0)
    assert np.allclose(c.k3, c.bandwidth**2 * 1e-3)  # ω² e_s, not fc/m
    q = np.array([0.1, -0.2])
    ref = TrajectoryPoint(np.array([0.1 + 2e-3, -0.2 - 5e-4]), np.array([0.3, -1e-3]),
                          np.zeros(2))
    c.compute(0.0, q, np.zeros(2), ref)
    e = q - ref.q
    vr = ref.v - c.k1 * np.sign(e) * np.abs(e) ** c.alpha
    assert np.allclose(c.diagnostics()["tau_f"], 300.0 * vr + 8.0 * np.sign(ref.v))
    off = build(s.replace(controller_params={"friction_feedforward": False})).controller
    assert np.allclose(off.ff_viscous, 0.0) and np.allclose(off.k3, 8.0 / off.inertia)


@pytest.mark.parametrize("controller", ["computed-torque", "fidc", "slotine-li"])
def test_the_baselines_feed_the_same_nominal_friction_forward(damped_chain: str,
                                                              controller: str) -> None:
    """Every law that has a model term knows the same nominal friction: computed torque and FIDC
    add ``fv q̇d + fc sgn(q̇d)``, Slotine–Li ``fv q̇r + fc sgn(q̇d)`` (q̇r = q̇d − Λ e), to the
    torque they command without it; a friction model F0 given to the controller
    (``nominal_friction``) is compensated on the measured q̇ instead, never both."""
    from ftnn.references.trajectories import TrajectoryPoint

    q, v = np.array([0.1, -0.2]), np.array([0.05, 0.2])
    ref = TrajectoryPoint(np.array([0.1 + 2e-3, -0.2 - 5e-4]), np.array([0.3, -1e-3]),
                          np.array([1.0, -2.0]))

    def torque(**keys: object) -> tuple[np.ndarray, object]:
        s = Scenario(robot=damped_chain, controller=controller, duration=0.1, friction="urdf",
                     **keys)  # type: ignore[arg-type]
        c = build(s).controller
        c.reset()
        return c.compute(0.0, q, v, ref), c

    on, c = torque()
    off, _ = torque(controller_params={"friction_feedforward": False})
    vr = ref.v - c.lam * (q - ref.q) if controller == "slotine-li" else ref.v
    np.testing.assert_allclose(on - off, 300.0 * vr + 8.0 * np.sign(ref.v), rtol=1e-12)
    given, g = torque(nominal_friction="true")
    assert g.feedforward is None
    np.testing.assert_allclose(given - off, 300.0 * v + 8.0 * np.sign(v), rtol=1e-12)
