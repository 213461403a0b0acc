"""The defaults a scenario picks for its robot: the bandwidth its actuators can deliver.

The tuning rule's bandwidth ``ω = 0.1/dt`` (:mod:`ftnn.controllers.tuning`) knows the control
period, not the actuators. Before the controller is built, :func:`deliverable_bandwidth` checks
the start against the URDF effort limits: the reference's own feedforward on the nominal model,
plus the linear loop's answer to the initial error (none after a blended start, which begins at
the robot's state). Where that passes a limit at the rule's ω the default bandwidth is lowered to
the largest one the joints can take, and the run's header says so (docs/tuning.md, "Defaults a
robot can perform"). A bandwidth given explicitly is never changed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..controllers import tuning
from ..model.friction import Friction
from ..references.blend import Blend
from ..references.demonstration import peak_torque
from ..references.trajectories import Trajectory
from ..robot import Robot
from .record import Scenario

#: Instants at which the reference's feedforward is evaluated (at most; one per control period).
FEEDFORWARD_SAMPLES = 2001


def feedforward_peak(nominal: pin.Model, robot: Robot, reference: Trajectory,
                     duration: float, control_dt: float,
                     friction: Friction | None = None) -> np.ndarray:
    """``max_t |M0 q̈d + C0 q̇d + G0 + F(q̇d)|`` (nv,) [N·m] along ``reference`` over
    ``[0, duration]``; ``F``: the friction the laws feed forward (``fv q̇d + fc sgn q̇d``; None:
    rigid body only).
    """
    n = int(min(FEEDFORWARD_SAMPLES, max(2, duration / control_dt + 1)))
    return peak_torque(nominal, robot, *reference.sample(np.linspace(0.0, duration, n)), friction)


def deliverable_bandwidth(scenario: Scenario, robot: Robot, nominal: pin.Model,
                          reference: Trajectory, start: np.ndarray, v0: np.ndarray,
                          ) -> tuple[float | None, list[str]]:
    """The default bandwidth for this robot and start, and the header's notes about it.

    ``(None, [])`` when the rule's ω fits (the controllers then take it from the control
    period); a lowered ω with one note naming the joint that set it; the rule's ω with a note
    when the reference's feedforward alone passes a limit (no bandwidth helps: lower the
    reference, or clip with ``--saturate``).
    """
    limit = np.array(robot.effort_limit, dtype=float)
    if not np.any(np.isfinite(limit) & (limit > 0)):
        return None, []
    omega = tuning.default_bandwidth(scenario.control_dt)
    ff = feedforward_peak(nominal, robot, reference, scenario.duration, scenario.control_dt,
                          Friction.from_model(nominal))  # what the laws feed forward
    names = robot.joint_names
    over = tuning.feedforward_excess(ff, limit)
    if over.size:
        said = ", ".join(f"{names[i]} {ff[i]:.4g} (limit {limit[i]:.4g})" for i in over)
        return None, [f"note: the reference's own feedforward on the nominal model (the "
                      f"controller's) passes the effort limit at {said} [N·m or N]: no bandwidth "
                      "keeps that part of the command within it (a smaller reference, or "
                      "--saturate to clip)"]
    qd0, vd0, _ = reference.evaluate(0.0)
    q0 = robot.configuration(start)
    m0 = pin.crba(nominal, nominal.createData(), q0)
    m0 = 0.5 * (m0 + m0.T)
    e0 = np.asarray(start, dtype=float) - qd0  # joint coordinates, as the start was made
    lowered, joint = tuning.effort_bandwidth(omega, ff, m0, e0, v0 - vd0, limit)
    if joint is None:
        return None, []
    lowered = tuning.round_down(lowered)
    return lowered, [f"bandwidth {lowered:g} rad/s, lowered from the rule's {omega:g}: the start "
                     f"{np.max(np.abs(e0)):.3g} off the reference at rest asks {names[joint]} for "
                     f"more than its {limit[joint]:.4g} limit at {omega:g} rad/s (--bandwidth "
                     f"{omega:g} keeps the rule's; docs/tuning.md)"]


#: The share of a joint's velocity limit the default start's blend may use (the default
#: reference's own peak velocity is at most 80 % of it: ftnn.references.trajectories).
BLEND_VELOCITY_SHARE = 0.2
#: The blend's largest rate of its weight, ``max |ẇ| T = 15/8`` (ftnn.references.blend).
BLEND_PEAK_RATE = 1.875


def blend_offset_limit(robot: Robot, blend: float) -> np.ndarray:
    """The largest default start offset (nv,) [rad or m] a blend of ``blend`` s covers at
    :data:`BLEND_VELOCITY_SHARE` of each joint's URDF velocity limit (inf where none): the
    TIAGo's torso lift (0.07 m/s) starts 3.7 mm off its path, not 87.5 mm.
    """
    vmax = np.array(robot.model.velocityLimit, dtype=float)
    limited = np.isfinite(vmax) & (vmax > 0) & (vmax < 1e10)
    return np.where(limited, BLEND_VELOCITY_SHARE * vmax * blend / BLEND_PEAK_RATE, np.inf)


#: The share of each URDF effort limit the default blend's feedforward may use, the longest
#: default blend [s], and how many times the default start offset may be halved after that.
BLEND_EFFORT_SHARE, LONGEST_BLEND, OFFSET_HALVINGS = 0.8, 4.0, 4


def performable_blend(robot: Robot, blend: Blend, duration: float, control_dt: float,
                      shrink_offset: bool = True,
                      friction: Friction | None = None) -> tuple[Blend, list[str]]:
    """The default blend, doubled (up to :data:`LONGEST_BLEND` s, and half the run) while its
    feedforward on the robot's model passes :data:`BLEND_EFFORT_SHARE` of an effort limit that
    its path's own feedforward leaves room for; if the longest still passes, its start offset
    ``q0 − p(0)`` halved (up to :data:`OFFSET_HALVINGS` times): a start off the path on a joint
    carrying a heavy body asks it for ``M_ii (q0 − p(0))_i · 5.77/T²`` at the blend's peak
    acceleration, which a longer blend lowers only as ``1/T²`` within the run's half. With a
    note when either was changed; the caller starts the robot at the returned blend's ``q0``
    (``shrink_offset`` False: an offset given explicitly, never changed). ``friction``: the
    plant's, which the laws feed forward on q̇d. A joint whose path alone passes the share (the
    Allegro's fingers, whose Coulomb friction alone takes 80 % of their limit) may not be asked
    more by the blend than by its path.
    """
    limit = np.array(robot.effort_limit, dtype=float)
    has = np.isfinite(limit) & (limit > 0)
    if not has.any():
        return blend, []
    share = BLEND_EFFORT_SHARE * np.where(has, limit, np.inf)
    path = feedforward_peak(robot.model, robot, blend.path, duration, control_dt, friction)
    # a joint its path alone overloads is said by deliverable_bandwidth; the blend adds nothing
    cap = np.where(path <= share, share, path * (1.0 + 1e-9))
    longest = min(LONGEST_BLEND, 0.5 * duration)

    def fits(b: Blend) -> bool:
        need = feedforward_peak(robot.model, robot, b, min(duration, 1.5 * b.duration),
                                control_dt, friction)
        return bool(np.all(need[has] <= cap[has]))

    out = blend
    while not fits(out) and 2 * out.duration <= longest:
        out = Blend(path=blend.path, q0=blend.q0, v0=blend.v0, duration=2 * out.duration)
    p0 = blend.path.evaluate(0.0)[0]
    halved = 0
    while shrink_offset and halved < OFFSET_HALVINGS and not fits(out):
        halved += 1
        out = Blend(path=blend.path, q0=p0 + (blend.q0 - p0) / 2**halved, v0=blend.v0,
                    duration=out.duration)
    notes = []
    if out.duration != blend.duration:
        notes.append(f"blend {out.duration:g} s, longer than the default {blend.duration:g} s, "
                     f"so that the start's own torque stays within {BLEND_EFFORT_SHARE:.0%} of "
                     "the URDF effort limits, or what the path itself asks where that is more "
                     "(--blend sets it)")
    if halved:
        notes.append(f"start offset × 1/{2**halved} (the largest "
                     f"{np.max(np.abs(out.q0 - p0)):.3g}), so that the blend's own torque stays "
                     f"within {BLEND_EFFORT_SHARE:.0%} of the URDF effort limits, or what the path "
                     "itself asks where that is more (--initial-offset sets it)")
    return out, notes


def plant_gain(robot: Robot, nominal: pin.Model) -> float:
    """:func:`ftnn.controllers.tuning.plant_gain` of the robot's model and the nominal one (1.0
    when their joints differ and it cannot be formed).
    """
    try:
        return tuning.plant_gain(robot.model, nominal)
    except (ValueError, RuntimeError, np.linalg.LinAlgError):
        return 1.0
