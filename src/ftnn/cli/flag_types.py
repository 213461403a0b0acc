"""argparse ``type=`` functions for the number flags of every command: each value checked by
:mod:`ftnn.validation` (finite, in range, a whole number where one is meant) as it is parsed, so
that ``--fps 1e-308`` or ``--seeds`` with 23 digits is a one-line usage error (exit 2).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from ..errors import ParameterError
from ..validation import integer, real, shown

__all__ = ["count_type", "number_type"]


def count_type(flag: str, *, minimum: int = 1,
               maximum: int | None = None) -> Callable[[str], int]:
    """An argparse ``type=`` for a whole-number flag (``--seeds``, ``--workers``): digits only,
    from ``minimum`` to ``maximum`` (:func:`ftnn.validation.integer`); else a one-line usage
    error naming the flag and the value.
    """
    def parse(text: str) -> int:
        try:
            value = int(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"takes a whole number, got {shown(text)}") from None
        try:
            return integer(flag, value, minimum=minimum, maximum=maximum)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(_unflagged(flag, exc)) from None
    return parse


def number_type(flag: str, *, minimum: float | None = None,
                maximum: float | None = None) -> Callable[[str], float]:
    """An argparse ``type=`` for a number flag: finite (no ``nan``, ``inf``), in [``minimum``,
    ``maximum``] (:func:`ftnn.validation.real`); else a one-line usage error naming the flag.
    """
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"takes a number, got {shown(text)}") from None
        try:
            return real(flag, value, minimum=minimum, maximum=maximum)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(_unflagged(flag, exc)) from None
    return parse


def _unflagged(flag: str, exc: ParameterError) -> str:
    """The message of ``exc`` without its leading ``flag`` (argparse puts ``argument FLAG:`` first)."""
    return str(exc).removeprefix(f"{flag} ")
