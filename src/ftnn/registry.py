"""One registry pattern for every extension point: controllers, references, disturbances,
plants and sweep engines.

A :class:`Registry` maps a name to a *factory* ``factory(ctx, **keys) -> object``: ``ctx`` is the
one :class:`BuildContext` of the run being built (robot, nominal model, seed, time steps), and the
factory's keyword-only parameters are the entry's *keys* (what a scenario's table or a
``--param KEY=VALUE`` may set). Every registry answers an unknown name or key the same way: an
:class:`ftnn.errors.UnknownNameError` (or ``ParameterError``) listing the valid ones, with a
suggestion for a near miss.

Adding a controller, a reference, a disturbance, a plant or an engine is one ``register`` call
in the module that defines it::

    @REFERENCES.register("my-path")
    def _my_path(ctx: BuildContext, *, speed: float = 1.0) -> Trajectory: ...
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Generic, TypeVar

import numpy as np

from .errors import ParameterError
from .validation import check_keys, check_name, keyword_names, strict_keywords

if TYPE_CHECKING:
    import pinocchio as pin

    from .model.friction import Friction
    from .plants.disturbances import Disturbance
    from .robot import Robot

T = TypeVar("T")

__all__ = ["BuildContext", "Registry"]


@strict_keywords
@dataclass(frozen=True, eq=False)
class BuildContext:
    """What a factory may read of the run being built (filled as :func:`ftnn.scenario.build`
    goes: a reference is built before the plant, the plant before the controller).

    Attributes:
        robot: The loaded robot (true model, joint names and limits); None outside a scenario.
        nv: Number of joints (velocity dimension).
        seed: The run's seed (perturbation, noise).
        control_dt: Control period [s].
        physics_dt: Physics step [s] (None: the control period).
        duration: Simulated time [s] (None: not known yet).
        nominal_model: The model the controller believes in (None before it is made).
        bandwidth: Closed-loop bandwidth ω [rad/s] the default gains follow (None: from
            ``control_dt``).
        nominal_friction: Friction the controller may compensate (None: none).
        plant_friction: The true plant's joint friction (None: none).
        disturbance: The true plant's external torque τd(t) (None: none).
        effort_limit: Torque limits (nv,) [N·m] the actuators clip at (None: no clipping).
        home_override, joint_range_override: :attr:`home` and :attr:`joint_range` where there
            is no robot (:meth:`of_joints`).
        position_limits: What the plant does at a joint's position limit (``"warn"``,
            ``"stop"`` or ``"off"``: :mod:`ftnn.plants.limits_check`).
        beyond_limits: Whether a reference beyond the joint limits runs anyway, with a warning
            (a task reference is then resolved without its limits where they leave no path).

    """

    robot: Robot | None = None
    nv: int = 0
    seed: int = 0
    control_dt: float = 1e-3
    physics_dt: float | None = None
    duration: float | None = None
    nominal_model: pin.Model | None = None
    bandwidth: float | None = None
    nominal_friction: Friction | None = None
    plant_friction: Friction | None = None
    disturbance: Disturbance | None = None
    effort_limit: np.ndarray | None = None
    home_override: np.ndarray | None = None
    joint_range_override: np.ndarray | None = None
    position_limits: str = "warn"
    beyond_limits: bool = False

    @classmethod
    def of_robot(cls, robot: Robot, **fields: Any) -> BuildContext:
        """A context for ``robot`` (its ``nv``), other fields as given."""
        return cls(robot=robot, nv=robot.nv, **fields)

    @classmethod
    def of_joints(cls, home: Any, joint_range: Any = None, **fields: Any) -> BuildContext:
        """A context without a robot: ``home`` (nv,) and ``joint_range`` (nv,) given directly."""
        home = np.asarray(home, dtype=float)
        widths = (np.full(home.size, np.inf) if joint_range is None
                  else np.asarray(joint_range, dtype=float))
        return cls(nv=home.size, home_override=home, joint_range_override=widths, **fields)

    def with_(self, **fields: Any) -> BuildContext:
        """A copy with ``fields`` replaced (unknown names: :class:`ParameterError`)."""
        check_keys("BuildContext", fields, [f.name for f in dataclasses.fields(self)])
        return replace(self, **fields)

    def require_robot(self, what: str) -> Robot:
        """The robot, or a :class:`ParameterError` saying that ``what`` needs one."""
        if self.robot is None:
            raise ParameterError(f"{what} needs a robot in its build context")
        return self.robot

    @property
    def home(self) -> np.ndarray:
        """The robot's home joint coordinates (nv,) [rad or m]; zeros without a robot."""
        if self.home_override is not None:
            return self.home_override
        return np.zeros(self.nv) if self.robot is None else self.robot.home()

    @property
    def joint_range(self) -> np.ndarray:
        """Width of each joint's position range (nv,) (inf where unlimited or unknown)."""
        if self.joint_range_override is not None:
            return self.joint_range_override
        return np.full(self.nv, np.inf) if self.robot is None else self.robot.joint_range()


@strict_keywords
class Registry(Mapping[str, Any], Generic[T]):
    """Named factories of one kind of object.

    Args:
        kind: What an entry is, for messages (``"controller"``, ``"reference type"``).

    A read-only mapping: ``registry[name]`` is the registered object (the factory, or the
    ``target`` given at registration, e.g. a controller class), iteration gives the names in
    registration order; ``make(name, ctx, **keys)`` builds one, ``keys_of(name)`` lists its keys.

    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._factories: dict[str, Callable[..., T]] = {}
        self._keys: dict[str, tuple[str, ...]] = {}
        self._targets: dict[str, Any] = {}
        self._summaries: dict[str, str] = {}
        self._self_checked: set[str] = set()
        self._required: dict[str, tuple[str, ...]] = {}

    def register(self, name: str, factory: Callable[..., T] | None = None, *,
                 keys: Sequence[str] | None = None, target: Any = None, summary: str = "",
                 checks_keys: bool = False) -> Any:
        """Register ``factory(ctx, **keys)`` under ``name`` (as a decorator when ``factory`` is
        omitted). ``keys`` default to the factory's keyword-only parameters; ``target`` is what
        ``registry[name]`` returns (default the factory); ``summary`` a one-line description
        (default the factory's or target's first docstring line); ``checks_keys``: the factory
        refuses unknown keys itself (a controller's ``Params``), :meth:`make` does not.
        """
        def add(fn: Callable[..., T]) -> Callable[..., T]:
            if name in self._factories:
                raise ParameterError(f"{self.kind} {name!r} is registered already")
            self._factories[name] = fn
            self._keys[name] = tuple(keys) if keys is not None else keyword_names(fn)
            self._required[name] = tuple(  # keyword-only parameters without a default
                n for n, par in inspect.signature(fn).parameters.items()
                if par.kind is par.KEYWORD_ONLY and par.default is par.empty)
            self._targets[name] = fn if target is None else target
            doc = (getattr(self._targets[name], "__doc__", None) or "").strip()
            self._summaries[name] = summary or (doc.splitlines()[0] if doc else "")
            if checks_keys:
                self._self_checked.add(name)
            return fn
        return add if factory is None else add(factory)

    def check(self, name: object) -> str:
        """``name`` if registered, else :class:`ftnn.errors.UnknownNameError` with the valid
        names and the closest one.
        """
        return check_name(self.kind, name, self._factories)

    def keys_of(self, name: str) -> tuple[str, ...]:
        """The keys an entry accepts (unknown names list the valid ones)."""
        return self._keys[self.check(name)]

    def summary(self, name: str) -> str:
        """The entry's one-line description."""
        return self._summaries[self.check(name)]

    def make(self, name: str, ctx: BuildContext, **keys: Any) -> T:
        """Build entry ``name`` in ``ctx``; unknown names and keys raise errors naming the
        valid ones.
        """
        allowed = self.keys_of(name)
        if name not in self._self_checked:
            check_keys(f"{self.kind} {name!r}", keys, allowed)
        missing = [k for k in self._required[name] if k not in keys]
        if missing:
            raise ParameterError(f"{self.kind} {name!r} needs {', '.join(map(repr, missing))} "
                                 f"(its keys: {', '.join(allowed)})")
        return self._factories[name](ctx, **keys)

    def names(self) -> tuple[str, ...]:
        """The registered names, in registration order."""
        return tuple(self._factories)

    def __getitem__(self, name: str) -> Any:
        return self._targets[self.check(name)]

    def __contains__(self, name: object) -> bool:
        return name in self._factories

    def __iter__(self) -> Iterator[str]:
        return iter(self._factories)

    def __len__(self) -> int:
        return len(self._factories)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._factories)})"
