"""``ftnn bench``: where a single run spends its time, in one process and one run.

:mod:`.measure` (the timers, the bare loop, the bench scenario), :mod:`.suite` (:func:`run_bench`
and its records), :mod:`.report` (:func:`format_bench`); docs/performance.md has the results.

May import: analysis, scenario, simulation and below.
"""

from .measure import bare_loop, bare_scenario, bench_scenario, interleaved
from .report import format_bench
from .suite import BenchResult, LoopTiming, StepTiming, run_bench

__all__ = ["BenchResult", "LoopTiming", "StepTiming", "bare_loop", "bare_scenario", "bench_scenario",
           "format_bench", "interleaved", "run_bench"]
