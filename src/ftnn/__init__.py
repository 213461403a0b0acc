"""ftnn: adaptive neural-network finite-time control (Liu & Zhang 2013) for URDF manipulators.

Data flow: robot (URDF) → true and nominal models → plant + controller → :func:`simulate` →
:class:`SimulationResult` → :mod:`ftnn.analysis.metrics`, plots, viewer.

Equation numbers in the docstrings (``eq. (46)``) are the paper's (Liu & Zhang 2013);
``docs/equations.md`` states each equation we implement and every reading we chose.
"""

__version__ = "0.1.0"

from .controllers import CONTROLLERS, Controller, make_controller
from .errors import (
    DimensionError,
    FtnnError,
    ParameterError,
    RobotNotFoundError,
    ScenarioError,
    SimulationDiverged,
    UnknownNameError,
    UnknownRobotError,
    UrdfError,
    UrdfRepairWarning,
)
from .model.dynamics import Dynamics
from .model.friction import Friction
from .model.joint_space import JointSpace
from .model.uncertainty import perturb
from .plants import PLANTS, PinocchioPlant, Plant
from .plants.disturbances import (
    DISTURBANCES,
    BandLimitedNoise,
    Disturbance,
    NoDisturbance,
    SinusoidalDisturbance,
    StepDisturbance,
)
from .references.trajectories import REFERENCES, MultiSine, Quintic, Sinusoid, Trajectory, TrajectoryPoint
from .registry import BuildContext, Registry
from .robot import Robot, available_robots, load_nominal_urdf, load_robot
from .scenario import Scenario, build, run
from .simulation import SimulationResult, simulate, simulate_batch

__all__ = [
    "CONTROLLERS", "DISTURBANCES", "PLANTS", "REFERENCES", "BandLimitedNoise", "BuildContext",
    "Controller", "DimensionError", "Disturbance", "Dynamics", "Friction", "FtnnError", "JointSpace",
    "MultiSine", "NoDisturbance", "ParameterError", "PinocchioPlant", "Plant", "Quintic",
    "Trajectory", "TrajectoryPoint", "Registry",
    "Robot", "RobotNotFoundError", "Scenario", "ScenarioError", "SimulationDiverged",
    "SimulationResult", "SinusoidalDisturbance", "Sinusoid", "StepDisturbance", "UnknownNameError",
    "UnknownRobotError", "UrdfError", "UrdfRepairWarning", "__version__", "available_robots", "build",
    "load_nominal_urdf", "load_robot", "make_controller", "perturb", "run", "simulate",
    "simulate_batch",
]
