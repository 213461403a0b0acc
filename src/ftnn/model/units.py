"""The units of every per-joint quantity, from the joint types.

A joint coordinate is an angle [rad] (revolute and continuous joints, and the rotations of
spherical, planar or free joints) or a length [m] (prismatic joints, the translations of
planar and free joints); its effort is then a torque [N·m] or a force [N], and every index of
:mod:`ftnn.analysis.metrics` follows (IAE in rad·s or m·s, ISV in N²m²s or N²s, ...: no dot after a
square, the form of the paper table and of every ftnn output).
:class:`JointUnits` holds the position unit of each joint coordinate, decided once from the
Pinocchio model, and derives the rest; nothing printed or stored adds quantities of two
units: where a robot mixes them, :meth:`JointUnits.groups` splits the joints by unit and a sum
is given per group.

A run carries its joints' units in its provenance (``joint_units``, set by
:func:`ftnn.scenario.simulate_setup` and saved with the run); a result without them (an older
file, or :func:`ftnn.simulate` called directly) reads as all-revolute, what ftnn assumed before.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from ..validation import strict_keywords

__all__ = ["KIND", "METRIC_UNITS", "JointUnits", "coordinate_units"]

#: The kind of joint a position unit stands for (names of a group of joints).
KIND = {"rad": "revolute", "m": "prismatic"}

#: Per position unit, the unit of each per-joint quantity: the signals (position, velocity,
#: acceleration, effort) and every per-joint index of :func:`ftnn.analysis.metrics.summary`.
METRIC_UNITS: dict[str, dict[str, str]] = {
    "rad": {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s²", "effort": "N·m",
            "iae": "rad·s", "itae": "rad·s²", "isv": "N²m²s", "iae_sum": "rad",
            "itae_sum": "rad·s", "isv_sum": "N²m²", "rms_error": "rad", "max_error": "rad",
            "settling_time": "s", "chattering": "N·m/s", "max_torque": "N·m",
            "residual_ratio": "1"},
    "m": {"position": "m", "velocity": "m/s", "acceleration": "m/s²", "effort": "N",
          "iae": "m·s", "itae": "m·s²", "isv": "N²s", "iae_sum": "m", "itae_sum": "m·s",
          "isv_sum": "N²", "rms_error": "m", "max_error": "m", "settling_time": "s",
          "chattering": "N/s", "max_torque": "N", "residual_ratio": "1"},
}

#: Pinocchio joint models (``shortname()``) whose every coordinate is a length.
_LINEAR = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned",
           "JointModelTranslation")
#: ... and those whose first coordinates are lengths, the rest angles: (joint, lengths).
_MIXED = {"JointModelFreeFlyer": 3, "JointModelPlanar": 2}


def coordinate_units(model: pin.Model) -> tuple[str, ...]:
    """The position unit of each joint coordinate (nv,) of ``model``: ``"m"`` or ``"rad"``.

    Prismatic joints (``JointModelP*``, ``PrismaticUnaligned``) and translations are in m;
    revolute and continuous joints (``JointModelR*``, ``RevoluteUnaligned``, ``RUB*``) in
    rad; a free flyer's or planar joint's tangent starts with its translations (m).
    """
    units: list[str] = []
    for joint in list(model.joints)[1:]:
        name = joint.shortname()
        lengths = joint.nv if name in _LINEAR else _MIXED.get(name, 0)
        units += ["m"] * lengths + ["rad"] * (joint.nv - lengths)
    return tuple(units)


@strict_keywords
@dataclass(frozen=True)
class JointUnits:
    """The units of a robot's joint coordinates.

    ``position`` holds the unit of each joint coordinate (nv,), ``"rad"`` or ``"m"``; every
    other quantity's unit follows from it (:data:`METRIC_UNITS`).
    """

    position: tuple[str, ...]

    def __post_init__(self) -> None:
        wrong = [u for u in self.position if u not in METRIC_UNITS]
        if wrong:
            raise ParameterError(f"joint position units must be 'rad' or 'm', got {wrong}")

    @classmethod
    def of_model(cls, model: pin.Model) -> JointUnits:
        """The units of ``model``'s joint coordinates (:func:`coordinate_units`)."""
        return cls(position=coordinate_units(model))

    @classmethod
    def of_result(cls, result: Any) -> JointUnits:
        """The units a run's provenance records (``joint_units``); all rad if it has none."""
        nv = len(result.joint_names)
        saved = getattr(result, "provenance", {}).get("joint_units")
        if isinstance(saved, (list, tuple)) and len(saved) == nv:
            return cls(position=tuple(str(u) for u in saved))
        return cls(position=("rad",) * nv)

    @property
    def uniform(self) -> bool:
        """True where every joint shares one unit (no sum needs splitting)."""
        return len(set(self.position)) <= 1

    def of(self, quantity: str) -> list[str]:
        """The unit of ``quantity`` (a :data:`METRIC_UNITS` key) for each joint."""
        if quantity not in METRIC_UNITS["rad"]:
            raise ParameterError(f"no unit known for {quantity!r}; known: "
                                 f"{', '.join(METRIC_UNITS['rad'])}")
        return [METRIC_UNITS[u][quantity] for u in self.position]

    def groups(self) -> dict[str, list[int]]:
        """Position unit → the indices of its joints, units in the order first met."""
        out: dict[str, list[int]] = {}
        for i, u in enumerate(self.position):
            out.setdefault(u, []).append(i)
        return out

    def metrics(self, keys: Iterable[str]) -> dict[str, list[str]]:
        """Metric name → per-joint units, for those of ``keys`` that are per-joint indices
        (``--json``'s ``units``).
        """
        return {k: self.of(k) for k in keys if k in METRIC_UNITS["rad"]}

    def by_group(self, values: Sequence[float] | np.ndarray) -> dict[str, list[float]]:
        """Per-joint ``values`` split by :meth:`groups`: position unit → its joints' values."""
        return {u: [float(values[i]) for i in idx] for u, idx in self.groups().items()}

    def provenance(self) -> Mapping[str, list[str]]:
        """The entry a run's provenance carries (:meth:`of_result` reads it back)."""
        return {"joint_units": list(self.position)}
