"""The runs of a sweep: every combination of controller, perturbation level, disturbance
amplitude and seed, each a complete :class:`~ftnn.scenario.Scenario`.

A run is seeded from its own parameters only (``seed`` seeds the perturbed nominal model and any
noise disturbance), so its result does not depend on the engine, the worker or the order in
which runs are taken. The same seed at every level and for every controller perturbs along the
same random direction (common random numbers: differences between controllers or levels are not
sampling noise of the models).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import json
from collections.abc import Container, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, overload

import numpy as np

from ..errors import FtnnError, ParameterError
from ..frozen import thaw
from ..io.files import json_ready
from ..scenario import Scenario
from ..scenario.record import spec_type
from ..validation import integer, strict_keywords


@strict_keywords
@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes:
        index: Position in the sweep (0-based); names the run's files.
        label: The controller label (a key of the sweep's base scenarios).
        perturb: Relative perturbation level of the nominal model, in [0, 1).
        amplitude: Disturbance amplitude (noise: std) [N·m], or None (the scenario's).
        seed: Seed of the perturbation and of noise.
        scenario: The complete scenario of the run.

    """

    index: int
    label: str
    perturb: float
    amplitude: float | None
    seed: int
    scenario: Scenario


def with_amplitude(scenario: Scenario, amplitude: float) -> Scenario:
    """``scenario`` with its disturbance's amplitude (a noise disturbance: its std) [N·m].

    Raises:
        ParameterError: the scenario has no disturbance to scale.

    """
    kind = spec_type("disturbance", scenario.disturbance)
    if kind == "none":
        raise ParameterError("a disturbance amplitude needs a disturbance (sine, step or noise) "
                             "in the scenario or --disturbance")
    spec = dict(scenario.disturbance)
    spec["std" if kind == "noise" else "amplitude"] = float(amplitude)
    return scenario.replace(disturbance=spec)


@strict_keywords
class Plan(Sequence[RunSpec]):
    """Every (label, level, amplitude, seed) run of a sweep, in that nesting order, built on
    demand: run ``i`` is computed from ``i`` alone, so a plan of a billion runs takes the memory
    of one (see :func:`plan`).
    """

    def __init__(self, bases: Mapping[str, Scenario], seeds: int,
                 levels: Sequence[float], amplitudes: Sequence[float] | None = None) -> None:
        self.bases = dict(bases)
        self.labels = list(self.bases)
        self.seeds = int(seeds)
        self.levels = [float(x) for x in levels]
        self.amplitudes: list[float] | None = (None if not amplitudes
                                               else [float(a) for a in amplitudes])
        self._scaled: dict[tuple[str, float | None], Scenario] = {
            (label, a): base if a is None else with_amplitude(base, a)
            for label, base in self.bases.items() for a in self._amplitudes()}

    def _amplitudes(self) -> list[float | None]:
        return list(self.amplitudes) if self.amplitudes is not None else [None]

    @property
    def per_label(self) -> int:
        """The runs of one controller label (levels × amplitudes × seeds)."""
        return len(self.levels) * len(self._amplitudes()) * self.seeds

    def __len__(self) -> int:
        return len(self.labels) * self.per_label

    @overload
    def __getitem__(self, i: int) -> RunSpec: ...

    @overload
    def __getitem__(self, i: slice) -> list[RunSpec]: ...

    def __getitem__(self, i: int | slice) -> RunSpec | list[RunSpec]:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        n = len(self)
        index = int(i) + n if i < 0 else int(i)
        if not 0 <= index < n:
            raise IndexError(f"run {i} of a sweep of {n} runs")
        rest, seed = divmod(index, self.seeds)
        rest, a = divmod(rest, len(self._amplitudes()))
        label_i, level_i = divmod(rest, len(self.levels))
        label, level = self.labels[label_i], self.levels[level_i]
        amplitude = None if self.amplitudes is None else self.amplitudes[a]
        s = self._scaled[label, amplitude].replace(perturb=level, seed=seed)
        return RunSpec(index=index, label=label, perturb=level, amplitude=amplitude, seed=seed,
                       scenario=s)

    def __iter__(self) -> Iterator[RunSpec]:
        return (self[i] for i in range(len(self)))

    def label_range(self, label: str) -> range:
        """The indices of ``label``'s runs (contiguous)."""
        start = self.labels.index(label) * self.per_label
        return range(start, start + self.per_label)

    def chunks(self, workers: int, max_batch: int = 128,
               skip: Container[int] = ()) -> Iterator[list[int]]:
        """The indices of each job, lazily: runs of one label together, at most ``max_batch``
        per job and at least ``workers`` jobs in all (the split of :func:`ftnn.sweep.jobs`); a
        resumed sweep leaves out the runs in ``skip`` and keeps the job size of the whole plan.
        """
        per_label = -(-workers // max(len(self.labels), 1))
        g = self.per_label
        n_jobs = max(min(per_label, g), -(-g // max_batch))
        size = -(-g // n_jobs)
        for label in self.labels:
            chunk: list[int] = []
            for i in self.label_range(label):
                if i in skip:
                    continue
                chunk.append(i)
                if len(chunk) == size:
                    yield chunk
                    chunk = []
            if chunk:
                yield chunk

    def key(self) -> dict[str, Any]:
        """What defines the sweep's runs, as plain JSON values (a resumed sweep must match):
        the runs, every label's complete scenario, and ``inputs`` (:func:`input_digests`: the
        SHA-256 of every file the scenarios read, and ftnn's version).
        """
        return json.loads(json.dumps(json_ready(thaw({
            "runs": len(self), "seeds": self.seeds, "levels": self.levels,
            "amplitudes": self.amplitudes,
            "scenarios": {label: {f.name: getattr(s, f.name) for f in dataclasses.fields(s)}
                          for label, s in self.bases.items()},
            "inputs": input_digests(self.bases.values())}))))


def ftnn_version() -> str:
    """The installed ftnn's version (``unknown`` when run from a tree that is not installed)."""
    try:
        return importlib.metadata.version("ftnn")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - a bare source tree
        return "unknown"


def input_digests(scenarios: Iterable[Scenario]) -> dict[str, Any]:
    """What a sweep's runs read besides their scenarios: ``ftnn`` (the version) and ``files``,
    each file as the scenario names it → ``sha256:<hex>`` of its bytes: the robot's URDF (bundled,
    example-robot-data or a path), the ``nominal_urdf`` and a ``file`` reference's ``path``. A
    file that cannot be resolved or read is ``missing`` (its run will say why when it builds).
    """
    from ..robot.sources import resolve

    files: dict[str, str] = {}
    for s in scenarios:
        named: list[tuple[str, bool]] = [(str(s.robot), True)]
        if s.nominal_urdf is not None:
            named.append((str(s.nominal_urdf), True))
        if spec_type("reference", s.reference) == "file" and "path" in s.reference:
            named.append((str(s.reference["path"]), False))
        for spec, robot in named:
            try:
                path = resolve(spec)[1] if robot else Path(spec).resolve()
                files[spec] = "sha256:" + hashlib.sha256(path.read_bytes()).hexdigest()
            except (FtnnError, OSError):
                files[spec] = "missing"
    return {"ftnn": ftnn_version(), "files": dict(sorted(files.items()))}


def plan(bases: Mapping[str, Scenario], seeds: int, levels: Sequence[float],
         amplitudes: Sequence[float] | None = None) -> Plan:
    """Every (label, level, amplitude, seed) run, in that nesting order, as a lazy
    :class:`Plan` (a sequence of :class:`RunSpec` built when read).

    Args:
        bases: Controller label → its base scenario (perturb, seed and amplitude are set here).
        seeds: Number of seeds per combination, ≥ 1 (seeds 0 … seeds − 1).
        levels: Perturbation levels, each in [0, 1).
        amplitudes: Disturbance amplitudes [N·m]; None keeps each scenario's.

    """
    if not bases:
        raise ParameterError("a sweep needs at least one controller")
    integer("seeds", seeds)
    if not levels:
        raise ParameterError("a sweep needs at least one perturbation level")
    for level in levels:
        if not np.isfinite(level) or not 0.0 <= level < 1.0:
            raise ParameterError(f"perturbation level must lie in [0, 1), got {level!r}")
    for a in amplitudes or ():
        if not np.isfinite(a) or a < 0:
            raise ParameterError(f"disturbance amplitude must be finite and ≥ 0, got {a!r}")
    return Plan(bases, seeds, levels, amplitudes)
