"""Scenarios: the record (:mod:`.record`: :class:`Scenario`, from Python, a mapping or TOML) and
its construction (:mod:`.build`: :func:`build` makes the objects, :func:`run` simulates them).

Disturbances and references are built by name from the registries
:data:`ftnn.plants.disturbances.DISTURBANCES` and :data:`ftnn.references.trajectories.REFERENCES`;
controllers from :data:`ftnn.controllers.CONTROLLERS`.

May import: simulation, plants, controllers, references, model, robot and below; never
the viewer or the analysis.
"""

from .build import Setup, build, plant_friction, run, simulate_setup
from .record import FRICTIONS, NOMINAL_FRICTIONS, FrictionSource, NominalFriction, Scenario

__all__ = [
    "FRICTIONS", "NOMINAL_FRICTIONS", "FrictionSource", "NominalFriction", "Scenario", "Setup",
    "build", "plant_friction", "run", "simulate_setup",
]
