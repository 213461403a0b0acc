"""Validation helpers shared by every parameter record: messages name the parameter and the value,
and an unknown name or key lists the valid ones (with a "did you mean" for a near miss).
"""

from __future__ import annotations

import difflib
import functools
import inspect
import os
import stat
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


def numeric(name: str, value: Any, what: str = "numbers") -> np.ndarray:
    """``value`` as a float array (any shape) if it holds real numbers only: no bool (``true``
    is not 1), no text (``"5"``), no None, not ragged; else a ParameterError naming ``name``,
    saying ``what`` was expected and showing the value (cut short).
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError, RecursionError):
        raw = np.asarray(None)
    if raw.dtype.kind == "b":
        raise ParameterError(f"{name} must be {what}, got {shown(value)} (true/false is not a "
                             "number)")
    if raw.dtype.kind not in "iuf":  # texts ("5"), None, ragged or nested lists
        raise ParameterError(f"{name} must be {what}, got {shown(value)}")
    if not isinstance(value, np.ndarray) and raw.ndim and any(
            isinstance(x, (bool, np.bool_)) for x in np.asarray(value, dtype=object).ravel()):
        raise ParameterError(f"{name} must be {what}, got {shown(value)} (true/false is not a "
                             "number)")  # [1.0, True] would read as [1.0, 1.0]
    return raw.astype(float)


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
    arr = numeric(name, value, "a number or one number per joint")
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    elif arr.shape != (nv,):
        raise DimensionError(f"{name} must be a scalar or have shape ({nv},), got {arr.shape}")
    else:
        arr = arr.copy()
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {shown(arr.tolist())}")
    if minimum is not None:
        bad = arr <= minimum if strict else arr < minimum
        if np.any(bad):
            rel = ">" if strict else "≥"
            raise ParameterError(f"{name} must be {rel} {minimum:g}, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)`` for a message, cut to ``limit`` characters (with the full length said),
    so that a value of a megabyte or nested 20,000 deep still gives one short line.
    """
    try:
        text = repr(value)
    except RecursionError:
        text = f"<a {type(value).__name__} nested too deeply to show>"
    if len(text) <= limit:
        return text
    return f"{text[:limit]}… ({len(text):,} characters)"


def _not_a_number(name: str, value: Any) -> str | None:
    """Why ``value`` is not a real number for ``name`` though ``float`` would take it (a bool, a
    text), or None.
    """
    if isinstance(value, (bool, np.bool_)):
        return f"{name} must be a number, got {value!r} (true/false is not a number)"
    if isinstance(value, (str, bytes)):
        return f"{name} must be a number, got the text {shown(value)} (write it without quotes)"
    return None


def _float(name: str, value: Any) -> float:
    """``float(value)``, or the ParameterError of a value that is not a number (an int beyond
    float's range is ±inf).
    """
    said = _not_a_number(name, value)
    if said:
        raise ParameterError(said)
    try:
        return float(value)
    except OverflowError:
        return float("inf") if value > 0 else float("-inf")
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {shown(value)}") from None


def real(name: str, value: Any, *, minimum: float | None = None, maximum: float | None = None,
         strict: bool = False, why: str = "") -> float:
    """A finite real number (not a bool, not a text), as float, in [``minimum``, ``maximum``]
    (``minimum`` excluded when ``strict``); else a ParameterError naming ``name`` and the value,
    with ``why`` (e.g. ``" (the Nyquist rate)"``) after a bound it breaks.
    """
    x = _float(name, value)
    if not np.isfinite(x):
        raise ParameterError(f"{name} must be finite, got {shown(value)}")
    if minimum is not None and (x < minimum or (strict and x == minimum)):
        raise ParameterError(f"{name} must be {'>' if strict else '≥'} {minimum:g}{why}, "
                             f"got {shown(value)}")
    if maximum is not None and x > maximum:
        raise ParameterError(f"{name} must be at most {maximum:g}{why}, got {shown(value)}")
    return x


def integer(name: str, value: Any, minimum: int = 1, maximum: int | None = None) -> int:
    """A whole number in [``minimum``, ``maximum``] (not a bool), as int; else a ParameterError
    naming it.
    """
    try:
        ok = not isinstance(value, (bool, np.bool_)) and int(value) == value and value >= minimum
    except (TypeError, ValueError, OverflowError):  # OverflowError: int(inf)
        ok = False
    if not ok:
        raise ParameterError(f"{name} must be an integer ≥ {minimum}, got {shown(value)}")
    if maximum is not None and value > maximum:
        raise ParameterError(f"{name} must be an integer from {minimum} to {maximum:,}, got "
                             f"{shown(value)}")
    return int(value)


def positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """A finite positive scalar (or non-negative with ``allow_zero``); a bool or a text is not one."""
    x = _float(name, value)
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        rel = "≥ 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} must be finite and {rel}, got {shown(value)}")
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


def path_kind(path: str | os.PathLike[str]) -> str:
    """What ``path`` is, for a message: ``"a file"``, ``"missing"``, ``"a directory"``,
    ``"a character device"`` (``/dev/zero``), ``"a FIFO (named pipe)"``, ``"a socket"``,
    ``"a block device"``, or ``"unreadable (<reason>)"`` (a name too long, a loop of links).
    Only the file's status is read, never its content (a FIFO would block).
    """
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "missing"
    except OSError as exc:
        return f"unreadable ({exc.strerror or exc})"
    for test, kind in ((stat.S_ISREG, "a file"), (stat.S_ISDIR, "a directory"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISBLK, "a block device")):
        if test(mode):
            return kind
    return "not a regular file"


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


#: Most control periods one run may count (10⁹: 11.6 days at 1 kHz, a log of some 100 GB that no
#: memory holds). Beyond it a duration is a typo (``1e9``, ``1e308``), never a run.
MAX_STEPS = 10**9

#: Most physics steps per control period: a smaller physics step (``1e-308``) would never end.
MAX_SUBSTEPS = 10**6


def check_steps(control_dt: float, physics_dt: float) -> int:
    """Number of physics steps per control period; error unless it is a whole number from 1 to
    :data:`MAX_SUBSTEPS`.
    """
    positive("control_dt", control_dt)
    positive("physics_dt", physics_dt)
    ratio = control_dt / physics_dt
    if not ratio <= MAX_SUBSTEPS + 0.5:  # inf (5e-324) too
        raise ParameterError(
            f"physics_dt ({physics_dt:g} s) gives "
            f"{f'{ratio:.3g}' if ratio < np.inf else 'beyond 1e+308'} physics steps per control period "
            f"({control_dt:g} s), more than the {MAX_SUBSTEPS:,} allowed: take physics_dt ≥ "
            f"{control_dt / MAX_SUBSTEPS:g} s"
        )
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ParameterError(
            f"control_dt ({control_dt:g} s) must be an integer multiple of physics_dt "
            f"({physics_dt:g} s); the ratio is {ratio:g}"
        )
    return n


def control_steps(duration: float, control_dt: float) -> int:
    """Number of control periods in ``duration`` [s]: a whole number from 1 to :data:`MAX_STEPS`.

    Raises:
        ParameterError: naming the duration, the period and the count.

    """
    positive("duration", duration)
    positive("control_dt", control_dt)
    ratio = duration / control_dt
    if not ratio <= MAX_STEPS:  # inf (1e308 s, or a period of 1e-308 s) too
        raise ParameterError(
            f"duration ({duration:g} s) is {f'{ratio:.3g}' if ratio < np.inf else 'beyond 1e+308'} "
            f"control periods of {control_dt:g} s, more than the {MAX_STEPS:.0e} a run may "
            "count: shorten it or lengthen control_dt"
        )
    n_steps = int(round(ratio))
    if n_steps < 1 or abs(n_steps * control_dt - duration) > 1e-9 * duration:
        raise ParameterError(f"duration ({duration:g} s) must be a whole number (≥ 1) of "
                             f"control periods ({control_dt:g} s)")
    return n_steps
