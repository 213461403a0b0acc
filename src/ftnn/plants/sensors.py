"""What the controller sees: encoder quantisation, position noise, a velocity estimate and a delay.

Between the plant and the controller, at every control instant ``t_k`` (docs/sensors.md):

1. **Position** in joint coordinates ``c = q ⊖ q_neutral`` (the tangent space, so continuous
   joints with nq ≠ nv read an angle in (−π, π]): ``c_m = r · round((c + n_k) / r)`` with
   Gaussian noise ``n_k ~ N(0, σ²)`` (``position_noise`` σ [rad]) and the encoder step ``r``
   (``encoder_resolution`` [rad]; 0 = no quantisation); ``q_m = q_neutral ⊕ c_m``.
2. **Velocity** (``velocity``): ``"exact"`` (the true q̇, a perfect tachometer), ``"difference"``
   (``v_m,k = (q_m,k ⊖ q_m,k−1) / dt``, the backward difference of the measured positions; 0 at
   k = 0, when there is no earlier reading) or ``"filtered"`` (that difference through a
   first-order low-pass, ``v_f,k = v_f,k−1 + β (v_m,k − v_f,k−1)``, ``β = 1 − exp(−2π f_c dt)``:
   the pole of ``1/(1 + s/(2π f_c))`` mapped exactly, unit DC gain, no sample of delay added;
   ``velocity_cutoff`` f_c [Hz]; ``v_f,0 = 0``).
3. **Computation delay** of ``delay_steps`` = N whole control periods: the law evaluated at
   sample k (its time, reference and measurement) is applied from sample k + N on, so the torque
   held over ``[t_k, t_k+1)`` is the law of sample ``k − N`` (of sample 0 while ``k < N``, as if
   the controller had held the arm there before t = 0).

:class:`SensorModel` is the frozen description (a scenario's ``sensors`` table);
:class:`Sensing` runs it for one simulation and logs ``q_measured`` (N+1, nq) and ``v_measured``
(N+1, nv), the measurement of each sample instant before any delay.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np

from ..errors import ParameterError
from ..model.joint_space import JointSpace
from ..validation import integer, positive, real, strict_keywords

if TYPE_CHECKING:
    from ..controllers import Controller
    from ..references.trajectories import TrajectoryPoint

#: Largest encoder step [rad; m on a prismatic joint]: a step of a radian (57°) or a metre
#: reads most joints' whole range as one value.
MAX_ENCODER_STEP = 1.0

#: The velocity the controller gets.
Velocity = Literal["exact", "difference", "filtered"]
VELOCITIES: tuple[str, ...] = get_args(Velocity)


@strict_keywords
@dataclass(frozen=True)
class SensorModel:
    """The measurement model between plant and controller (module docstring).

    Attributes:
        encoder_resolution: Encoder step r [rad] (≥ 0; 0 = exact positions).
        position_noise: Standard deviation σ of Gaussian position noise [rad] (≥ 0).
        velocity: ``"exact"``, ``"difference"`` or ``"filtered"``.
        velocity_cutoff: Cutoff f_c of the ``"filtered"`` low-pass [Hz] (> 0).
        delay_steps: Computation delay N in whole control periods (integer ≥ 0).
        seed: Seed of the position noise.

    """

    encoder_resolution: float = 0.0
    position_noise: float = 0.0
    velocity: Velocity = "exact"
    velocity_cutoff: float = 100.0
    delay_steps: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        positive("encoder_resolution", self.encoder_resolution, allow_zero=True)
        real("encoder_resolution", self.encoder_resolution, maximum=MAX_ENCODER_STEP,
             why=" rad (m on a prismatic joint): a coarser encoder measures no motion")
        positive("position_noise", self.position_noise, allow_zero=True)
        positive("velocity_cutoff", self.velocity_cutoff)
        object.__setattr__(self, "seed", integer("seed", self.seed, minimum=0))
        if self.velocity not in VELOCITIES:
            raise ParameterError(f"velocity must be one of {list(VELOCITIES)}, got "
                                 f"{self.velocity!r}")
        steps = self.delay_steps
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise ParameterError(f"delay_steps must be a whole number of control periods ≥ 0, "
                                 f"got {steps!r}")

    @property
    def exact(self) -> bool:
        """True when the controller sees the true (q, q̇) at once (nothing to simulate)."""
        return (self.encoder_resolution == 0 and self.position_noise == 0
                and self.velocity == "exact" and self.delay_steps == 0)

    def describe(self, position_units: Sequence[str] = ()) -> str:
        """One line for reports, e.g. ``encoder 1e-05 rad, difference velocity, delay 1 period``.

        ``position_units``: each joint coordinate's unit (:func:`ftnn.model.units.coordinate_units`);
        the resolution and the noise are in those (``"m or rad"`` on a robot mixing them).
        """
        if self.exact:
            return "exact sensing"
        unit = " or ".join(sorted(set(position_units))) or "rad"
        parts = [f"encoder {self.encoder_resolution:g} {unit}" if self.encoder_resolution
                 else "exact encoder"]
        if self.position_noise:
            parts.append(f"noise σ {self.position_noise:g} {unit}")
        parts.append({"exact": "exact velocity", "difference": "difference velocity",
                      "filtered": f"difference velocity low-passed at {self.velocity_cutoff:g} Hz"}
                     [self.velocity])
        n = int(self.delay_steps)
        parts.append(f"delay {n} period{'s' if n != 1 else ''}")
        return ", ".join(parts)


#: The keys of a scenario's ``sensors`` table (the seed comes from the scenario's ``seed``).
SENSOR_KEYS: tuple[str, ...] = tuple(f.name for f in fields(SensorModel) if f.name != "seed")


@strict_keywords
class Sensing:
    """One run of a :class:`SensorModel`: measure, evaluate the law, delay its output.

    Args:
        sensors: The measurement model.
        space: The plant's joint space (configurations ↔ joint coordinates).
        control_dt: The control period dt [s].
        samples: Samples of the run (the log's length).

    """

    def __init__(self, sensors: SensorModel, space: JointSpace, control_dt: float,
                 samples: int) -> None:
        self.sensors = sensors
        self._space = space
        self._dt = control_dt
        self._beta = 1.0 - math.exp(-2.0 * math.pi * sensors.velocity_cutoff * control_dt)
        self._delay = int(sensors.delay_steps)
        #: Measured configuration of each sample (samples, nq), before any delay.
        self.q_measured = np.zeros((samples, space.nq))
        #: Measured velocity of each sample (samples, nv), before any delay.
        self.v_measured = np.zeros((samples, space.nv))
        self._rng = np.random.default_rng(sensors.seed)
        self._k = 0
        self._queue: deque[np.ndarray] = deque()

    def measure(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q_m (nq,), v_m (nv,)) of the next sample from the true (q, q̇); logs them."""
        s, k = self.sensors, self._k
        space = self._space
        coords = space.coordinates(q)
        if s.position_noise:
            coords = coords + self._rng.normal(0.0, s.position_noise, coords.shape)
        if s.encoder_resolution:
            coords = s.encoder_resolution * np.round(coords / s.encoder_resolution)
        qm = space.configuration(coords)
        if s.velocity == "exact":
            vm = v
        elif k == 0:
            vm = np.zeros(space.nv)
        else:
            prev = self.q_measured[k - 1]
            step = space.difference(prev, qm)
            vm = step / self._dt
            if s.velocity == "filtered":
                last = self.v_measured[k - 1]
                vm = last + self._beta * (vm - last)
        self.q_measured[k], self.v_measured[k] = qm, vm
        self._k = k + 1
        return self.q_measured[k], self.v_measured[k]

    def compute(self, controller: Controller, t: float, q: np.ndarray, v: np.ndarray,
                ref: TrajectoryPoint) -> np.ndarray:
        """The torque (nv,) [N·m] to hold over this control period, from the true (q, q̇).

        The law runs now on this sample's measurement; with a delay N its output is applied N
        periods later, and the law of sample k − N (of sample 0 while k < N) is returned.
        """
        qm, vm = self.measure(q, v)
        tau = controller.compute(t, qm, vm, ref)
        if not self._delay:
            return tau
        queue = self._queue
        queue.append(np.array(tau, dtype=float))
        return queue.popleft() if len(queue) > self._delay else queue[0]
