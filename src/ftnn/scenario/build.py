"""Turn a :class:`~ftnn.scenario.record.Scenario` into objects (robot, nominal model, plant,
controller, reference, q(0)) and run it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers import Controller, make_controller
from ..disturbances import make_disturbance
from ..errors import SimulationDiverged
from ..friction import Friction
from ..plant import Plant
from ..robot import Robot, load_nominal_urdf, load_robot
from ..simulation import SimulationResult, simulate
from ..trajectories import Trajectory, make_reference
from ..uncertainty import perturb
from ..validation import per_joint, strict_keywords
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
                       strict=s.strict_urdf)
    nv = robot.nv
    if s.nominal_urdf is None:
        nominal = perturb(robot.model, s.perturb, s.seed)
    else:  # a second URDF, perturbed further only when asked (a sweep's levels on top of it)
        nominal = load_nominal_urdf(robot, s.nominal_urdf)
        if s.perturb:
            nominal = perturb(nominal, s.perturb, s.seed)
    friction = plant_friction(s, robot)
    dist = {k: v for k, v in s.disturbance.items() if k != "type"}
    plant = Plant(
        robot.model,
        friction=friction,
        disturbance=make_disturbance(spec_type("disturbance", s.disturbance), nv, s.seed, **dist),
        effort_limit=robot.effort_limit if s.saturate else None,
        joint_names=robot.joint_names,
    )
    nominal_friction = {"none": None, "true": friction,
                        "nominal_urdf": Friction.from_model(nominal)}[s.nominal_friction]
    controller = make_controller(s.controller, nominal, friction=nominal_friction,
                                 control_dt=s.control_dt, bandwidth=s.bandwidth,
                                 effort_limit=robot.effort_limit if s.saturate else None,
                                 **dict(s.controller_params))
    ref = {k: v for k, v in s.reference.items() if k != "type"}
    reference = make_reference(spec_type("reference", s.reference), robot.home(),
                               robot.joint_range(), **ref)
    qd0, vd0, _ = reference.evaluate(0.0)
    offset = np.broadcast_to(np.asarray(s.initial_offset, float), (nv,))
    q0 = robot.configuration(qd0 + offset)
    if isinstance(s.initial_velocity, str):  # "reference", checked by Scenario
        v0 = np.array(vd0, dtype=float)
    else:
        v0 = per_joint("initial_velocity", s.initial_velocity, nv).copy()
    return Setup(s, robot, nominal, plant, controller, reference, q0, v0)


def run(scenario: Scenario) -> SimulationResult:
    """Build and simulate a scenario (raises :class:`ftnn.errors.SimulationDiverged` on blow-up)."""
    return simulate_setup(build(scenario))


def provenance(setup: Setup) -> dict[str, Any]:
    """What a saved run needs to rebuild its robot and scene (JSON values).

    ``robot_source`` (the name, or the URDF's absolute path), ``lock``, ``lock_grippers``,
    ``strict_urdf`` (as :func:`ftnn.robot.load_robot` takes them), ``locked_joints``
    (name → position), ``controller``, and ``scenario``: a one-line summary for captions.
    """
    s = setup.scenario
    source = str(Path(s.robot).resolve()) if Path(s.robot).suffix == ".urdf" else s.robot
    parts = [f"perturb {s.perturb:g}", f"friction {s.friction}",
             f"disturbance {spec_type('disturbance', s.disturbance)}"]
    if spec_type("reference", s.reference) != "default":
        parts.append(f"reference {spec_type('reference', s.reference)}")
    return {"robot_source": source, "lock": list(s.lock), "lock_grippers": s.lock_grippers,
            "strict_urdf": s.strict_urdf, "locked_joints": dict(setup.robot.locked_joints),
            "controller": s.controller, "scenario": ", ".join(parts)}


def simulate_setup(setup: Setup,
                   progress: Callable[[int, int], None] | None = None) -> SimulationResult:
    """Simulate an already built :class:`Setup`; the result carries its :func:`provenance`.

    ``progress`` is passed to :func:`ftnn.simulation.simulate`. A diverged run's partial result
    (``SimulationDiverged.result``) carries it too.
    """
    s = setup.scenario
    origin = provenance(setup)
    try:
        result = simulate(setup.plant, setup.controller, setup.reference, s.duration,
                          control_dt=s.control_dt, physics_dt=s.physics_dt, q0=setup.q0,
                          v0=setup.v0, robot_name=setup.robot.name, sensors=s.sensor_model(),
                          effort_limit=setup.robot.effort_limit, progress=progress)
    except SimulationDiverged as exc:
        if exc.result is not None:
            exc.result = replace(exc.result, provenance=origin)
        raise
    return replace(result, provenance=origin)
