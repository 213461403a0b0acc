"""Liu & Zhang (2013): the paper's presets, the batch runner, Table 1, file output, sensitivity.

One job per module: :mod:`.presets` (the Section 5.1/5.2 scenarios, parameters, :data:`CHOICES`,
:data:`PAPER_TABLE1`), :mod:`.experiment` (Section 5.2 with and without sensing, at 2 and 1 ms),
:mod:`.runner` (:func:`run_paper`), :mod:`.table` (Table 1 rows and
formatting), :mod:`.output` (:func:`write_outputs`), :mod:`.sensitivity` (the sensitivity study).
Everything is re-exported here, so ``ftnn.paper.<name>`` works for each.

May import: analysis, scenario, simulation and below.
"""

from .experiment import PERIODS, SENSING, sensing_markdown, sensing_study
from .output import write_outputs, write_sensing
from .presets import (
    CHOICES,
    EXPERIMENT_SENSORS,
    FIDC_PARAMS,
    NETWORK_KEYS,
    NNFTC_PARAMS,
    NNFTC_STATE_PARAMS,
    PAPER_TABLE1,
    VARIANTS,
    scenario,
)
from .runner import PaperRun, run_paper
from .sensitivity import SENSITIVITY, sensitivity, sensitivity_markdown
from .table import (
    SAMPLE_DT,
    TABLE_HEADER,
    experiment_summary,
    joint_numbers,
    ordering,
    ordering_line,
    table1,
    table1_csv,
    table1_markdown,
)

__all__ = [
    "CHOICES", "EXPERIMENT_SENSORS", "FIDC_PARAMS", "PERIODS", "SENSING", "sensing_markdown",
    "sensing_study", "NETWORK_KEYS", "NNFTC_PARAMS", "NNFTC_STATE_PARAMS", "PAPER_TABLE1",
    "SAMPLE_DT", "VARIANTS", "ordering_line",
    "SENSITIVITY", "TABLE_HEADER", "PaperRun", "experiment_summary", "joint_numbers", "ordering",
    "run_paper", "scenario", "sensitivity", "sensitivity_markdown", "table1", "table1_csv",
    "table1_markdown", "write_outputs", "write_sensing",
]
