"""Turn a :class:`~ftnn.scenario.record.Scenario` into objects (robot, nominal model, plant,
controller, reference, q(0)) and run it.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers import CONTROLLERS, Controller, tuning
from ..controllers.tuning import sampled_loop_warning
from ..errors import (
    EffortLimitWarning,
    ParameterError,
    SampledLoopWarning,
    SimulationDiverged,
    SimulationInterrupted,
    user_stacklevel,
)
from ..model.friction import Friction
from ..model.uncertainty import perturb
from ..model.units import coordinate_units
from ..plants import DEFAULT_PLANT, PLANTS, Plant
from ..plants.disturbances import DISTURBANCES
from ..plants.effort import warn_unclipped
from ..references.blend import Blend
from ..references.task_metrics import with_task_trace
from ..references.trajectories import REFERENCES, Trajectory
from ..registry import BuildContext
from ..robot import Robot, load_nominal_urdf, load_robot
from ..simulation import SimulationResult, log_fits, simulate
from ..validation import per_joint, strict_keywords
from .defaults import blend_offset_limit, deliverable_bandwidth, performable_blend, plant_gain
from .record import Scenario, spec_type


@strict_keywords
@dataclass(frozen=True, eq=False)
class Setup:
    """The objects a scenario builds: robot, nominal model, plant, controller, reference, q0, v0."""

    scenario: Scenario
    robot: Robot
    nominal_model: pin.Model
    plant: Plant
    controller: Controller
    reference: Trajectory
    q0: np.ndarray
    v0: np.ndarray
    #: What the header says about the defaults chosen for this robot (a lowered bandwidth).
    notes: tuple[str, ...] = ()


def plant_friction(scenario: Scenario, robot: Robot) -> Friction:
    """The plant's friction: the URDF's, none, or explicit (a part left None stays the URDF's)."""
    s = scenario
    if s.friction == "none":
        return Friction.create(robot.nv)
    urdf = Friction.from_model(robot.model)
    if s.friction == "urdf":
        return urdf
    return Friction.create(robot.nv, urdf.viscous if s.viscous is None else s.viscous,
                           urdf.coulomb if s.coulomb is None else s.coulomb)


def build(scenario: Scenario) -> Setup:
    """Load the robot and make the nominal model, plant, controller and reference."""
    s = scenario
    robot = load_robot(s.robot, lock=s.lock, lock_grippers=s.lock_grippers,
                       strict=s.strict_urdf, repair_inertia=s.repair_inertia,
                       xacro_args=s.xacro_args, inertia_from_geometry=s.inertia_from_geometry,
                       package_dirs=s.package_dirs)
    nv = robot.nv
    if s.nominal_urdf is None:
        nominal = perturb(robot.model, s.perturb, s.seed)
    else:  # a second URDF, perturbed further only when asked (a sweep's levels on top of it)
        nominal = load_nominal_urdf(robot, s.nominal_urdf)
        if s.perturb:
            nominal = perturb(nominal, s.perturb, s.seed)
    friction = plant_friction(s, robot)
    if s.nominal_urdf is None and s.friction != "urdf":
        # friction = none/explicit changes the robot, and so the nominal model made from it: its
        # <dynamics> values (from which FTC's and NNFTC's default δ and Γ follow) are the
        # plant's, not a damping the URDF claims and the plant does not have
        nominal.damping, nominal.friction = friction.viscous.copy(), friction.coulomb.copy()
    limit = robot.effort_limit if s.saturate else None
    if s.saturate:  # a joint the URDF gives no effort limit is not clipped: said once, here
        warn_unclipped(robot.effort_limit, robot.joint_names)
    ctx = BuildContext.of_robot(robot, seed=s.seed, control_dt=s.control_dt,
                                physics_dt=s.physics_dt, duration=s.duration,
                                beyond_limits=s.beyond_limits,
                                plant_friction=friction)  # the default reference carries it
    check_joint_counts(s, robot)
    reference = REFERENCES.make(spec_type("reference", s.reference), ctx, **_keys(s.reference))
    disturbance = DISTURBANCES.make(spec_type("disturbance", s.disturbance), ctx,
                                    **_keys(s.disturbance))
    ctx = ctx.with_(plant_friction=friction, disturbance=disturbance, effort_limit=limit,
                    position_limits=s.position_limits)
    plant = PLANTS.make(s.plant, ctx)
    nominal_friction = {"none": None, "true": friction,
                        "nominal_urdf": Friction.from_model(nominal)}[s.nominal_friction]
    # what the default reference changed for the robot, after the weight it cannot hold (if so)
    weight = getattr(reference, "weight", "")
    notes = [n for n in (weight, getattr(reference, "note", "")) if n]
    if weight:  # said before the run starts, not only in the header printed after it
        warnings.warn(f"{robot.name}: {weight.removeprefix('note: ')}", EffortLimitWarning,
                      stacklevel=user_stacklevel())
    qd0, vd0, _ = reference.evaluate(0.0)
    offset = per_joint("initial_offset", s.start_offset(), nv)
    if s.initial_offset is None:  # the default stays inside a short range (q(0) within limits)
        width = robot.joint_range()
        offset = np.where(width > 0, np.minimum(offset, width / 4.0), offset)
        if s.blend_time() > 0:  # and a blend covers it within a share of the velocity limit
            offset = np.minimum(offset, blend_offset_limit(robot, s.blend_time()))
    start = qd0 + offset
    q0 = robot.configuration(start)
    if isinstance(s.initial_velocity, str):  # "reference", checked by Scenario
        v0 = np.array(vd0, dtype=float)
    else:
        v0 = per_joint("initial_velocity", s.initial_velocity, nv).copy()
    if s.blend_time() > 0 and (np.any(offset != 0) or np.any(v0 != vd0)):
        path = reference
        reference = Blend(path=path, q0=start, v0=v0, duration=s.blend_time())
        if s.blend is None:  # the default blend, lengthened where the actuators need it
            reference, said = performable_blend(robot, reference, s.duration, s.control_dt,
                                                shrink_offset=s.initial_offset is None,
                                                friction=friction)
            notes += said
            start = reference.q0  # where the robot starts (a default offset it may have halved)
            q0 = robot.configuration(start)
    bandwidth = s.bandwidth
    if bandwidth is None:
        bandwidth, said = deliverable_bandwidth(s, robot, nominal, reference, start, v0)
        notes += said
    sampled = sampled_loop_warning(bandwidth or tuning.default_bandwidth(s.control_dt),
                                   s.control_dt, plant_gain(robot, nominal))
    if sampled:
        warnings.warn(sampled, SampledLoopWarning, stacklevel=user_stacklevel())
    ctx = ctx.with_(nominal_model=nominal, nominal_friction=nominal_friction,
                    bandwidth=bandwidth)
    controller = CONTROLLERS.make(s.controller, ctx, **dict(s.controller_params))
    return Setup(s, robot, nominal, plant, controller, reference, q0, v0, tuple(notes))


#: ftnn's own types whose every list-valued key has one value per joint.
_PER_JOINT_LISTS = {"reference": ("default", "sinusoid", "quintic"),
                    "disturbance": ("sine", "step", "noise")}


def check_joint_counts(scenario: Scenario, robot: Robot) -> None:
    """Refuse a list-valued key of the demonstration reference or the disturbance whose length
    is not the robot's joint count, naming where it was given, the key and the joints (e.g.
    ``s.toml: reference.goal has 3 values; panda has 7 joints (panda_joint1..panda_joint7)``).
    A waypoints reference's ``positions`` rows are checked the same way (``s.toml:
    reference.positions row 1 of 2 has 3 values; ...``). The other user references (file, task
    space) and types registered by a user check their own keys.
    """
    names = robot.joint_names
    joints = f"{names[0]}..{names[-1]}" if len(names) > 2 else ", ".join(names)
    for table, spec in (("disturbance", scenario.disturbance), ("reference", scenario.reference)):
        if spec_type(table, spec) not in _PER_JOINT_LISTS[table]:
            continue  # a type registered by a user checks its own keys
        for key, value in spec.items():
            count = np.shape(value)[0] if np.ndim(value) == 1 else robot.nv
            if count != robot.nv:
                raise ParameterError(
                    f"{_where(scenario, f'{table}.{key}')} has {count} value"
                    f"{'s' if count != 1 else ''}; {robot.name} has {robot.nv} joint"
                    f"{'s' if robot.nv != 1 else ''} ({joints}): give one value per joint, or "
                    "one number for all")
    positions = scenario.reference.get("positions")
    if spec_type("reference", scenario.reference) == "waypoints" and isinstance(
            positions, (list, tuple)) and robot.nv > 1:  # one row of joint values per waypoint
        for i, values in enumerate(positions, 1):
            count = len(values) if isinstance(values, (list, tuple)) else 1
            if count != robot.nv:
                raise ParameterError(
                    f"{_where(scenario, 'reference.positions')} row {i} of {len(positions)} "
                    f"has {count} value{'s' if count != 1 else ''}; {robot.name} has "
                    f"{robot.nv} joints ({joints}): give each waypoint one value per joint")


def _where(scenario: Scenario, path: str) -> str:
    """Where the scenario key ``path`` (``"reference.goal"``) was given, for a message:
    ``"s.toml: reference.goal"``, ``"reference.goal (--goal)"``, or the path alone.
    """
    origin = scenario.origin(path)
    return (f"{path} ({origin})" if origin.startswith("--")
            else f"{origin}: {path}" if origin else path)


def _keys(spec: Any) -> dict[str, Any]:
    """A registry table's keys (all but its ``type``)."""
    return {k: v for k, v in spec.items() if k != "type"}


def run(scenario: Scenario) -> SimulationResult:
    """Build and simulate a scenario (raises :class:`ftnn.errors.SimulationDiverged` on blow-up)."""
    return simulate_setup(build(scenario))


def provenance(setup: Setup) -> dict[str, Any]:
    """What a saved run needs to rebuild its robot and scene (JSON values).

    ``robot_source`` (the name, or the URDF's absolute path), ``lock``, ``lock_grippers``,
    ``strict_urdf``, ``repair_inertia``, ``xacro_args``, ``inertia_from_geometry`` (as
    :func:`ftnn.robot.load_robot` takes them),
    ``locked_joints``
    (name → position), ``controller``, ``scenario``: a one-line summary for captions, and
    ``joint_units``: each joint coordinate's unit, rad or m (:func:`ftnn.model.units.coordinate_units`).
    """
    s = setup.scenario
    source = str(setup.robot.urdf_path) if setup.robot.urdf_path.name.endswith(
        (".urdf", ".xacro", ".xml")) and Path(s.robot).exists() else s.robot
    parts = [f"perturb {s.perturb:g}", f"friction {s.friction}",
             f"disturbance {spec_type('disturbance', s.disturbance)}"]
    if spec_type("reference", s.reference) != "default":
        parts.append(f"reference {spec_type('reference', s.reference)}")
    if s.plant != DEFAULT_PLANT:
        parts.append(f"plant {s.plant}")
    if s.position_limits != "warn":
        parts.append(f"position limits {s.position_limits}")
    if s.beyond_limits:
        parts.append("reference beyond the joint limits")
    return {"robot_source": source, "lock": list(s.lock), "lock_grippers": s.lock_grippers,
            "strict_urdf": s.strict_urdf, "locked_joints": dict(setup.robot.locked_joints),
            "controller": s.controller, "plant": s.plant, "scenario": ", ".join(parts),
            "repair_inertia": s.repair_inertia, "xacro_args": dict(s.xacro_args),
            "inertia_from_geometry": s.inertia_from_geometry,
            "package_dirs": list(s.package_dirs),
            "joint_units": list(coordinate_units(setup.robot.model)), **saved_urdfs(setup)}


def saved_urdfs(setup: Setup) -> dict[str, Any]:
    """The URDF texts a saved run carries, so that it replays after its files moved:
    ``urdf_text`` (the robot's: xacro's output for a xacro file), ``nominal_urdf_text`` (the
    second URDF's, when the nominal model came from one), and how the nominal was perturbed
    (``perturb``, ``seed``). A file that can no longer be read is left out (the run then
    replays from its ``robot_source``, as before).
    """
    from ..robot.sources import resolve

    s = setup.scenario
    out: dict[str, Any] = {"perturb": s.perturb, "seed": s.seed}
    paths = {}
    try:
        out["urdf_text"] = setup.robot.saved_text
    except (OSError, UnicodeDecodeError):
        pass
    if s.nominal_urdf is not None:
        paths["nominal_urdf_text"] = resolve(s.nominal_urdf)[1]
    for key, path in paths.items():
        try:
            out[key] = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            pass
    return out


def simulate_setup(setup: Setup,
                   progress: Callable[[int, int], None] | None = None, *,
                   stop: Callable[[], bool] | None = None,
                   save: str | os.PathLike | None = None,
                   stream: bool | None = None) -> SimulationResult:
    """Simulate an already built :class:`Setup`; the result carries its :func:`provenance`.

    ``progress`` and ``stop`` are passed to :func:`ftnn.simulation.simulate`. A diverged or
    interrupted run's partial result (``SimulationDiverged.result``,
    ``SimulationInterrupted.result``) carries it too. ``save``: write the result to this
    ``.npz`` (a diverged or interrupted run's too); streamed as the run goes (``simulate``'s
    ``stream``) when ``stream`` is True, or when it is None (default) and the run's log would
    not fit in memory (:func:`ftnn.simulation.log_fits`).
    """
    s = setup.scenario
    origin = provenance(setup)
    sensors = s.sensor_model()
    if save is not None and stream is None:
        n = int(round(s.duration / s.control_dt)) + 1
        stream = not log_fits(n, setup.plant.nq, setup.plant.nv,
                              sensors is not None and not sensors.exact, s.log_every)
    to = save if save is not None and stream else None
    try:
        result = simulate(setup.plant, setup.controller, setup.reference, s.duration,
                          control_dt=s.control_dt, physics_dt=s.physics_dt, q0=setup.q0,
                          v0=setup.v0, robot_name=setup.robot.name, sensors=sensors,
                          progress=progress, beyond_limits=s.beyond_limits,
                          log_every=s.log_every, stream=to, provenance=origin,
                          stop=stop)  # effort limits: the plant model's URDF ones
    except (SimulationDiverged, SimulationInterrupted) as exc:
        if exc.result is not None and save is not None and to is None:
            exc.result.save(save)
        raise
    result = with_task_trace(result, setup.reference, setup.robot.model)
    if save is not None and (to is None or result.diagnostics.keys() - _saved(to)):
        result.save(save)  # in memory, or streamed without the task trace added here
    return result


def _saved(path: str | os.PathLike) -> set[str]:
    """The diagnostics a saved run's file holds."""
    import zipfile

    with zipfile.ZipFile(path) as zf:
        return {n[5:-4] for n in zf.namelist() if n.startswith("diag_")}


