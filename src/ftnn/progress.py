"""Progress bars on stderr for the long commands (tqdm), silent when nobody is watching.

A :class:`Bars` hands out one callback per task, ``callback(done, total)``, which the simulation
loop (every :data:`ftnn.simulation.PROGRESS_EVERY` steps) or an export calls. When the bars are
disabled (``--json``, or stderr not a terminal) :meth:`Bars.task` returns None, so the callers
call nothing at all.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

from .validation import strict_keywords

#: A progress callback: (units done, units in all).
Callback = Callable[[int, int], None]


def wanted(json_output: bool = False, stream: Any = None) -> bool:
    """Whether to show bars: not for JSON output, and only if ``stream`` (stderr) is a terminal."""
    stream = sys.stderr if stream is None else stream
    return not json_output and bool(getattr(stream, "isatty", lambda: False)())


@strict_keywords
class Bars:
    """One tqdm bar at a time on stderr (each new task closes the previous bar).

    Args:
        enabled: Show bars (see :func:`wanted`); if False every :meth:`task` is None.

    """

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self._bar: Any = None

    def task(self, label: str, unit: str = "step") -> Callback | None:
        """A callback driving a new bar named ``label`` counting ``unit`` (``"step"``: control
        steps, ``"frame"``: viewer frames), or None when disabled.
        """
        if not self.enabled:
            return None
        self.close()
        from tqdm import tqdm

        bar = tqdm(total=None, desc=label, unit=unit, file=sys.stderr, leave=False,
                   dynamic_ncols=True, mininterval=0.2)
        self._bar = bar

        def update(done: int, total: int) -> None:
            if bar.total != total:
                bar.total = total
            bar.update(done - bar.n)

        return update

    def close(self) -> None:
        """Close the current bar, if any (idempotent)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Bars:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
