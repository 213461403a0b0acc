"""The scenario record: everything one closed-loop run needs, validated, deeply frozen, hashable.

A scenario names the robot, the nominal model (a perturbed copy or a second URDF), the plant's
friction and disturbance, the reference, the controller and the time steps. It is built from
Python, a mapping (:meth:`Scenario.from_dict`) or a TOML file (:meth:`Scenario.from_toml`);
unknown keys are errors, never ignored. Building the objects is :mod:`ftnn.scenario.build`'s job.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from ..controllers import CONTROLLERS
from ..errors import ParameterError, ScenarioError
from ..frozen import FrozenMap, freeze
from ..model.uncertainty import perturbation_level
from ..plants import DEFAULT_PLANT, PLANTS
from ..plants.disturbances import DISTURBANCES
from ..plants.limits_check import PositionLimits, check_position_limits
from ..plants.sensors import SENSOR_KEYS, SensorModel
from ..references.trajectories import REFERENCES
from ..references.types import USER_TYPES
from ..robot.xacro_render import check_xacro_args
from ..validation import (
    check_keys,
    check_steps,
    control_steps,
    did_you_mean,
    integer,
    numeric,
    positive,
    real,
    strict_keywords,
)

#: Where the plant's friction comes from: the URDF's ``<dynamics>``, none, or ``viscous``/``coulomb``.
FrictionSource = Literal["urdf", "none", "explicit"]
#: The friction model F0 the controller is given: none, the plant's own, or the nominal URDF's.
NominalFriction = Literal["none", "true", "nominal_urdf"]

FRICTIONS: tuple[str, ...] = get_args(FrictionSource)
NOMINAL_FRICTIONS: tuple[str, ...] = get_args(NominalFriction)

#: The default ``blend`` [s]: the reference meets the robot where it is (docs/tuning.md).
DEFAULT_BLEND = 0.5

#: The type a disturbance or reference mapping has when it gives none.
DEFAULT_TYPE = {"disturbance": "none", "reference": "default"}


def spec_type(what: str, spec: Mapping[str, Any]) -> str:
    """The ``type`` of a disturbance or reference mapping (``what``), or its default."""
    return spec.get("type", DEFAULT_TYPE[what])


@strict_keywords
@dataclass(frozen=True)
class Scenario:
    """One closed-loop experiment (hashable; mappings and sequences are stored frozen).

    Attributes:
        robot: Robot spec for :func:`ftnn.robot.load_robot` (name or URDF path).
        lock_grippers: Lock finger/gripper/jaw joints and gripper mimic groups (default True;
            mimic joints always).
        lock: More joints to lock, by name (``--lock JOINT``).
        strict_urdf: Refuse the small URDF defects the default repairs (docs/urdf.md).
        repair_inertia: Replace any non-physical inertia tensor by the nearest physical one,
            not only those within 1 % (docs/urdf.md); contradicts ``strict_urdf``.
        controller: Controller name (see ``ftnn.controllers.CONTROLLERS``); default
            ``"nnftc"``, the library's subject.
        controller_params: Keyword parameters of the controller.
        bandwidth: Closed-loop bandwidth ω [rad/s] from which every controller's default gains
            follow (:mod:`ftnn.controllers.tuning`, docs/tuning.md); None = 0.1/control_dt
            (100 rad/s at 1 kHz). Gains given in ``controller_params`` win.
        duration: Simulated time [s].
        control_dt: Control period [s].
        physics_dt: Physics step [s]; must divide ``control_dt``; None = ``control_dt``.
        perturb: Relative perturbation of the nominal inertial parameters, in [0, 1): of the
            robot's own, or of ``nominal_urdf``'s when one is given. Default 0.2: the
            controller's model is 20 % off (what NNFTC's network is there to learn); 0 gives the
            controller the exact model.
        seed: Seed of the perturbation (and of noise disturbances).
        nominal_urdf: A second URDF for the nominal model (``perturb`` > 0 perturbs it further).
        friction: ``"urdf"`` (the URDF's damping/friction), ``"none"`` or ``"explicit"``.
        viscous, coulomb: Friction for ``friction = "explicit"``: scalar or per joint; None
            keeps the URDF's value of that part. Giving either with another ``friction`` is an
            error (it would be ignored).
        nominal_friction: Give the controller a friction model F0, compensated on the measured
            velocity: ``"none"``, ``"true"`` (the plant's) or ``"nominal_urdf"`` (the nominal
            URDF's ``<dynamics>`` values). With ``"none"`` the laws feed the nominal model's
            friction forward on their reference velocity instead (their ``friction_feedforward``
            parameter; docs/tuning.md).
        disturbance: ``{"type": name, ...}`` with a name of ``ftnn.plants.disturbances.DISTURBANCES``
            (amplitude [N·m], omega [rad/s], t_start [s], std [N·m], cutoff_hz [Hz]).
        reference: ``{"type": name, ...}`` with a name of ``ftnn.references.trajectories.REFERENCES``: the
            demonstration references in joint coordinates [rad], and the user ones of
            :mod:`ftnn.references` (``waypoints``, ``file``, and the task-space ``pose``,
            ``line``, ``circle``, ``poses``; docs/tasks.md).
        initial_offset: q(0) − q_d(0) in joint coordinates [rad], scalar or per joint; None
            (default): 0.1 rad for the demonstration references (``default``, ``sinusoid``,
            ``quintic``: a convergence study), at most a quarter of a joint's range (so that
            q(0) stays within a short range, e.g. a prismatic joint's), 0 for the user
            references (a task starts on its path).
        blend: Seconds over which the reference blends from the initial state into its path
            (no step in position or velocity at t = 0, :class:`ftnn.references.Blend`); 0: none,
            the step response from the initial error. None (default): 0.5 s for every
            reference (a demonstration's start 0.1 rad off at rest, a task's on its path: then
            nothing is blended), so that the default run commands what the robot can deliver
            (docs/tuning.md); the paper's presets give 0 (the paper's step).
        initial_velocity: q̇(0) [rad/s], scalar or per joint, or ``"reference"`` for
            q̇(0) = q̇_d(0). Default 0 (the arm starts at rest).
        saturate: Clip torques at the URDF effort limits (the controller is told them, so that
            the adaptive laws do not wind up); without it, a command beyond a limit warns.
        sensors: What the controller sees (:mod:`ftnn.plants.sensors`): ``encoder_resolution`` [rad],
            ``position_noise`` [rad], ``velocity`` (``"exact"``, ``"difference"``,
            ``"filtered"``), ``velocity_cutoff`` [Hz], ``delay_steps``; the noise is seeded by
            ``seed``. Default (empty): the true q, q̇ at once.
        plant: The true plant's name in :data:`ftnn.plants.PLANTS` (default ``"pinocchio"``,
            ftnn's own).
        beyond_limits: Run a reference that leaves a joint's URDF position range or exceeds
            its velocity limit anyway, with a warning (default False: refused before the run,
            :mod:`ftnn.plants.limits_check`).
        position_limits: What the plant does at a joint's position limit: ``"warn"`` (default:
            nothing, a warning after the run lists the joints that passed one), ``"stop"``
            (a hard stop: docs/limits.md) or ``"off"``.
        log_every: Keep every N-th control instant of every logged signal (``--log-every``;
            the duration must be a whole number of N control periods); the metrics still see
            every instant (:func:`ftnn.simulation.simulate`). Default 1: every instant.
        xacro_args: ``{name = "value"}`` of a xacro robot's ``<xacro:arg>`` (``--xacro-arg
            NAME:=VALUE``; docs/urdf.md).
        inertia_from_geometry: Density [kg/m³] giving each link without ``<inertial>`` the mass
            properties of its geometry (``--inertia-from-geometry [DENSITY]``, default 1000
            when the flag is bare); None (default): such links stay massless.
        package_dirs: Folders of ROS packages searched first for xacro's ``$(find pkg)`` and
            the meshes (``--package-dir DIR``; :mod:`ftnn.robot.packages`).

    """

    robot: str = "panda"
    lock_grippers: bool = True
    lock: tuple[str, ...] = ()
    strict_urdf: bool = False
    controller: str = "nnftc"
    controller_params: Mapping[str, Any] = field(default_factory=FrozenMap)
    bandwidth: float | None = None
    duration: float = 5.0
    control_dt: float = 1e-3
    physics_dt: float | None = None
    perturb: float = 0.2
    seed: int = 0
    nominal_urdf: str | None = None
    friction: FrictionSource = "urdf"
    viscous: float | tuple[float, ...] | None = None
    coulomb: float | tuple[float, ...] | None = None
    nominal_friction: NominalFriction = "none"
    disturbance: Mapping[str, Any] = field(default_factory=lambda: FrozenMap({"type": "none"}))
    reference: Mapping[str, Any] = field(default_factory=lambda: FrozenMap({"type": "default"}))
    initial_offset: float | tuple[float, ...] | None = None
    blend: float | None = None
    initial_velocity: float | tuple[float, ...] | str = 0.0
    saturate: bool = False
    sensors: Mapping[str, Any] = field(default_factory=FrozenMap)
    plant: str = DEFAULT_PLANT
    repair_inertia: bool = False
    beyond_limits: bool = False
    position_limits: PositionLimits = "warn"
    log_every: int = 1
    xacro_args: Mapping[str, Any] = field(default_factory=FrozenMap)
    inertia_from_geometry: float | None = None
    package_dirs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # deeply frozen: mappings and sequences
            object.__setattr__(self, f.name, freeze(getattr(self, f.name)))
        if isinstance(self.lock, str) or not all(isinstance(n, str) for n in self.lock):
            raise ParameterError(f"lock must be a list of joint names, got {self.lock!r}")
        CONTROLLERS.check(self.controller)
        PLANTS.check(self.plant)
        params = list(CONTROLLERS.keys_of(self.controller))
        unknown = sorted(set(self.controller_params) - set(params))
        if unknown:  # the wording of the controllers' own check, raised before anything is built
            raise ParameterError(f"unknown parameter(s) {unknown} for controller "
                                 f"{self.controller!r}; valid: {params}"
                                 f"{did_you_mean(unknown[0], params)}")
        positive("duration", self.duration)
        object.__setattr__(self, "seed", integer("seed", self.seed, minimum=0))
        object.__setattr__(self, "log_every", integer("log_every", self.log_every, minimum=1))
        for key in ("robot", "nominal_urdf"):
            value = getattr(self, key)
            if not isinstance(value, str) and not (value is None and key == "nominal_urdf"):
                raise ParameterError(f"{key} must be a robot name or a URDF path, got {value!r}")
        perturbation_level(self.perturb)
        check_position_limits(self.position_limits)
        if not isinstance(self.xacro_args, Mapping):
            raise ParameterError(f"xacro_args must be a table of name = value, got "
                                 f"{self.xacro_args!r}")
        object.__setattr__(self, "xacro_args", freeze(check_xacro_args(self.xacro_args)))
        if isinstance(self.package_dirs, str) or not all(isinstance(d, str)
                                                         for d in self.package_dirs):
            raise ParameterError(f"package_dirs must be a list of folders, got "
                                 f"{self.package_dirs!r}")
        if self.inertia_from_geometry is not None:
            positive("inertia_from_geometry", self.inertia_from_geometry)
        for flag in ("lock_grippers", "strict_urdf", "saturate", "repair_inertia", "beyond_limits"):
            if not isinstance(getattr(self, flag), (bool, np.bool_)):
                raise ParameterError(f"{flag} must be true or false, got {getattr(self, flag)!r}")
        if self.strict_urdf and self.repair_inertia:
            raise ParameterError("strict_urdf (--strict-urdf) refuses every repair and "
                                 "repair_inertia (--repair-inertia) asks for more of them: set "
                                 "one of the two")
        if isinstance(self.initial_velocity, str) and self.initial_velocity != "reference":
            raise ParameterError(f"initial_velocity must be a number, one per joint, or "
                                 f"'reference', got {self.initial_velocity!r}")
        check_steps(self.control_dt, self.physics_dt or self.control_dt)
        steps = control_steps(self.duration, self.control_dt)
        if self.bandwidth is not None:
            positive("bandwidth", self.bandwidth)
            real("bandwidth", self.bandwidth, maximum=math.pi / self.control_dt,
                 why=f" rad/s, π/control_dt (the Nyquist rate of the {self.control_dt:g} s "
                     "control period)")
        if self.friction not in FRICTIONS:
            raise ParameterError(f"friction must be one of {list(FRICTIONS)}, got {self.friction!r}")
        if self.nominal_friction not in NOMINAL_FRICTIONS:
            raise ParameterError(
                "nominal_friction must be 'none', 'true' or 'nominal_urdf', got "
                f"{self.nominal_friction!r}"
            )
        if self.friction != "explicit" and (self.viscous is not None or self.coulomb is not None):
            raise ParameterError(
                f"viscous/coulomb are only used with friction = 'explicit' (got friction = "
                f"{self.friction!r}, viscous = {self.viscous!r}, coulomb = {self.coulomb!r})"
            )
        if self.nominal_friction == "nominal_urdf" and self.nominal_urdf is None:
            raise ParameterError("nominal_friction = 'nominal_urdf' needs nominal_urdf")
        check_keys("sensors", self.sensors, SENSOR_KEYS)
        delay = self.sensor_model().delay_steps  # validates the values
        if delay >= steps:
            raise ParameterError(f"sensors: delay_steps ({delay}) must be fewer than the run's "
                                 f"{steps} control periods (no torque would ever be applied)")
        if self.blend is not None:
            if real("blend", self.blend, minimum=0, why=" s") > self.duration:
                raise ParameterError(f"blend ({self.blend:g} s) must be at most the duration "
                                     f"({self.duration:g} s): the reference would never reach "
                                     "its path")
        for name, spec, registry in (("disturbance", self.disturbance, DISTURBANCES),
                                     ("reference", self.reference, REFERENCES)):
            kind = spec_type(name, spec)
            check_keys(f"{name} {kind!r}", [k for k in spec if k != "type"], registry.keys_of(kind))
            if name == "reference" and kind in USER_TYPES:
                continue  # paths, frame names, lists of lists: checked when built on the robot
            for key, value in spec.items():  # every key of either registry is numeric (None: its
                # default)
                if key != "type" and value is not None and not _numbers(value):
                    raise ParameterError(f"{name} {kind!r}: {key} must be a finite number or one "
                                         f"per joint, got {value!r}")

    def user_reference(self) -> bool:
        """Whether the reference is a user one (waypoints, file, task space), not a demonstration."""
        return spec_type("reference", self.reference) in USER_TYPES

    def start_offset(self) -> float | tuple[float, ...]:
        """``initial_offset``, or its default: 0.1 rad for a demonstration reference, else 0."""
        if self.initial_offset is not None:
            return self.initial_offset
        return 0.0 if self.user_reference() else 0.1

    def blend_time(self) -> float:
        """``blend`` [s], or its default: 0.5 s (:data:`DEFAULT_BLEND`) for every reference."""
        return DEFAULT_BLEND if self.blend is None else float(self.blend)

    def sensor_model(self) -> SensorModel:
        """The :class:`ftnn.plants.sensors.SensorModel` of ``sensors``, seeded by ``seed``."""
        return SensorModel(**self.sensors, seed=self.seed)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again); the :meth:`origin` of each key
        left unchanged is kept.
        """
        new = dataclasses.replace(self, **changes)
        kept = {k: o for k, o in _origins(self).items() if _at(new, k) == _at(self, k)}
        object.__setattr__(new, "_origins", kept)
        return new

    def origin(self, key: str) -> str:
        """Where ``key`` (``"duration"``, ``"reference.goal"``) was given: the scenario file's
        path, a command-line option, or ``""`` (Python, or unknown), for messages.
        """
        return _origins(self).get(key, "")

    def with_origin(self, origin: str, keys: Any) -> Scenario:
        """The same scenario with ``keys`` (paths as :meth:`origin` takes them) marked as given
        by ``origin`` (a file's path, ``"--reference-param"``).
        """
        new = copy.copy(self)
        object.__setattr__(new, "_origins", {**_origins(self), **dict.fromkeys(keys, origin)})
        return new

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "scenario") -> Scenario:
        """Build from a mapping; unknown keys raise :class:`ScenarioError` naming them."""
        valid = [f.name for f in dataclasses.fields(cls)]
        check_keys(source, data, valid, ScenarioError)
        try:
            made = cls(**data)
        except ParameterError as exc:
            raise ScenarioError(f"{source}: {exc}") from exc
        paths = [f"{k}.{sub}" if sub else k for k, v in data.items()
                 for sub in (list(v) if isinstance(v, Mapping) else [""])]
        return made.with_origin(source, paths) if source != "scenario" else made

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
            data = tomllib.loads(path.read_bytes().decode("utf-8"))
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"{path}: not UTF-8 text (byte {exc.start}); TOML is UTF-8") from exc
        except OSError as exc:
            raise ScenarioError(f"{path}: cannot be read: {exc.strerror or exc}") from exc
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{path}: invalid TOML: {' '.join(str(exc).split())}") from exc
        except RecursionError:
            raise ScenarioError(f"{path}: arrays or tables nested too deeply to read (a scenario "
                                "needs two levels)") from None
        return cls.from_dict(data, source=str(path))


def _origins(scenario: Scenario) -> dict[str, str]:
    """Key path → where it was given (not a field: equal scenarios stay equal and hash alike)."""
    return getattr(scenario, "_origins", {})


def _at(scenario: Scenario, key: str) -> Any:
    """The value at a key path (``"reference.goal"``), or None."""
    top, _, sub = key.partition(".")
    value = getattr(scenario, top, None)
    return value.get(sub) if sub and isinstance(value, Mapping) else value


def _numbers(value: Any) -> bool:
    """Whether ``value`` is a finite real number or a non-empty 1-D sequence of them (no bools)."""
    try:
        arr = numeric("value", value)  # [1.0, true] is not two numbers
    except ParameterError:
        return False
    return arr.ndim <= 1 and arr.size > 0 and bool(np.all(np.isfinite(arr)))
