"""A controller in a loop the user runs: their own simulator or hardware (docs/external_loop.md).

:func:`ftnn.simulate` does five things for a controller that a hand-written loop must do too;
:class:`ExternalLoop` does them once, so the loop is ``tau = loop.torque(t, angles, rates)``:

1. **The plan.** NNFTC places its network on the range the reference sweeps
   (``controller.plan(reference, duration)``); here at construction. (NNFTC refuses to compute
   without a plan rather than use its joint-limit box.)
2. **The period.** Gains and adaptation rates were tuned for ``controller.control_dt``. Each
   call after the first must come ``control_dt`` after the previous one, within
   ``period_tolerance`` (relative); otherwise a :class:`ftnn.errors.ParameterError` names the
   period measured. Within the tolerance, the adaptive laws integrate with the measured Δt
   (forward Euler), the gains stay those of ``control_dt``.
3. **Coordinates.** The user has joint angles (nv,) [rad or m]; the controllers take Pinocchio
   configurations ((cos θ, sin θ) for a continuous joint). Both the measured state and the
   reference (a :class:`ftnn.references.trajectories.Trajectory` in joint angles) are converted here.
4. **Effort limits**, given once, to the controller (``effort_limit=`` at its construction: its
   anti-windup knows them); the torque returned here is clipped to them as ftnn's plant does
   with ``--saturate``.
5. **Joint limits.** A reference that leaves the position range or velocity limit of the
   controller model's joints over ``[0, duration]`` is refused at construction, as by
   :func:`ftnn.simulate` (:mod:`ftnn.plants.limits_check`; ``beyond_limits=True`` to run it anyway).
"""

from __future__ import annotations

import numpy as np

from ..controllers import Controller
from ..errors import ParameterError
from ..plants.limits_check import Bounds, check_reference, check_start
from ..references.trajectories import Trajectory, TrajectoryPoint
from ..validation import positive, signal, strict_keywords

__all__ = ["ExternalLoop"]


@strict_keywords
class ExternalLoop:
    """Drive ``controller`` from an external loop at its own ``control_dt``.

    Args:
        controller: Any ftnn controller, built for the period the loop runs at
            (``control_dt``) and with the actuators' ``effort_limit`` if they clip.
        reference: The desired motion in joint angles (nv,) [rad or m].
        duration: How long the loop will run [s] (the range NNFTC's network is placed on).
        period_tolerance: Allowed relative deviation of a call's period from ``control_dt``.
        beyond_limits: Accept a reference that leaves the joint limits of the controller's
            model (with a :class:`ftnn.errors.BeyondLimitsWarning`); default: refused
            (:class:`ftnn.errors.ReferenceLimitError`), as :func:`ftnn.simulate` refuses it;
            likewise the first call's measured angles and rates outside the limits (the start).

    """

    def __init__(self, controller: Controller, reference: Trajectory, duration: float, *,
                 period_tolerance: float = 1e-3, beyond_limits: bool = False) -> None:
        self.controller, self.reference = controller, reference
        self.duration = positive("duration", duration)
        self.period_tolerance = positive("period_tolerance", period_tolerance)
        self.model = controller.dynamics.model
        self.nv = int(self.model.nv)
        if reference.nv != self.nv:
            raise ParameterError(f"the reference has {reference.nv} joints, the controller's "
                                 f"model {self.nv}")
        self.joint_space = controller.joint_space
        period = controller.control_dt
        check_reference(reference, int(np.floor(self.duration / period + 1e-9)) + 1, period,
                        Bounds.of_model(self.model), beyond_limits=beyond_limits)
        self.beyond_limits = beyond_limits
        controller.plan(reference, duration)
        self.reset()

    def reset(self) -> None:
        """Start a new run: the controller forgets its state (θ̂, previous time)."""
        self.controller.reset()
        self._t_prev: float | None = None

    def configuration(self, angles: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration (nq,) of joint angles (nv,)."""
        return self.joint_space.configuration(angles)

    def torque(self, t: float, angles: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """The torque (nv,) [N·m] to apply from time ``t`` [s] until the next call, given the
        measured joint angles and rates (nv,); clipped to the controller's effort limits.
        """
        angles, rates = signal("angles", angles, self.nv), signal("rates", rates, self.nv)
        period = self.controller.control_dt
        if self._t_prev is not None:
            dt = t - self._t_prev
            if not abs(dt - period) <= self.period_tolerance * period:
                raise ParameterError(
                    f"{self.controller.name} was tuned for a period of {period:g} s; this call "
                    f"came {dt:g} s after the previous one (t = {t:g} s); call at the tuned "
                    "period, build the controller with control_dt = the loop's period, or "
                    "raise period_tolerance")
        if self._t_prev is None:  # the first call of a run: its start, checked as simulate's
            check_start(angles, rates, Bounds.of_model(self.model),
                        beyond_limits=self.beyond_limits)
        self._t_prev = float(t)
        qd, vd, ad = self.reference.evaluate(t)
        ref = TrajectoryPoint(self.configuration(np.asarray(qd, dtype=float)), vd, ad)
        tau = self.controller.compute(t, self.configuration(angles), rates, ref)
        limit = self.controller.effort_limit
        return tau if limit is None else np.minimum(np.maximum(tau, -limit), limit)
