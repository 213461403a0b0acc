"""Controllers, one per file, looked up by name in :data:`CONTROLLERS`."""

from __future__ import annotations

from typing import Any

import pinocchio as pin

from ..errors import UnknownNameError
from ..friction import Friction
from .base import Controller
from .computed_torque import ComputedTorque
from .fidc import FIDC
from .ftc import FTC
from .nnftc import NNFTC
from .pd_gravity import PDGravity
from .slotine_li import SlotineLi
from .tuning import DEFAULT_CONTROL_DT

#: Registry: controller name → class.
CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls
    for cls in (ComputedTorque, PDGravity, FIDC, SlotineLi, FTC, NNFTC)
}


def make_controller(name: str, model: pin.Model, *, friction: Friction | None = None,
                    control_dt: float = DEFAULT_CONTROL_DT, bandwidth: float | None = None,
                    effort_limit: Any = None, **params: Any) -> Controller:
    """Instantiate controller ``name`` on the nominal ``model``; unknown names list the valid ones.

    ``control_dt`` [s] and ``bandwidth`` [rad/s] set the default gains (:mod:`.tuning`);
    ``effort_limit`` [N·m] tells it the actuators clip its command there (:class:`Controller`).
    """
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise UnknownNameError(
            f"unknown controller {name!r}; valid: {sorted(CONTROLLERS)}"
        ) from None
    return cls(model, friction=friction, control_dt=control_dt, bandwidth=bandwidth,
               effort_limit=effort_limit, **params)


__all__ = ["CONTROLLERS", "Controller", "make_controller"]
