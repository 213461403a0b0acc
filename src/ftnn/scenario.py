"""Scenarios: everything one closed-loop run needs, as a validated record (from Python or TOML).

A scenario names the robot, the nominal model (a perturbed copy or a second URDF), the plant's
friction and disturbance, the reference, the controller and the time steps. Unknown keys are
errors, never ignored. :func:`build` turns a scenario into objects; :func:`run` simulates it.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .controllers import Controller, make_controller
from .disturbances import (
    BandLimitedNoise,
    Disturbance,
    NoDisturbance,
    SinusoidalDisturbance,
    StepDisturbance,
)
from .errors import ParameterError, ScenarioError
from .friction import Friction
from .plant import Plant, check_steps
from .robot import Robot, load_nominal_urdf, load_robot
from .simulation import SimulationResult, simulate
from .trajectories import Quintic, Sinusoid, Trajectory, default_reference
from .uncertainty import perturb
from .validation import positive

DISTURBANCES = ("none", "sine", "step", "noise")
REFERENCES = ("default", "sinusoid", "quintic")
FRICTIONS = ("urdf", "none", "explicit")


@dataclass(frozen=True)
class Scenario:
    """One closed-loop experiment.

    Attributes:
        robot: Robot spec for :func:`ftnn.robot.load_robot` (name or URDF path).
        lock_grippers: Lock finger/gripper/jaw joints (default True; mimic joints always).
        controller: Controller name (see ``ftnn.controllers.CONTROLLERS``).
        controller_params: Keyword parameters of the controller.
        duration: Simulated time [s].
        control_dt: Control period [s].
        physics_dt: Physics step [s]; must divide ``control_dt``; None = ``control_dt``.
        perturb: Relative perturbation of the nominal inertial parameters, in [0, 1).
        seed: Seed of the perturbation (and of noise disturbances).
        nominal_urdf: A second URDF for the nominal model (then ``perturb`` must be 0).
        friction: ``"urdf"`` (the URDF's damping/friction), ``"none"`` or ``"explicit"``.
        viscous, coulomb: Friction for ``friction = "explicit"``: scalar or per joint; None
            keeps the URDF's value of that part. Giving either with another ``friction`` is an
            error (it would be ignored).
        nominal_friction: Give the controller a friction model F0: ``"none"``, ``"true"`` (the
            plant's) or ``"nominal_urdf"`` (the nominal URDF's ``<dynamics>`` values).
        disturbance: ``{"type": "none"|"sine"|"step"|"noise", ...}`` (amplitude [N·m], omega
            [rad/s], t_start [s], std [N·m], cutoff_hz [Hz]).
        reference: ``{"type": "default"|"sinusoid"|"quintic", ...}`` in joint coordinates [rad].
        initial_offset: q(0) − q_d(0) in joint coordinates [rad], scalar or per joint.
        saturate: Clip torques at the URDF effort limits.

    """

    robot: str = "panda"
    lock_grippers: bool = True
    controller: str = "computed-torque"
    controller_params: Mapping[str, Any] = field(default_factory=dict)
    duration: float = 5.0
    control_dt: float = 1e-3
    physics_dt: float | None = None
    perturb: float = 0.0
    seed: int = 0
    nominal_urdf: str | None = None
    friction: str = "urdf"
    viscous: Any = None
    coulomb: Any = None
    nominal_friction: str = "none"
    disturbance: Mapping[str, Any] = field(default_factory=lambda: {"type": "none"})
    reference: Mapping[str, Any] = field(default_factory=lambda: {"type": "default"})
    initial_offset: Any = 0.1
    saturate: bool = False

    def __post_init__(self) -> None:
        positive("duration", self.duration)
        check_steps(self.control_dt, self.physics_dt or self.control_dt)
        if self.friction not in FRICTIONS:
            raise ParameterError(f"friction must be one of {list(FRICTIONS)}, got {self.friction!r}")
        if self.nominal_friction not in ("none", "true", "nominal_urdf"):
            raise ParameterError(
                "nominal_friction must be 'none', 'true' or 'nominal_urdf', got "
                f"{self.nominal_friction!r}"
            )
        if self.friction != "explicit" and (self.viscous is not None or self.coulomb is not None):
            raise ParameterError(
                f"viscous/coulomb are only used with friction = 'explicit' (got friction = "
                f"{self.friction!r}, viscous = {self.viscous!r}, coulomb = {self.coulomb!r})"
            )
        if self.nominal_urdf is not None and self.perturb:
            raise ParameterError("give either nominal_urdf or perturb, not both")
        if self.nominal_friction == "nominal_urdf" and self.nominal_urdf is None:
            raise ParameterError("nominal_friction = 'nominal_urdf' needs nominal_urdf")
        for name, spec, valid in (("disturbance", self.disturbance, DISTURBANCES),
                                  ("reference", self.reference, REFERENCES)):
            if spec.get("type", "none" if name == "disturbance" else "default") not in valid:
                raise ParameterError(f"{name} type must be one of {list(valid)}, got "
                                     f"{spec.get('type')!r}")

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "scenario") -> Scenario:
        """Build from a mapping; unknown keys raise :class:`ScenarioError` naming them."""
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(data) - set(valid))
        if unknown:
            raise ScenarioError(f"{source}: unknown key(s) {unknown}; valid keys: {valid}")
        try:
            return cls(**data)
        except ParameterError as exc:
            raise ScenarioError(f"{source}: {exc}") from exc

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> Scenario:
        """Read a TOML file whose top-level keys are the fields of :class:`Scenario`."""
        try:
            import tomllib
        except ModuleNotFoundError:  # Python 3.10
            import tomli as tomllib  # type: ignore[no-redef]
        path = Path(path)
        if not path.is_file():
            raise ScenarioError(f"scenario file not found: {path}")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{path}: invalid TOML: {exc}") from exc
        return cls.from_dict(data, source=str(path))


@dataclass(frozen=True, eq=False)
class Setup:
    """The objects a scenario builds: robot, nominal model, plant, controller, reference, q0."""

    scenario: Scenario
    robot: Robot
    nominal_model: Any
    plant: Plant
    controller: Controller
    reference: Trajectory
    q0: np.ndarray


def _spec(spec: Mapping[str, Any], allowed: tuple[str, ...], what: str) -> dict[str, Any]:
    extra = sorted(set(spec) - set(allowed) - {"type"})
    if extra:
        raise ScenarioError(f"{what} {spec.get('type')!r}: unknown key(s) {extra}; valid: "
                            f"{list(allowed)}")
    return {k: v for k, v in spec.items() if k != "type"}


def make_disturbance(spec: Mapping[str, Any], nv: int, seed: int = 0) -> Disturbance:
    """A disturbance from ``{"type": ..., ...}``; amplitudes may be scalars (all joints)."""
    kind = spec.get("type", "none")
    if kind == "none":
        _spec(spec, (), "disturbance")
        return NoDisturbance(nv)
    if kind == "sine":
        kw = _spec(spec, ("amplitude", "omega", "phase"), "disturbance")
        amp = np.broadcast_to(np.asarray(kw.pop("amplitude", 0.1), float), (nv,))
        return SinusoidalDisturbance(amplitude=amp, **kw)
    if kind == "step":
        kw = _spec(spec, ("amplitude", "t_start"), "disturbance")
        amp = np.broadcast_to(np.asarray(kw.pop("amplitude", 0.1), float), (nv,))
        return StepDisturbance(amplitude=amp, **kw)
    kw = _spec(spec, ("std", "cutoff_hz", "n_components"), "disturbance")
    std = np.broadcast_to(np.asarray(kw.pop("std", 0.1), float), (nv,))
    return BandLimitedNoise(std=std, seed=seed, **kw)


def make_reference(spec: Mapping[str, Any], robot: Robot) -> Trajectory:
    """A reference from ``{"type": ..., ...}``; ``offset``/``start`` default to the robot's home."""
    kind = spec.get("type", "default")
    home = robot.home()
    if kind == "default":
        _spec(spec, (), "reference")
        return default_reference(home, robot.joint_range())
    if kind == "sinusoid":
        kw = _spec(spec, ("amplitude", "omega", "offset", "phase"), "reference")
        amp = np.broadcast_to(np.asarray(kw.pop("amplitude", 0.2), float), (robot.nv,))
        return Sinusoid(amplitude=amp, offset=kw.pop("offset", home), **kw)
    kw = _spec(spec, ("start", "goal", "duration", "t0"), "reference")
    return Quintic(start=kw.pop("start", home), goal=kw.pop("goal", home + 0.3),
                   duration=kw.pop("duration", 2.0), **kw)


def build(scenario: Scenario) -> Setup:
    """Load the robot and make the nominal model, plant, controller and reference."""
    s = scenario
    robot = load_robot(s.robot, lock_grippers=s.lock_grippers)
    nv = robot.nv
    if s.nominal_urdf is not None:
        nominal = load_nominal_urdf(robot, s.nominal_urdf)
    else:
        nominal = perturb(robot.model, s.perturb, s.seed)
    if s.friction == "urdf":
        friction = Friction.from_model(robot.model)
    elif s.friction == "none":
        friction = Friction.create(nv)
    else:
        urdf = Friction.from_model(robot.model)
        friction = Friction.create(
            nv,
            urdf.viscous if s.viscous is None else s.viscous,
            urdf.coulomb if s.coulomb is None else s.coulomb,
        )
    plant = Plant(
        robot.model,
        friction=friction,
        disturbance=make_disturbance(s.disturbance, nv, s.seed),
        effort_limit=robot.effort_limit if s.saturate else None,
        joint_names=robot.joint_names,
    )
    nominal_friction = {"none": None, "true": friction,
                        "nominal_urdf": Friction.from_model(nominal)}[s.nominal_friction]
    controller = make_controller(s.controller, nominal, friction=nominal_friction,
                                 control_dt=s.control_dt, **dict(s.controller_params))
    reference = make_reference(s.reference, robot)
    qd0, _, _ = reference.evaluate(0.0)
    offset = np.broadcast_to(np.asarray(s.initial_offset, float), (nv,))
    q0 = robot.configuration(qd0 + offset)
    return Setup(s, robot, nominal, plant, controller, reference, q0)


def run(scenario: Scenario) -> SimulationResult:
    """Build and simulate a scenario (raises :class:`ftnn.errors.SimulationDiverged` on blow-up)."""
    setup = build(scenario)
    return simulate_setup(setup)


def simulate_setup(setup: Setup) -> SimulationResult:
    """Simulate an already built :class:`Setup`."""
    s = setup.scenario
    return simulate(setup.plant, setup.controller, setup.reference, s.duration,
                    control_dt=s.control_dt, physics_dt=s.physics_dt, q0=setup.q0,
                    robot_name=setup.robot.name)
