"""Controllers, one per file, looked up by name in :data:`CONTROLLERS`.

Owns: the control laws, their parameters, the gain rule (:mod:`.tuning`) and the RBF
networks (:mod:`.rbf`). May import: references, model, robot, kernels and below; never a plant.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import pinocchio as pin

from ..errors import ParameterError
from ..model.friction import Friction
from ..registry import BuildContext, Registry
from .base import Controller
from .computed_torque import ComputedTorque
from .fidc import FIDC
from .ftc import FTC
from .nnftc import NNFTC
from .pd_gravity import PDGravity
from .slotine_li import SlotineLi
from .tuning import DEFAULT_CONTROL_DT

#: Registry: controller name → factory ``(ctx, **params)`` on ``ctx.nominal_model``;
#: ``CONTROLLERS[name]`` is the class, its keys are the fields of the class's ``Params``.
CONTROLLERS: Registry[Controller] = Registry("controller")


def _factory(cls: type[Controller]) -> Callable[..., Controller]:
    def build(ctx: BuildContext, **params: Any) -> Controller:
        if ctx.nominal_model is None:
            raise ParameterError(f"controller {cls.name!r} needs a nominal model in its context")
        return cls(ctx.nominal_model, friction=ctx.nominal_friction, control_dt=ctx.control_dt,
                   bandwidth=ctx.bandwidth, effort_limit=ctx.effort_limit, **params)
    return build


for _cls in (ComputedTorque, PDGravity, FIDC, SlotineLi, FTC, NNFTC):
    CONTROLLERS.register(_cls.name, _factory(_cls), target=_cls,
                         keys=[f.name for f in dataclasses.fields(_cls.Params)], checks_keys=True)


def make_controller(name: str, model: pin.Model, *, friction: Friction | None = None,
                    control_dt: float = DEFAULT_CONTROL_DT, bandwidth: float | None = None,
                    effort_limit: Any = None, **params: Any) -> Controller:
    """Instantiate controller ``name`` on the nominal ``model``; unknown names list the valid ones.

    ``control_dt`` [s] and ``bandwidth`` [rad/s] set the default gains (:mod:`.tuning`);
    ``effort_limit`` [N·m] tells it the actuators clip its command there (:class:`Controller`).
    Unknown parameters raise :class:`ftnn.errors.ParameterError` listing the valid ones.
    """
    ctx = BuildContext(nv=model.nv, nominal_model=model, nominal_friction=friction,
                       control_dt=control_dt, bandwidth=bandwidth, effort_limit=effort_limit)
    return CONTROLLERS.make(name, ctx, **params)


__all__ = ["CONTROLLERS", "Controller", "make_controller"]
