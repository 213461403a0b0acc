"""Validation helpers shared by every parameter record: messages name the parameter and the value,
and an unknown name or key lists the valid ones (with a "did you mean" for a near miss).
"""

from __future__ import annotations

import difflib
import functools
import inspect
from collections.abc import Callable, Iterable, Sequence
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from .errors import DimensionError, ParameterError, UnknownKeywordError, UnknownNameError


def signal(name: str, value: ArrayLike, size: int) -> np.ndarray:
    """A state, reference or torque as a fresh C-contiguous float array of shape (size,) (a
    scalar is broadcast); unlike :func:`per_joint`, NaN and inf pass (the divergence checks of
    :func:`ftnn.simulate` report them, with the time and the joint).

    The slow path of the hot path's callers: they check ``type(x) is np.ndarray and x.shape ==
    (size,)`` first and call this only when that fails.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be an array of {size} numbers, got {value!r}") from None
    if arr.ndim == 0:
        return np.full(size, float(arr))
    if arr.shape != (size,):
        raise DimensionError(f"{name} must have shape ({size},), got {arr.shape}")
    return np.array(arr, dtype=float, order="C")


def per_joint(name: str, value: ArrayLike, nv: int, *, minimum: float | None = None,
              strict: bool = False) -> np.ndarray:
    """A scalar or a shape-(nv,) sequence as a read-only float array of shape (nv,).

    Args:
        name: Parameter name used in error messages.
        value: Scalar or sequence.
        nv: Number of joints.
        minimum: If given, every entry must be ≥ minimum (> minimum when ``strict``).
        strict: Require entries strictly greater than ``minimum``.

    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number or one number per joint, got {value!r}"
                             ) from None
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    elif arr.shape != (nv,):
        raise DimensionError(f"{name} must be a scalar or have shape ({nv},), got {arr.shape}")
    else:
        arr = arr.copy()
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    if minimum is not None:
        bad = arr <= minimum if strict else arr < minimum
        if np.any(bad):
            rel = ">" if strict else "≥"
            raise ParameterError(f"{name} must be {rel} {minimum:g}, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def integer(name: str, value: Any, minimum: int = 1) -> int:
    """A whole number ≥ ``minimum`` (not a bool), as int; else a ParameterError naming it."""
    try:
        ok = not isinstance(value, bool) and int(value) == value and value >= minimum
    except (TypeError, ValueError, OverflowError):  # OverflowError: int(inf)
        ok = False
    if not ok:
        raise ParameterError(f"{name} must be an integer ≥ {minimum}, got {value!r}")
    return int(value)


def positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """A finite positive scalar (or non-negative with ``allow_zero``)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        rel = "≥ 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} must be finite and {rel}, got {value!r}")
    return x


#: ftnn's keys and what other tools (or habit) call them: consulted before spelling, which
#: would answer ``start_time`` with ``start`` where the key is ``t0``. A synonym may stand for
#: several keys (the first one valid where it is used is suggested).
SYNONYMS: dict[str, tuple[str, ...]] = {
    "t0": ("start_time", "t_start", "tstart", "t_begin", "begin", "begin_time", "delay",
           "time_offset", "t_0"),
    "t_start": ("start_time", "t0", "tstart", "t_begin", "begin", "begin_time", "delay", "onset"),
    "duration": ("end_time", "stop_time", "t_end", "tend", "tf", "t_final", "final_time", "T",
                 "time", "length", "sim_time", "run_time", "move_time", "total_time", "horizon"),
    "goal": ("target", "end", "final", "stop", "q_goal", "q_final", "q_end", "q_target"),
    "start": ("q_start", "initial", "origin", "begin_position"),
    "control_dt": ("dt", "timestep", "time_step", "period", "control_period", "sample_time"),
    "physics_dt": ("physics_step", "sim_dt", "integration_dt", "substep", "integrator_dt"),
    "robot": ("urdf", "model", "urdf_path", "robot_urdf"),
    "nominal_urdf": ("nominal_model", "estimated_urdf"),
    "perturb": ("perturbation", "uncertainty", "model_error", "mismatch"),
    "seed": ("random_seed", "rng_seed"),
    "saturate": ("saturation", "clip", "clip_torque", "torque_limits", "effort_limits"),
    "amplitude": ("amp", "magnitude"),
    "omega": ("freq", "frequency", "angular_frequency", "w"),
    "controller_params": ("params", "gains", "controller_parameters"),
}

#: Synonym → the keys it may stand for (the inverse of :data:`SYNONYMS`).
_MEANS: dict[str, tuple[str, ...]] = {}
for _key, _words in SYNONYMS.items():
    for _word in _words:
        _MEANS[_word.lower()] = (*_MEANS.get(_word.lower(), ()), _key)


def did_you_mean(name: object, valid: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the valid key ``name`` is a known synonym of
    (:data:`SYNONYMS`), else the closest valid name (difflib), or ``""`` if none is close.
    """
    valid = list(valid)
    meant = [k for k in _MEANS.get(str(name).lower(), ()) if k in valid]
    close = meant or difflib.get_close_matches(str(name), valid, n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def check_name(what: str, name: object, valid: Iterable[str]) -> str:
    """``name`` if it is one of ``valid``, else :class:`UnknownNameError` listing the valid names.

    The message reads ``unknown <what> 'x'; valid: [...]`` (and a suggestion for a near miss).
    """
    valid = list(valid)
    if not isinstance(name, str) or name not in valid:
        raise UnknownNameError(f"unknown {what} {name!r}; valid: {sorted(valid)}"
                               f"{did_you_mean(name, valid)}")
    return name


def check_keys(what: str, given: Iterable[str], valid: Sequence[str],
               error: type[ParameterError] = ParameterError, noun: str = "key") -> None:
    """Raise ``error`` naming the keys of ``given`` that are not in ``valid``, and the valid ones.

    The message reads ``<what>: unknown <noun>(s) [...]; valid: [...]`` (and a suggestion).
    """
    unknown = sorted(set(given) - set(valid))
    if unknown:
        raise error(f"{what}: unknown {noun}(s) {unknown}; valid: {list(valid)}"
                    f"{did_you_mean(unknown[0], valid)}")


def keyword_names(factory: Callable[..., object]) -> tuple[str, ...]:
    """The keyword-only parameter names of ``factory``: the keys a registry entry accepts."""
    return tuple(p.name for p in inspect.signature(factory).parameters.values()
                 if p.kind is inspect.Parameter.KEYWORD_ONLY)


T = TypeVar("T", bound=type)


def strict_keywords(cls: T) -> T:
    """Class decorator: a keyword argument the constructor does not take raises
    :class:`UnknownKeywordError` naming it and the valid ones (and the closest), instead of
    Python's bare ``TypeError``. Apply it outermost (after ``@dataclass``); works for
    ``NamedTuple`` classes too (their ``__new__``).
    """
    slot = "__new__" if issubclass(cls, tuple) else "__init__"
    original = getattr(cls, slot)
    valid = [name for name, p in inspect.signature(original).parameters.items()
             if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)][1:]  # without self/cls

    @functools.wraps(original)
    def checked(first: Any, *args: Any, **kwargs: Any) -> Any:
        if kwargs:
            check_keywords(cls.__name__, kwargs, valid)
        return original(first, *args, **kwargs)

    setattr(cls, slot, checked)
    return cls


def check_keywords(owner: str, given: Iterable[str], valid: Sequence[str]) -> None:
    """Raise :class:`UnknownKeywordError` for the names of ``given`` not in ``valid``.

    The message reads ``<owner>: unknown keyword argument(s) [...]; valid: [...]``.
    """
    check_keys(owner, given, valid, UnknownKeywordError, noun="keyword argument")


def no_zero_limits(limit: np.ndarray) -> np.ndarray:
    """Effort limits (nv,) [N·m] with each 0 (a URDF's effort not given) read as no limit (inf);
    read-only, as :func:`per_joint` returns them.
    """
    out = np.where(limit > 0, limit, np.inf)
    out.setflags(write=False)
    return out


def check_steps(control_dt: float, physics_dt: float) -> int:
    """Number of physics steps per control period; error unless it is a whole number ≥ 1."""
    positive("control_dt", control_dt)
    positive("physics_dt", physics_dt)
    ratio = control_dt / physics_dt
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ParameterError(
            f"control_dt ({control_dt:g} s) must be an integer multiple of physics_dt "
            f"({physics_dt:g} s); the ratio is {ratio:g}"
        )
    return n
