"""What a closed-loop run leaves: :class:`SimulationResult` (one run, saved to and loaded from an
``.npz``), :class:`RunTrace` (one run of a lockstep batch) and the :class:`Divergence` record.

Results are immutable: every array is read-only, first axis = sample.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, NamedTuple, get_args

import numpy as np

from ..errors import ParameterError, ResultFileError
from ..io.files import atomic_write
from ..plants.effort import excess, excess_of
from ..validation import strict_keywords

#: How a run ended: ``"ok"``, ``"diverged"`` (then ``SimulationResult.message`` says why), or
#: ``"interrupted"`` (Ctrl-C or SIGTERM, or a streamed run that did not end: the samples
#: computed before it).
Status = Literal["ok", "diverged", "interrupted"]

#: Names of the result arrays saved by :meth:`SimulationResult.save`.
ARRAYS = ("t", "q", "v", "a", "q_ref", "v_ref", "a_ref", "error", "error_rate", "tau",
          "tau_applied", "tau_friction", "tau_disturbance")

#: Arrays saved when present; a file without them (written before they existed) still loads.
OPTIONAL_ARRAYS = ("q_measured", "v_measured", "effort_limit")


@strict_keywords
class Divergence(NamedTuple):
    """Where and how a run diverged: the one record of it, carried by the run's
    :class:`~ftnn.simulation.result.SimulationResult` (``divergence``), a lockstep run's
    :class:`~ftnn.simulation.result.RunTrace`, a sweep's row and :class:`ftnn.errors.SimulationDiverged`.

    Attributes:
        time: Simulation time at which the fault was detected [s].
        joint: Name of the first offending joint.
        quantity: Which signal failed (``"q"``, ``"v"`` or ``"tau"``).
        value: The offending value.

    """

    time: float
    joint: str
    quantity: str
    value: float

    def describe(self) -> str:
        """One line: ``simulation diverged at t = … s: <quantity> of joint '<joint>' is …``."""
        return (f"simulation diverged at t = {self.time:.4f} s: {self.quantity} of joint "
                f"{self.joint!r} is {self.value:.6g}")



class _Samples:
    """``steps``, ``duration``, ``log_dt`` and ``effort_excess`` of a record whose ``t`` (K,)
    [s] holds its logged instants, one every ``log_every`` control periods (and ``tau`` the
    commanded torque, checked against ``effort_limit``).
    """

    t: np.ndarray
    tau: np.ndarray
    control_dt: float
    joint_names: tuple[str, ...]
    effort_limit: np.ndarray | None
    log_every: int
    indices: Mapping[str, np.ndarray]

    @property
    def steps(self) -> int:
        """Control steps taken ((samples − 1) × ``log_every``)."""
        return (len(self.t) - 1) * self.log_every

    @property
    def log_dt(self) -> float:
        """The logging period [s]: ``log_every × control_dt``."""
        return self.log_every * self.control_dt

    @property
    def duration(self) -> float:
        """Simulated time covered [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def effort_excess(self) -> list[dict[str, Any]]:
        """Joints whose commanded torque passed ``effort_limit`` (:func:`ftnn.plants.effort.excess`)."""
        if self.effort_limit is None:
            return []
        if self.log_every > 1 and "max_abs_tau" in self.indices and len(self.t):
            # every held instant, from the running indices of a decimated run
            return excess_of(self.indices["max_abs_tau"].max(axis=0),
                             self.indices["sum_beyond_limit"].sum(axis=0), self.effort_limit,
                             self.control_dt, self.joint_names)
        return excess(self.tau, self.effort_limit, self.control_dt, self.joint_names)


@strict_keywords
@dataclass(frozen=True, eq=False)
class SimulationResult(_Samples):
    """Immutable record of a closed-loop run; every array is read-only, first axis = sample.

    Arrays (N+1 samples at the control instants): ``t`` (N+1,) [s]; ``q`` (N+1, nq);
    ``v``, ``a`` (true acceleration, q̈), ``v_ref``, ``a_ref``, ``error`` (= q ⊖ q_ref), ``error_rate``
    (= v − v_ref), ``tau`` (commanded), ``tau_applied`` (after saturation), ``tau_friction``,
    ``tau_disturbance``: (N+1, nv) (with ``log_every`` > 1, one row every ``log_every``
    control periods: K = N/log_every + 1 rows at ``t_i = i·log_dt``), with ``tau_friction``
    the friction at the sample instant
    (``M a + C v + G + tau_friction + tau_disturbance = tau_applied``); ``q_ref`` (N+1, nq).
    ``q_measured`` (N+1, nq) and ``v_measured`` (N+1, nv): what the sensors read at each sample
    instant, before any delay (:mod:`ftnn.plants.sensors`; with exact sensing, ``q`` and ``v`` themselves).
    ``effort_limit`` (nv,) [N·m]: the limits the commanded torque was checked against (None: not
    checked); ``sensors`` describes the measurement model. ``diagnostics`` maps names to arrays
    with the same first axis. ``status`` is ``"ok"``, ``"diverged"`` (then ``message`` says why
    and ``divergence`` where: the :class:`Divergence`, None in files written before
    it was saved) or ``"interrupted"`` (Ctrl-C or SIGTERM: the samples computed before it,
    :class:`ftnn.errors.SimulationInterrupted`; or a streamed run that did not end, read back).
    ``provenance`` (JSON values) says which plant ran (``plant``, its registry name, set by
    :func:`simulate`) and how to rebuild the run's robot and scene (robot source, locks,
    scenario, set by :func:`ftnn.scenario.simulate_setup`); empty if unknown (a file saved
    before either). ``log_every``: control periods per logged row (1: every instant);
    ``indices``: with ``log_every`` > 1, the running indices of every control instant up to each
    row (:data:`ftnn.simulation.recorder.INDICES`, (K, nv) each), from which
    :mod:`ftnn.analysis.metrics` computes what it would from every instant.
    """

    robot: str
    controller: str
    joint_names: tuple[str, ...]
    control_dt: float
    physics_dt: float
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    q_ref: np.ndarray
    v_ref: np.ndarray
    a_ref: np.ndarray
    error: np.ndarray
    error_rate: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    tau_friction: np.ndarray
    tau_disturbance: np.ndarray
    diagnostics: Mapping[str, np.ndarray] = field(default_factory=dict)
    wall_time: float = 0.0
    status: Status = "ok"
    message: str = ""
    q_measured: np.ndarray = None  # type: ignore[assignment]  # None: q (exact sensing)
    v_measured: np.ndarray = None  # type: ignore[assignment]  # None: v
    effort_limit: np.ndarray | None = None
    sensors: str = "exact sensing"
    provenance: Mapping[str, Any] = field(default_factory=dict)
    divergence: Divergence | None = None
    log_every: int = 1
    indices: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.divergence is not None and self.status != "diverged":
            raise ParameterError(f"a result with a divergence ({self.divergence.describe()}) "
                                 f"must have status 'diverged', got {self.status!r}")
        if self.q_measured is None:
            object.__setattr__(self, "q_measured", self.q)
        if self.v_measured is None:
            object.__setattr__(self, "v_measured", self.v)

    def __repr__(self) -> str:
        nq = self.q.shape[1] if self.q.ndim == 2 else 0
        return (f"SimulationResult(robot={self.robot!r}, controller={self.controller!r}, "
                f"status={self.status!r}, samples={len(self.t)}, duration={self.duration:g} s, "
                f"control_dt={self.control_dt:g} s, physics_dt={self.physics_dt:g} s, "
                f"{f'log_every={self.log_every}, ' if self.log_every > 1 else ''}"
                f"nq={nq}, nv={len(self.joint_names)}, diagnostics={list(self.diagnostics)})")

    def save(self, path: str | os.PathLike) -> Path:
        """Write every array, the diagnostics (``diag_<name>``) and the metadata (``meta_<name>``)
        to an ``.npz``, atomically; :meth:`load` reads it back exactly.
        """
        arrays = {name: getattr(self, name) for name in ARRAYS}
        if self.q_measured is not self.q or self.v_measured is not self.v:  # else q, v again
            arrays.update(q_measured=self.q_measured, v_measured=self.v_measured)
        if self.effort_limit is not None:
            arrays["effort_limit"] = self.effort_limit
        arrays.update({f"diag_{k}": v for k, v in self.diagnostics.items()})
        arrays.update({f"index_{k}": v for k, v in self.indices.items()})
        arrays["joint_names"] = np.array(self.joint_names, dtype=str)
        arrays.update({f"meta_{k}": np.array(getattr(self, k)) for k in (*_META, *_OPTIONAL_META)})
        if self.provenance:
            arrays["meta_provenance"] = np.array(json.dumps(dict(self.provenance)))
        if self.divergence is not None:
            arrays.update({f"meta_{k}": np.array(x)
                           for k, x in zip(_DIVERGENCE_META, self.divergence)})
        return atomic_write(path, lambda f: np.savez_compressed(f, **arrays))

    @classmethod
    def load(cls, path: str | os.PathLike) -> SimulationResult:
        """Read a result written by :meth:`save` (arrays read-only, as :func:`simulate` makes them).

        Where no file is at ``path`` but a run streamed to it left its side folder
        (:mod:`ftnn.io.stream_file`: it was interrupted), that is read: every complete row,
        with ``status == "interrupted"``.

        Raises:
            ResultFileError: the file is missing, not an ``.npz``, too large, or its arrays are
                not a consistent result (:mod:`ftnn.io.result_file`); one line, the path first.

        """
        from ..io.result_file import read_result

        fields = read_result(path, arrays=ARRAYS, optional=OPTIONAL_ARRAYS, meta=_META,
                             optional_meta=(*_OPTIONAL_META, *_DIVERGENCE_META),
                             status=get_args(Status))
        fields["diagnostics"] = MappingProxyType(fields["diagnostics"])
        fields["indices"] = MappingProxyType(fields["indices"])
        parts = [fields.pop(k, None) for k in _DIVERGENCE_META]
        if all(x is not None for x in parts):
            fields["divergence"] = Divergence(*parts)  # type: ignore[arg-type]
        if fields.get("divergence") is not None and fields["status"] != "diverged":
            raise ResultFileError(f"{path}: a divergence is recorded but status is "
                                  f"{fields['status']!r}")
        return cls(**fields)


#: The scalar fields :meth:`SimulationResult.save` stores as ``meta_<name>``.
_META = ("robot", "controller", "control_dt", "physics_dt", "wall_time", "status", "message")
#: Metadata saved too but optional at load (files written before it existed).
_OPTIONAL_META = ("sensors", "log_every")
#: The :class:`Divergence` of a diverged run, one ``meta_<name>`` per field.
_DIVERGENCE_META = ("diverged_at", "diverged_joint", "diverged_quantity", "diverged_value")

@strict_keywords
@dataclass(frozen=True, eq=False)
class RunTrace(_Samples):
    """What :func:`simulate_batch` keeps of one run (a :class:`ftnn.analysis.metrics.Trace`): ``t``
    (N+1,) [s]; ``error``, ``tau``, ``tau_applied`` (N+1, nv); ``divergence`` (None: the run
    went to the end; else where it diverged, and the arrays stop at its last good sample);
    ``effort_limit`` (nv,), ``joint_names``, ``log_every`` and ``indices``: as a
    :class:`SimulationResult`'s.
    """

    t: np.ndarray
    error: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    control_dt: float
    divergence: Divergence | None = None
    effort_limit: np.ndarray | None = None
    joint_names: tuple[str, ...] = ()
    log_every: int = 1
    indices: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def status(self) -> Status:
        """``"ok"`` or ``"diverged"``, as a :class:`SimulationResult`'s."""
        return "ok" if self.divergence is None else "diverged"


def _read_only(x: np.ndarray) -> np.ndarray:
    """``x`` as a contiguous float array (no copy if it is one already), made read-only."""
    arr = np.ascontiguousarray(x, dtype=float)
    arr.setflags(write=False)
    return arr
