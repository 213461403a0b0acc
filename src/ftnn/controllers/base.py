"""The controller interface: ``reset()`` and ``compute(t, q, v, reference) -> tau``.

A controller owns a :class:`ftnn.model.dynamics.Dynamics` of the *nominal* model (its own ``pin.Data``)
and never sees the plant. Parameters live in a frozen dataclass per controller (``Params``);
unknown parameter names are errors that list the valid ones.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from ..model.dynamics import Dynamics
from ..model.friction import Friction
from ..model.joint_space import JointSpace
from ..references.trajectories import TrajectoryPoint
from ..validation import no_zero_limits, per_joint, positive, strict_keywords
from . import tuning
from .tuning import DEFAULT_CONTROL_DT, default_bandwidth

if TYPE_CHECKING:
    from ..references.trajectories import Trajectory


def model_friction(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """The model's ``<dynamics>`` damping fv [N·m·s/rad] and friction fc [N·m], each (nv,), zero
    where the URDF gives none (or a non-finite or negative value).
    """
    fv = np.nan_to_num(np.asarray(model.damping, dtype=float), nan=0.0, posinf=0.0)
    fc = np.nan_to_num(np.asarray(model.friction, dtype=float), nan=0.0, posinf=0.0)
    return np.maximum(fv, 0.0), np.maximum(fc, 0.0)


#: :meth:`Controller.diagnostic_rows`: (the rows a step writes, name → index into them).
DiagnosticRows = tuple[np.ndarray, dict[str, tuple[int, ...]]]


class Controller(abc.ABC):
    """Base class of every controller.

    Args:
        model: The nominal model the controller believes in (never the true plant's).
        params: An instance of the controller's ``Params``; or give fields as keyword arguments.
        friction: Nominal friction F0 the controller may compensate (used where a law has it).
        control_dt: The control period the controller will run at [s]; default gains are
            derived from it (see :mod:`ftnn.controllers.tuning`).
        bandwidth: Closed-loop bandwidth ω [rad/s] from which every default gain follows;
            None = :func:`ftnn.controllers.tuning.default_bandwidth` of ``control_dt``.
        effort_limit: The actuators' torque limits (nv,) or scalar [N·m] when they clip the
            command (``saturate``; 0: no limit on that joint); None = no clipping. Adaptive laws
            use it not to wind up (:meth:`unsaturated`, docs/sensors.md).

    """

    name: ClassVar[str]
    Params: ClassVar[type]
    #: The law over a batch axis in one call (None: the runs are computed each in turn).
    vectorised: ClassVar[type[BatchController] | None] = None

    def __init__(self, model: pin.Model, params: Any = None, *, friction: Friction | None = None,
                 control_dt: float = DEFAULT_CONTROL_DT, bandwidth: float | None = None,
                 effort_limit: Any = None, **overrides: Any) -> None:
        self.dynamics = Dynamics(model)
        self.nv = model.nv
        #: The nominal model's configuration space (q ⊖ q_ref, coordinates).
        self.joint_space = JointSpace(model)
        self._vector_space = self.joint_space.vector_space  # q1 ⊖ q0 = q1 − q0 (the hot path)
        self.friction = friction
        self.control_dt = positive("control_dt", control_dt)
        self.bandwidth = (default_bandwidth(self.control_dt) if bandwidth is None
                          else positive("bandwidth", bandwidth))
        #: Torque limits the command is clipped to (nv,) [N·m], or None (no clipping).
        self.effort_limit = (None if effort_limit is None else no_zero_limits(
            per_joint("effort_limit", effort_limit, model.nv, minimum=0.0)))
        self.params = make_params(self.Params, params, overrides, self.name)
        #: The nominal model's ``<dynamics>`` friction a law feeds forward on its *reference*
        #: velocity (:meth:`reference_friction`), or None: none where the controller was given a
        #: friction model F0 (compensated on the measured q̇ instead, never twice), where its
        #: ``friction_feedforward`` parameter is False, or where the model has no friction.
        self.feedforward: Friction | None = None
        if friction is None and getattr(self.params, "friction_feedforward", False):
            fv, fc = model_friction(model)
            if np.any(fv > 0) or np.any(fc > 0):
                self.feedforward = Friction(viscous=fv, coulomb=fc)
        self.setup()
        self.reset()

    def setup(self) -> None:  # noqa: B027 - optional hook
        """Derive per-joint arrays from ``self.params`` (called once at construction)."""

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget all internal state (adaptive estimates, previous time) before a new run."""

    @abc.abstractmethod
    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """Joint torque τ (nv,) [N·m] at time ``t`` from the measured state and the reference."""

    def plan(self, reference: Trajectory, duration: float) -> None:  # noqa: B027 - optional hook
        """Called by :func:`ftnn.simulate` before a run with the whole reference and duration [s].

        A controller may use it for what a real deployment knows before it starts (NNFTC places
        its network on the reference's range); the default does nothing.
        """

    def gains(self) -> dict[str, np.ndarray | float]:
        """The effective gains by name (what the defaults or the parameters gave); default {}."""
        return {}

    def divergence_hint(self) -> str:
        """The likely cause of a divergence of this controller and the settings that change it
        (added to :class:`ftnn.errors.SimulationDiverged`'s message).
        """
        return tuning.divergence_hint(self.bandwidth, self.control_dt)

    def diagnostics(self) -> dict[str, Any]:
        """Internal signals of the last :meth:`compute` (logged by the simulation), each array.

        A controller that reports ``a_cmd`` (its commanded acceleration ``M0⁻¹(τ − C0 q̇ − G0)``,
        (nv,)) gets the lumped uncertainty of eq. (45), ``w = q̈ − a_cmd``, logged beside it by
        the simulation, which alone knows the plant's q̈.
        """
        return {}

    def diagnostic_rows(self) -> DiagnosticRows | None:
        """Optional, for speed: ``(rows, index)``, ``rows`` the array that every
        :meth:`compute` overwrites in place with its diagnostics (the same array from one
        :meth:`reset` to the next), ``index`` each name of :meth:`diagnostics` (in its order)
        → the index of its value in ``rows`` (``rows[index]`` equals ``diagnostics()[name]``).
        The simulation then logs a kept instant with one copy of ``rows`` into its log.
        Default None: :meth:`diagnostics` is logged.
        """
        return None

    def tracking_error(self, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint,
                       ) -> tuple[np.ndarray, np.ndarray]:
        """(e, ė) = (q ⊖ q_d, v − v_d), each (nv,) (eq. 44)."""
        return self.configuration_error(q, ref.q), v - ref.v

    def configuration_error(self, q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """``q ⊖ q_ref`` (nv,): ``pin.difference``, or plain subtraction where nq = nv."""
        return q - q_ref if self._vector_space else self.joint_space.difference(q_ref, q)

    def unsaturated(self, tau: np.ndarray) -> np.ndarray | None:
        """Mask (nv,) of the joints whose command ``tau`` is within the effort limit, i.e. will be
        applied as asked; None without limits (every joint applied).
        """
        return None if self.effort_limit is None else np.abs(tau) < self.effort_limit

    def nominal_friction(self, v: np.ndarray) -> np.ndarray:
        """F0(v) (nv,), zero if the controller was given no friction model."""
        return np.zeros(self.nv) if self.friction is None else self.friction.torque(v)

    def reference_friction(self, vr: np.ndarray, vd: np.ndarray) -> np.ndarray:
        """``fv vr + fc sgn(vd)`` (nv,) [N·m] of :attr:`feedforward`, zero without one: the
        damping on the law's reference velocity ``vr`` (q̇d, or Slotine–Li's q̇r), the Coulomb
        part on the sign of the reference's own velocity ``vd`` = q̇d (an error's sign flips at
        rest: ``fc sgn(q̇r)`` chattered ±fc while holding still). On the reference, not the
        measured q̇, it closes no loop through the friction: a joint whose damping makes it a
        velocity source (``fv dt/m ≫ 1``) is driven at ``vr`` instead of being fought at the
        sample rate (docs/tuning.md, "Joints dominated by their friction").
        """
        ff = self.feedforward
        return np.zeros(self.nv) if ff is None else ff.viscous * vr + ff.coulomb * np.sign(vd)

    @classmethod
    def batch(cls, controllers: Sequence[Controller]) -> BatchController:
        """These controllers (one per run, planned and reset) over a leading batch axis, for
        :func:`ftnn.simulate_batch`: the law's :attr:`vectorised` form where every controller
        is of this class on a vector-space model and the form applies, else
        :class:`StackedControllers` (each computes its own run).
        """
        form = cls.vectorised
        if (form is not None and all(type(c) is cls and c._vector_space for c in controllers)
                and form.applies(controllers)):
            return form(controllers)
        return StackedControllers(controllers)


class BatchController(abc.ABC):
    """B controllers of lockstep runs: ``compute(t, q (B, nq), v (B, nv), ref) -> τ (B, nv)``,
    with one reference shared by every run.
    """

    controllers: tuple[Controller, ...]

    def __init__(self, controllers: Sequence[Controller]) -> None:
        self.controllers = tuple(controllers)

    @classmethod
    def applies(cls, controllers: Sequence[Controller]) -> bool:
        """Whether this form can run these controllers together (default: yes)."""
        return True

    @abc.abstractmethod
    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """Each run's torque (B, nv) [N·m]."""

    def diagnostics(self) -> dict[str, Any]:
        """None are logged over a batch (a sweep reads the runs' errors and torques)."""
        return {}


@strict_keywords
class StackedControllers(BatchController):
    """Any controllers over a batch axis, each computing its own run (the generic batch)."""

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """Each run's :meth:`Controller.compute`, stacked."""
        return np.stack([c.compute(t, qi, vi, ref) for c, qi, vi in zip(self.controllers, q, v)])


@strict_keywords
class InverseDynamicsBatch(BatchController):
    """Laws ``τ = M0 a + C0 q̇ + G0 (+ F0(q̇))`` over a batch of vector-space runs: the commanded
    acceleration ``a = acceleration(t, q, v, ref)`` (B, nv) from the subclass, elementwise over
    the batch, and the torque one RNEA per run on its own nominal model (a ``ModelPool`` cannot
    do this: its ``rneaInParallel`` uses the model of the thread, not of the batch item).
    """

    def __init__(self, controllers: Sequence[Controller], friction: bool = True) -> None:
        super().__init__(controllers)
        self._nominal = [(c.dynamics.model, c.dynamics.model.createData()) for c in controllers]
        self._friction, self._feedforward = (
            stacked([c.friction for c in controllers]) if friction else None,
            stacked([c.feedforward for c in controllers]) if friction else None)

    @classmethod
    def applies(cls, controllers: Sequence[Controller]) -> bool:
        """The runs compensate friction all or none, and feed it forward all or none (their F0
        and feed-forward are stacked).
        """
        return (len({c.friction is None for c in controllers}) == 1
                and len({c.feedforward is None for c in controllers}) == 1)

    def nominal_torque(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``M0 a + C0 q̇ + G0`` of every run's own nominal model (one RNEA each), (B, nv)."""
        rnea = pin.rnea
        return np.array([rnea(m, d, qi, vi, ai) for (m, d), qi, vi, ai in zip(self._nominal, q, v, a)])

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """The commanded acceleration of every run (B, nv) [rad/s²] (a subclass's law)."""
        raise NotImplementedError

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """``M0 a + C0 q̇ + G0 + F0(q̇)`` (or the feed-forward ``F0(q̇d)``) of every run (B, nv)."""
        tau = self.nominal_torque(q, v, self.acceleration(t, q, v, ref))
        if self._friction is not None:
            tau += self._friction.torque(v)
        if self._feedforward is not None:  # Controller.reference_friction(q̇d, q̇d)
            tau += self._feedforward.torque(ref.v)
        return tau


def stack(values: Sequence[Any]) -> np.ndarray:
    """Per-run values (each a scalar or (nv,)) as one float array with a leading batch axis."""
    return np.stack([np.asarray(x, dtype=float) for x in values])


def stacked(frictions: Sequence[Friction | None]) -> Friction | None:
    """Per-run frictions as one with (B, nv) coefficients; None if the first run has none."""
    if frictions[0] is None:
        return None
    return Friction(viscous=stack([f.viscous for f in frictions]),  # type: ignore[union-attr]
                    coulomb=stack([f.coulomb for f in frictions]))  # type: ignore[union-attr]


@strict_keywords
class AdaptationClock:
    """The time step of an adaptive law integrated by forward Euler at the control period.

    ``step(t)`` returns ``dt = t − t_prev`` (0 on the first call after :meth:`reset`), so the
    update computed at step k is applied at the start of step k + 1; a time that goes backwards
    is an error naming the controller.
    """

    def __init__(self, owner: str) -> None:
        self.owner = owner
        self.reset()

    def reset(self) -> None:
        """Forget the previous time."""
        self.t_prev: float | None = None

    def step(self, t: float) -> float:
        """``t − t_prev`` [s] (0 for the first call), after checking time does not go back."""
        prev, self.t_prev = self.t_prev, float(t)
        if prev is None:
            return 0.0
        if t < prev:
            raise ParameterError(f"{self.owner}: time went backwards (t = {t:g} s after "
                                 f"{prev:g} s); call reset() before a new run")
        return t - prev


def make_params(cls: type[Any], params: Any, overrides: dict[str, Any], owner: str) -> Any:
    """Build a ``Params`` dataclass from an instance and/or keyword overrides (unknown = error)."""
    valid = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(overrides) - set(valid))
    if unknown:
        raise ParameterError(
            f"unknown parameter(s) {unknown} for controller {owner!r}; valid: {valid}"
        )
    if params is None:
        return cls(**overrides)
    if not isinstance(params, cls):
        raise ParameterError(f"params for {owner!r} must be {cls.__name__}, got {type(params)}")
    return dataclasses.replace(params, **overrides) if overrides else params
