"""True plants behind one interface (:class:`Plant`), looked up by name in :data:`PLANTS`.

- :mod:`.base`: the interface, its batch form and :class:`Instant`;
- :class:`~ftnn.model.joint_space.JointSpace` (in :mod:`ftnn.model`): configurations and joint coordinates;
- :mod:`.pinocchio`: ftnn's own plant on Pinocchio (``plant = "pinocchio"``, the default);
- :mod:`.mujoco`: MuJoCo as the plant (``plant = "mujoco"``, the optional extra ``ftnn[mujoco]``).

A scenario's ``plant = "name"`` is built by ``PLANTS.make(name, ctx)`` from the build context
(the robot, the plant's friction and disturbance, the effort limits where it saturates).

Also here, what acts on the plant or reads it: :mod:`.disturbances`, :mod:`.sensors`,
:mod:`.effort` (limits said and clipped) and :mod:`.limits_check` (joint limits of references,
starts and the plant). May import: controllers (for types), references, model and below.
"""

from __future__ import annotations

from ..model.joint_space import JointSpace
from ..registry import BuildContext, Registry
from .base import BatchPlant, Instant, Plant, StackedPlants
from .limits_check import check_position_limits
from .mujoco import MujocoPlant
from .pinocchio import PinocchioBatch, PinocchioPlant

#: Registry: plant name → factory ``(ctx, **keys)``.
PLANTS: Registry[Plant] = Registry("plant")


@PLANTS.register("pinocchio", target=PinocchioPlant)
def _pinocchio(ctx: BuildContext) -> Plant:
    """Ftnn's own plant: the exact model, friction and τd, RK4 with implicit friction."""
    robot = ctx.require_robot("the pinocchio plant")
    return PinocchioPlant(robot.model, friction=ctx.plant_friction, disturbance=ctx.disturbance,
                          effort_limit=ctx.effort_limit, joint_names=robot.joint_names,
                          position_limits=check_position_limits(ctx.position_limits))


@PLANTS.register("mujoco", target=MujocoPlant)
def _mujoco(ctx: BuildContext) -> Plant:
    """MuJoCo (ftnn[mujoco]): a model built from the loaded robot, RK4 at the physics step; a
    robot loaded from MJCF without locked joints is simulated from its original file.
    """
    robot = ctx.require_robot("the mujoco plant")
    original = robot.report.source_format == "mjcf" and not robot.locked_joints
    return MujocoPlant(robot.model, friction=ctx.plant_friction, disturbance=ctx.disturbance,
                       effort_limit=ctx.effort_limit, joint_names=robot.joint_names,
                       h=ctx.physics_dt or ctx.control_dt,
                       position_limits=check_position_limits(ctx.position_limits),
                       source=robot.urdf_path if original else None)


#: The plant a scenario gets unless it names one.
DEFAULT_PLANT = "pinocchio"

__all__ = ["DEFAULT_PLANT", "PLANTS", "BatchPlant", "Instant", "JointSpace", "MujocoPlant",
           "PinocchioBatch", "PinocchioPlant", "Plant", "StackedPlants"]
