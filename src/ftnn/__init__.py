"""ftnn: adaptive neural-network finite-time control (Liu & Zhang 2013) for URDF manipulators.

Data flow: robot (URDF) → true and nominal models → plant + controller → :func:`simulate` →
:class:`SimulationResult` → :mod:`ftnn.metrics`, plots, viewer.

Equation numbers in the docstrings (``eq. (46)``) are the paper's (Liu & Zhang 2013);
``docs/equations.md`` states each equation we implement and every reading we chose.
"""

__version__ = "0.1.0"

from .controllers import CONTROLLERS, Controller, make_controller
from .disturbances import BandLimitedNoise, NoDisturbance, SinusoidalDisturbance, StepDisturbance
from .dynamics import Dynamics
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
)
from .friction import Friction
from .plant import Plant
from .robot import Robot, available_robots, load_nominal_urdf, load_robot
from .scenario import Scenario, build, run
from .simulation import SimulationResult, simulate
from .trajectories import MultiSine, Quintic, Reference, Sinusoid
from .uncertainty import perturb

__all__ = [
    "CONTROLLERS", "BandLimitedNoise", "Controller", "DimensionError", "Dynamics", "Friction",
    "FtnnError", "MultiSine", "NoDisturbance", "ParameterError", "Plant", "Quintic", "Reference",
    "Robot", "RobotNotFoundError", "Scenario", "ScenarioError", "SimulationDiverged",
    "SimulationResult", "SinusoidalDisturbance", "Sinusoid", "StepDisturbance", "UnknownNameError",
    "UnknownRobotError", "UrdfError", "__version__", "available_robots", "build",
    "load_nominal_urdf", "load_robot", "make_controller", "perturb", "run", "simulate",
]
