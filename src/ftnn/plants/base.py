"""The plant interface: what :func:`ftnn.simulate` needs of a true plant, whatever simulates it.

A plant advances ``(q, v)`` by physics steps under a held torque, reports what acted on it over
a log (q̈, friction, τd), clips torques at its actuators' limits and names its joints. Its
:class:`~ftnn.plants.joint_space.JointSpace` says how configurations and joint coordinates
relate. :meth:`Plant.batch` gives the same plant over a leading batch axis (B runs in lockstep,
:class:`BatchPlant`); the default steps each run in turn, a plant may do better
(:class:`ftnn.plants.pinocchio.PinocchioPlant` runs one ``abaInParallel`` per RK4 stage).

Implementations register in :data:`ftnn.plants.PLANTS` (``plant = "name"`` in a scenario).
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import ClassVar, NamedTuple

import numpy as np

from ..model.friction import Friction
from ..model.joint_space import JointSpace
from ..validation import strict_keywords
from .disturbances import Disturbance

__all__ = ["BatchPlant", "Instant", "Plant", "StackedPlants"]


@strict_keywords
class Instant(NamedTuple):
    """What acts on the plant at one instant, each (nv,): q̈ [rad/s²], friction and τd [N·m]
    (or (N, nv) over a log).
    """

    a: np.ndarray
    friction: np.ndarray
    disturbance: np.ndarray


class Plant(abc.ABC):
    """A true plant: ``M(q) q̈ + C q̇ + G + f(q̇) + τd(t) = sat(τ)`` (eq. 40 with friction), advanced
    by fixed steps.

    Attributes a plant sets: ``joint_space`` (:class:`JointSpace`), ``joint_names`` (nv names),
    ``friction`` (:class:`ftnn.model.friction.Friction`), ``disturbance``
    (:class:`ftnn.plants.disturbances.Disturbance`), ``effort_limit`` ((nv,) [N·m] where the actuators
    clip, 0 on a joint without a limit; None: no clipping). Optional: ``position_limits``
    (``"warn"``, ``"stop"`` or ``"off"``: :mod:`ftnn.plants.limits_check`; a plant without it counts as
    ``"warn"``: :func:`ftnn.simulate` warns of joints that passed a limit) and ``model`` (a
    Pinocchio model: the limits a reference is checked against).
    """

    #: Registry name (``plant = "..."``); also what results say ran.
    name: ClassVar[str]

    joint_space: JointSpace
    joint_names: tuple[str, ...]
    friction: Friction
    disturbance: Disturbance
    effort_limit: np.ndarray | None

    @property
    def nq(self) -> int:
        """Configuration dimension."""
        return self.joint_space.nq

    @property
    def nv(self) -> int:
        """Velocity dimension (joints)."""
        return self.joint_space.nv

    @property
    def vector_space(self) -> bool:
        """Whether configurations add like vectors (:attr:`JointSpace.vector_space`)."""
        return self.joint_space.vector_space

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """Applied torque: ``tau`` clipped to the effort limits (unchanged without saturation);
        (nv,) or (B, nv).
        """
        limit = self.effort_limit
        if limit is None:
            return tau
        return np.minimum(np.maximum(tau, -limit), limit)  # np.clip without its Python wrapper

    @abc.abstractmethod
    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float,
             ) -> tuple[np.ndarray, np.ndarray]:
        """Advance one physics step of ``h`` [s] from ``(q, v)`` at time ``t`` [s] under the
        applied (already saturated) torque ``tau`` (nv,) [N·m], held over the step.

        Returns:
            (q, v) after the step, (nq,) and (nv,) (fresh arrays).

        """

    @abc.abstractmethod
    def accelerations(self, t: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                      ) -> Instant:
        """What acted on the plant at N instants of a log: t (N,), q (N, nq), v and tau (N, nv)
        → ``Instant(a, friction, disturbance)`` of (N, nv) arrays, ``M a + C v + G + friction
        + disturbance = tau``.
        """

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> Instant:
        """:meth:`accelerations` at one instant: q̈, friction, τd, each (nv,)."""
        a, friction, disturbance = self.accelerations(
            np.array([t], dtype=float), np.asarray(q, dtype=float)[None],
            np.asarray(v, dtype=float)[None], np.asarray(tau, dtype=float)[None])
        disturbance = disturbance[0]
        disturbance.setflags(write=False)
        return Instant(a[0], friction[0], disturbance)

    def describe(self) -> str:
        """One line for headers and captions: which plant ran."""
        return f"{self.name} plant"

    @classmethod
    def batch(cls, plants: Sequence[Plant]) -> BatchPlant:
        """These plants (one per run, of one robot) over a leading batch axis. The default
        steps each in turn (:class:`StackedPlants`).
        """
        return StackedPlants(plants)


class BatchPlant(abc.ABC):
    """B plants of one robot advanced in lockstep: states (B, nq), (B, nv)."""

    plants: tuple[Plant, ...]

    @property
    def joint_space(self) -> JointSpace:
        """The runs' common joint space."""
        return self.plants[0].joint_space

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """Each run's torque (B, nv) clipped to its plant's limits."""
        return np.stack([p.saturate(x) for p, x in zip(self.plants, tau)])

    @abc.abstractmethod
    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float,
             ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`Plant.step` of every run: (B, nq), (B, nv) after the step."""


@strict_keywords
class StackedPlants(BatchPlant):
    """Any plants over a batch axis, stepped one run after another (the generic batch)."""

    def __init__(self, plants: Sequence[Plant]) -> None:
        self.plants = tuple(plants)

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float,
             ) -> tuple[np.ndarray, np.ndarray]:
        """Each run's :meth:`Plant.step`."""
        states = [p.step(t, qi, vi, ti, h) for p, qi, vi, ti in zip(self.plants, q, v, tau)]
        return np.stack([s[0] for s in states]), np.stack([s[1] for s in states])
