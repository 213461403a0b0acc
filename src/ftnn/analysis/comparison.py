"""Comparisons of controllers on one robot: the controllers compared by default, and the
comparison of saved runs (``ftnn compare a.npz b.npz ...``): the same table and figures as a
comparison of live runs, each run labelled by its provenance (controller, plant, scenario).
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ParameterError, ResultFileError
from ..io.escape import markdown_text
from ..model.units import JointUnits
from ..simulation import SimulationResult
from ..validation import strict_keywords
from . import metrics

#: Controllers compared by ``ftnn compare`` by default (and by ``examples/panda_compare.py``).
COMPARE_DEFAULT = ("nnftc", "ftc", "fidc", "computed-torque", "pd-gravity", "slotine-li")


@strict_keywords
@dataclass(frozen=True)
class RunComparison:
    """Saved runs of one robot, side by side (:func:`compare_runs`).

    ``runs`` maps each run's label to its result, ``files`` each label to the file it was read
    from (both in the order given); ``settle`` [s] starts the RMS/max error window (at most
    half of each run).
    """

    robot: str
    runs: Mapping[str, SimulationResult]
    files: Mapping[str, str]
    settle: float = 1.0

    def rows(self) -> list[dict[str, Any]]:
        """One row per run, as :func:`ftnn.analysis.tables.compare_table` and ``--json`` take them:
        ``controller`` (the label), ``status`` ("ok", or how far a diverged run was saved),
        ``metrics`` (:func:`ftnn.analysis.metrics.summary`; empty unless ok), ``us_per_step``,
        ``wall_s``, and the provenance: ``file``, ``run_controller``, ``plant`` (None if not
        recorded), ``scenario``, ``duration_s``, ``log_dt_s`` (the logging period: the metrics
        of a decimated run still see every control instant), ``message``.
        """
        rows = []
        for label, res in self.runs.items():
            ok = res.status == "ok" and res.steps >= 1
            status = "ok" if ok else f"{res.status} (saved up to t = {res.duration:.3f} s)"
            window = metrics.settle_window(res.duration, self.settle)
            rows.append({"controller": label, "status": status,
                         "metrics": metrics.summary(res, settle=window) if ok else {},
                         "us_per_step": 1e6 * res.wall_time / max(res.steps, 1),
                         "wall_s": res.wall_time, "file": self.files[label],
                         "run_controller": res.controller, "plant": res.provenance.get("plant"),
                         "scenario": res.provenance.get("scenario"),
                         "duration_s": res.duration, "log_dt_s": res.log_dt,
                         "message": res.message})
        return rows

    def windows(self) -> list[float]:
        """Where each run's RMS error window starts [s]: ``settle``, at most half the run."""
        return [metrics.settle_window(res.duration, self.settle) for res in self.runs.values()]

    @property
    def units(self) -> JointUnits:
        """The units of the runs' joints (the first run's provenance, :mod:`ftnn.model.units`)."""
        return JointUnits.of_result(next(iter(self.runs.values())))

    def text(self, rows: Sequence[Mapping[str, Any]] | None = None) -> str:
        """The printed comparison: the per-run table of sums over joints
        (:func:`ftnn.analysis.tables.compare_table`, the gains are not saved with a run), then which
        file and provenance each label stands for; Markdown (``summary.md``), every name and
        provenance string of the files escaped (:func:`~ftnn.io.escape.markdown_text`).
        """
        from .tables import compare_table, sums_heading

        rows = self.rows() if rows is None else rows
        table = compare_table(f"saved runs of robot {markdown_text(self.robot)}: {len(rows)} runs; "
                              + sums_heading(self.units), rows, self.windows(), self.units)
        legend = ["", "runs:"]
        for r, res in zip(rows, self.runs.values()):
            origin = [r["run_controller"], ", ".join(provenance_parts(res)),
                      f"{r['duration_s']:g} s"
                      + (f", logged every {res.log_dt:g} s" if res.log_every > 1 else "")]
            said = markdown_text("; ".join(p for p in origin if p))
            legend.append(f"  {markdown_text(r['controller'])}: {markdown_text(r['file'])} ({said})")
        return table + "\n" + "\n".join(legend)

    def write(self, out_dir: str | Path, text: str | None = None) -> dict[str, Path]:
        """Write ``summary.md`` (:meth:`text`) and :func:`ftnn.analysis.report.write_report`'s tables and
        figures (error, torque with the first run's effort limits, each network) into
        ``out_dir``; returns name → path of every file written.
        """
        from ..io.files import write_text
        from .report import write_report

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        files = {"summary.md": write_text(out / "summary.md",
                                          (self.text() if text is None else text) + "\n")}
        first = next(iter(self.runs.values()))
        return {**files, **write_report(out, self.runs, first.effort_limit, self.settle,
                                        title=f"{self.robot}, saved runs")}


def run_labels(results: Sequence[SimulationResult], paths: Sequence[str]) -> list[str]:
    """A unique label per run: its controller; where runs share one, the controller with what
    tells them apart: the parts of their plant and scenario summary (from the provenance) that
    differ, else the file name, else a number ``#k``.
    """
    origin = provenance_parts
    count = Counter(r.controller for r in results)
    labels = []
    for res, path in zip(results, paths):
        if count[res.controller] == 1:
            labels.append(res.controller)
            continue
        group = [origin(r) for r in results if r.controller == res.controller]
        shared = set.intersection(*(set(g) for g in group))
        differ = [", ".join(p for p in g if p not in shared) for g in group]
        mine = ", ".join(p for p in origin(res) if p not in shared)
        if all(differ) and len(set(differ)) == len(differ):
            labels.append(f"{res.controller} ({mine})")
        else:
            labels.append(f"{res.controller} ({Path(path).name})")
    seen: Counter[str] = Counter()
    unique = []
    for label in labels:
        seen[label] += 1
        unique.append(label if labels.count(label) == 1 else f"{label} #{seen[label]}")
    return unique


def provenance_parts(res: SimulationResult) -> list[str]:
    """What a run's provenance says of its setting, part by part: ``plant NAME`` (if recorded),
    then the scenario summary's parts (``perturb 0.3``, ``friction urdf``, ...), each once.
    """
    plant = res.provenance.get("plant")
    scenario = str(res.provenance.get("scenario") or "")
    parts = [*([f"plant {plant}"] if plant else []), *(p for p in scenario.split(", ") if p)]
    return list(dict.fromkeys(parts))


def _robot_of(res: SimulationResult) -> str:
    """What identifies a run's robot: its source (name or URDF path) if recorded, else its name."""
    return str(res.provenance.get("robot_source", res.robot))


def _first_difference(a: str, b: str) -> str:
    """Where two URDF texts first differ: ``line N: 'this' vs 'that'`` (stripped lines)."""
    lines_a, lines_b = a.splitlines(), b.splitlines()
    for n, (x, y) in enumerate(zip(lines_a, lines_b, strict=False), start=1):
        x, y = x.strip(), y.strip()
        if x != y:  # from a little before the first differing character, 60 of each
            col = next((i for i, (c, d) in enumerate(zip(x, y)) if c != d), min(len(x), len(y)))
            start = max(0, col - 20)
            cut = "…" if start else ""
            return (f"line {n}, column {col + 1}: {cut + x[start:start + 60]!r} vs "
                    f"{cut + y[start:start + 60]!r}")
    n = min(len(lines_a), len(lines_b)) + 1
    return f"line {n}: one text ends there"


def same_robot(res: SimulationResult, first: SimulationResult) -> str | None:
    """None if two saved runs are of one robot, else why not (a clause for a message).

    One robot: the same source (robot name or URDF path) as recorded; else, the URDF moved or was
    copied, the same URDF text saved in both runs (provenance ``urdf_text``, compared line by line
    without surrounding blanks); else, when either run has no saved text (saved before it was),
    the same joints: names, units (provenance ``joint_units``) and effort limits.
    """
    if _robot_of(res) == _robot_of(first):
        return None
    texts = [r.provenance.get("urdf_text") for r in (res, first)]
    if all(isinstance(t, str) for t in texts):
        a, b = (str(t) for t in texts)
        if [x.strip() for x in a.splitlines()] == [x.strip() for x in b.splitlines()]:
            return None
        return f"their saved URDF texts differ ({_first_difference(a, b)})"
    if _model_of(res) == _model_of(first):
        return None
    return (f"not both carry their URDF text, and their joints differ: {_model_of(res)} vs "
            f"{_model_of(first)}")


def _model_of(res: SimulationResult) -> str:
    """A run's joints as its file records them: names, units and effort limits (one line)."""
    units = res.provenance.get("joint_units") or ["?"] * len(res.joint_names)
    limits = (["none"] * len(res.joint_names) if res.effort_limit is None
              else [f"{x:g}" for x in res.effort_limit])
    return ", ".join(f"{n} [{u}, effort {e}]"
                     for n, u, e in zip(res.joint_names, units, limits, strict=False))


def compare_runs(paths: Sequence[str | os.PathLike], settle: float = 1.0) -> RunComparison:
    """Read two or more runs saved by ``ftnn run --save`` (:meth:`SimulationResult.load`) and
    put them side by side, labelled by :func:`run_labels`.

    Raises:
        ParameterError: fewer than two files.
        ResultFileError: a file that is not a saved run, or runs that cannot be compared (another
            robot, by :func:`same_robot`, or other joints), naming the two files, what differs
            and how to go on.

    """
    if len(paths) < 2:
        raise ParameterError(f"a comparison of saved runs needs two or more RUN.npz files, got "
                             f"{[str(p) for p in paths]}")
    names = [str(p) for p in paths]
    results = [SimulationResult.load(p) for p in paths]
    first, where = results[0], names[0]
    for res, path in zip(results[1:], names[1:]):
        why = same_robot(res, first)
        if why is not None:
            raise ResultFileError(
                f"{path}: a run of robot {_robot_of(res)!r}, but {where} is of "
                f"{_robot_of(first)!r}, and {why}: only runs of one robot can be compared; to "
                "compare controllers on it, save each run from one URDF (ftnn run --robot URDF "
                "--save RUN.npz), or compare them live (ftnn compare --robot URDF --controllers "
                "A,B)")
        if tuple(res.joint_names) != tuple(first.joint_names):
            raise ResultFileError(f"{path}: joints {list(res.joint_names)}, but {where} has "
                                  f"{list(first.joint_names)}: only runs of the same joints can "
                                  "be compared")
    labels = run_labels(results, names)
    return RunComparison(robot=first.robot, runs=dict(zip(labels, results)),
                         files=dict(zip(labels, names)), settle=settle)
