"""Where the closed loop's samples go: the one place a control instant is recorded.

:func:`ftnn.simulation.loop.closed_loop` hands every control instant to a :class:`Recorder`
(:meth:`Recorder.put`; the reference a chunk at a time, :meth:`Recorder.put_reference`), which
buffers :data:`CHUNK` instants at full rate. When the buffer is
full (and once the loop ends) the chunk is reduced at once:

- the running indices (:data:`INDICES`) are brought up to each kept instant from *every*
  instant of the chunk, so that IAE, ITAE, ISV, the sample sums, the RMS and maximum of the
  error and the chattering of a run are the same whatever its logging period;
- every ``every``-th instant (k = 0, every, 2·every, …) is kept: its arrays, the error
  ``q ⊖ q_ref`` and error rate ``v − v_ref``, what ``derive`` adds (the plant's q̈, friction and
  τd of :func:`ftnn.simulation.simulate`), the diagnostics logged with it, and the indices up to
  it go to the :class:`Sink` (in memory, or a file streamed as the run goes:
  :class:`ftnn.io.stream_file.StreamWriter`).

Memory is the chunk (:data:`CHUNK` rows of the loop's arrays) plus what the sink keeps: in
memory, the kept rows only (:func:`ftnn.simulation.loop.log_size`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from ..validation import strict_keywords

#: Control instants buffered at full rate before a chunk is reduced and its kept rows logged.
CHUNK = 2048

#: What the loop gives each instant, in :meth:`Recorder.put`'s order; q and q_ref have nq columns.
FIELDS = ("q", "v", "q_ref", "v_ref", "a_ref", "tau", "tau_applied")

#: The running indices logged with each kept instant k_i (arrays (…, nv)), each over the control
#: instants since the previous kept one, (k_{i−1}, k_i] (row 0: instant 0 alone): sums
#: (``sum_*``: ``|e_j|``, ``t_j |e_j|``, ``e_j²``, applied ``τ_j²``, ``|τ_j − τ_{j−1}|`` of the
#: commanded τ, and the count of held instants whose commanded ``|τ_j|`` passed the effort
#: limit) and maxima (``max_*``: ``|e_j|``, applied ``|τ_j|``, commanded ``|τ_j|`` over the
#: held instants, j < N). :mod:`ftnn.analysis.metrics` reads a decimated run's indices from
#: them: a window starting on a kept instant sums its rows, without the cancellation of
#: running totals.
INDICES = ("sum_abs_error", "sum_t_abs_error", "sum_error_sq", "sum_tau_applied_sq",
           "sum_tau_variation", "sum_beyond_limit", "max_abs_error", "max_abs_tau_applied",
           "max_abs_tau")


class Sink(Protocol):
    """Where the kept rows go, in order (a chunk's rows at a time)."""

    def append(self, rows: Mapping[str, np.ndarray]) -> None:
        """Add the rows of each array (first axis = kept instant)."""

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array appended so far, by name."""


@strict_keywords
class MemorySink:
    """The kept rows in arrays of ``rows`` rows allocated at their first append."""

    def __init__(self, rows: int) -> None:
        self._rows, self._fill = rows, 0
        self._arrays: dict[str, np.ndarray] = {}

    def append(self, rows: Mapping[str, np.ndarray]) -> None:
        """Copy ``rows`` after those appended before."""
        m = 0
        for name, block in rows.items():
            arr = self._arrays.get(name)
            if arr is None:
                arr = self._arrays[name] = np.zeros((self._rows, *block.shape[1:]))
            m = len(block)
            arr[self._fill:self._fill + m] = block
        self._fill += m

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays, cut to the rows appended."""
        return {name: arr[:self._fill] for name, arr in self._arrays.items()}


@strict_keywords
class Recorder:
    """The loop's record of ``n`` control instants at ``control_dt``, every ``every``-th kept.

    Args:
        n: Control instants of the run (N+1).
        every: Logging period in control periods (≥ 1).
        control_dt: Control period [s].
        shapes: Each of :data:`FIELDS` → the shape of one instant's value ((nv,) or (B, nv)).
        record: The names kept: of :data:`FIELDS`, and ``error``/``error_rate``.
        difference: ``difference(q_ref, q)`` → ``q ⊖ q_ref`` over rows ((m, nq) → (m, nv)).
        sink: Where kept rows go.
        derive: ``derive(t, kept)`` → more arrays of the kept rows (``kept``: each field's rows,
            the diagnostics as ``diag_<name>``), or None.
        indices: Keep the running :data:`INDICES` (as ``index_<name>``).
        limit: The effort limits (nv,) or (B, nv) [N·m] of ``sum_beyond_limit`` (0 or ∞: none
            on that joint); None: no limit.
        batch: Runs stepped together (1: a single run, whose values have no batch axis).

    ``recorded[i]`` is run i's instants that count (those before its fault; the loop lowers
    it): read at each reduction, so that a run of a batch stops adding to its indices when it
    diverges.

    """

    def __init__(self, n: int, every: int, control_dt: float, shapes: Mapping[str, tuple[int, ...]],
                 record: Sequence[str], difference: Callable[[np.ndarray, np.ndarray], np.ndarray],
                 sink: Sink, *, derive: Callable[[np.ndarray, dict[str, np.ndarray]],
                                                 Mapping[str, np.ndarray]] | None = None,
                 indices: bool = True, limit: np.ndarray | None = None,
                 batch: int = 1) -> None:
        self.n, self.every, self.dt, self.sink = n, every, control_dt, sink
        self._difference, self._derive, self._indices = difference, derive, indices
        self._record = tuple(record)
        chunk = min(CHUNK, n)
        #: The chunk's rows, one array per :data:`FIELDS` entry (the loop writes ``rows[i][j]``).
        self.rows = [np.zeros((chunk, *shapes[name])) for name in FIELDS]
        self.start = 0  # the instant of the chunk's row 0
        self._chunk = chunk
        self._diags: dict[str, np.ndarray] = {}
        self._diag_keys: tuple[str, ...] = ()
        self._diag_logs: list[np.ndarray] | None = None
        self._block: np.ndarray | None = None  # the kept instants' copies of _source
        self._source: np.ndarray | None = None  # the controller's rows (diagnostic_rows)
        self._block_index: dict[str, tuple[int, ...]] = {}
        self._kept_diags = 0
        self.recorded = [n] * batch
        nv = shapes["v"]
        self._carry = {name: np.zeros(nv) for name in INDICES}
        self._last_tau: np.ndarray | None = None
        self._appended = False
        self._limit = None if limit is None else np.where(
            (np.asarray(limit) > 0) & np.isfinite(limit), np.asarray(limit, float), np.inf)

    @property
    def chunk(self) -> int:
        """Instants buffered before a reduction: chunk c holds the instants c·chunk … (c+1)·chunk − 1."""
        return self._chunk

    def put_reference(self, q_ref: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray) -> None:
        """The reference of the chunk's instants at once, from its first (:attr:`start`) on:
        ``q_ref`` (m, nq), ``v_ref`` and ``a_ref`` (m, nv), m ≤ :attr:`chunk` (shared by a
        batch's runs). Call it when a chunk starts, before that chunk's :meth:`put`.
        """
        rows = self.rows
        for arr, block in ((rows[2], q_ref), (rows[3], v_ref), (rows[4], a_ref)):
            m = len(block)
            arr[:m] = block.reshape(m, *(1,) * (arr.ndim - 2), block.shape[-1])

    def put(self, k: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
            tau_applied: np.ndarray) -> None:
        """Record instant ``k`` (the next one): the state and the torques (the reference came
        with :meth:`put_reference`). The indices need q, τ and the applied τ of every instant;
        v (and the controller's rows, :meth:`diagnostic_rows`) are copied at the kept
        instants only.
        """
        j = k - self.start
        rows = self.rows  # one statement per field: this runs every control period
        rows[0][j] = q
        rows[5][j] = tau
        rows[6][j] = tau_applied
        if self.every == 1 or k % self.every == 0:
            rows[1][j] = v
            if self._block is not None:
                i = self._kept_diags
                self._block[i] = self._source
                self._kept_diags = i + 1
        if j == self._chunk - 1:
            self.reduce(k + 1)

    def put_diagnostics(self, diagnostics: Mapping[str, Any]) -> None:
        """The diagnostics of the kept instant about to be :meth:`put` (call only when it is
        kept). A controller returns the same keys every call, so after the first the values
        are copied in the order of its keys, checked against the first call's.
        """
        i = self._kept_diags
        logs = self._diag_logs
        if logs is not None and tuple(diagnostics) == self._diag_keys:
            for logged, val in zip(logs, diagnostics.values()):
                logged[i] = val
        else:
            for key, val in diagnostics.items():
                if key not in self._diags:
                    self._diags[key] = np.zeros((self._chunk // self.every + 1, *np.shape(val)))
                self._diags[key][i] = val
            self._diag_keys = tuple(diagnostics)
            self._diag_logs = [self._diags[key] for key in self._diag_keys]
        self._kept_diags = i + 1

    def diagnostic_rows(self, rows: np.ndarray, index: Mapping[str, tuple[int, ...]]) -> None:
        """Log the diagnostics from ``rows``, the array the controller overwrites in place each
        step (:meth:`ftnn.controllers.Controller.diagnostic_rows`; ``index``: each
        diagnostic's name → its index in ``rows``): :meth:`put` copies it at each kept instant
        (one assignment), instead of :meth:`put_diagnostics`' mappings.
        """
        self._block = np.zeros((self._chunk // self.every + 1, *rows.shape))
        self._block_index = dict(index)
        self._source = rows

    def finish(self, end: int) -> None:
        """:meth:`reduce` the instants left, up to ``end``; a run that kept none (it failed at
        its first instant) still gets each array, with no rows.
        """
        self.reduce(end)
        if not self._appended:
            rows = {name: arr[:0] for name, arr in zip(FIELDS, self.rows)}
            out = {"t": np.zeros(0)}
            out.update({name: rows[name] for name in FIELDS if name in self._record})
            lead_nv = rows["v"].shape[1:]
            out.update({name: np.zeros((0, *lead_nv)) for name in ("error", "error_rate")
                        if name in self._record})
            if self._derive is not None:
                out.update(self._derive(out["t"], rows))
            self.sink.append(out)

    def keeps(self, k: int) -> bool:
        """Whether instant ``k`` is logged."""
        return k % self.every == 0

    def reduce(self, end: int) -> None:
        """Reduce the instants ``start … end − 1`` buffered: indices, then the kept rows to the
        sink; the chunk starts again at ``end``.
        """
        m = end - self.start
        if m <= 0:
            return
        ks = self.start + np.arange(m)
        kept = np.flatnonzero(ks % self.every == 0)
        # the kept rows as a slice (views, not copies: the sink copies what it keeps)
        sel = slice(int(kept[0]) if len(kept) else m, m, self.every)
        rows = {name: arr[:m] for name, arr in zip(FIELDS, self.rows)}
        need_error = self._indices or "error" in self._record
        error = self._error(rows["q_ref"], rows["q"]) if need_error else None
        out: dict[str, np.ndarray] = {"t": ks[sel] * self.dt}
        for name in FIELDS:
            if name in self._record:
                out[name] = rows[name][sel]
        if "error" in self._record and error is not None:
            out["error"] = error[sel]
        if "error_rate" in self._record:
            out["error_rate"] = rows["v"][sel] - rows["v_ref"][sel]
        diags = {f"diag_{key}": arr[:len(kept)] for key, arr in self._diags.items()}
        if self._block is not None:
            block = self._block[:len(kept)]
            for key, index in self._block_index.items():
                column = block
                for i in index:  # row[index] of every kept row
                    column = column[:, i]
                diags[f"diag_{key}"] = column
        out.update(diags)
        if self._derive is not None and len(kept):
            kept_rows = {name: rows[name][sel] for name in FIELDS}
            out.update(self._derive(out["t"], {**kept_rows, **diags}))
        if self._indices and error is not None:
            out.update(self._reduce_indices(ks, kept, error, rows["tau"], rows["tau_applied"]))
        if len(kept):
            self.sink.append(out)
            self._appended = True
        self.start, self._kept_diags = end, 0

    def _error(self, q_ref: np.ndarray, q: np.ndarray) -> np.ndarray:
        lead = q.shape[:-1]
        e = self._difference(q_ref.reshape(-1, q.shape[-1]), q.reshape(-1, q.shape[-1]))
        return e.reshape(*lead, e.shape[-1])

    def _reduce_indices(self, ks: np.ndarray, kept: np.ndarray, error: np.ndarray,
                        tau: np.ndarray, applied: np.ndarray) -> dict[str, np.ndarray]:
        """The indices of each kept row of the chunk, from every row of it."""
        shape = (-1, *(1,) * (error.ndim - 1))
        t = (ks * self.dt).reshape(shape)
        abs_e, abs_tau = np.abs(error), np.abs(tau)
        previous = tau[:1] if self._last_tau is None else self._last_tau[None]
        variation = np.abs(np.diff(np.concatenate((previous, tau)), axis=0))
        self._last_tau = tau[-1].copy()
        held = (ks < self.n - 1).reshape(shape)  # the last instant's τ is never applied
        beyond = ((abs_tau > self._limit) & held if self._limit is not None
                  else np.zeros(abs_tau.shape, dtype=bool))
        terms = {"sum_abs_error": abs_e, "sum_t_abs_error": t * abs_e,
                 "sum_error_sq": error**2, "sum_tau_applied_sq": applied**2,
                 "sum_tau_variation": variation, "sum_beyond_limit": beyond.astype(float),
                 "max_abs_error": abs_e, "max_abs_tau_applied": np.abs(applied),
                 "max_abs_tau": np.where(held, abs_tau, 0.0)}
        if error.ndim == 3:  # a batch: only the instants that count
            valid = (ks[:, None] < np.array(self.recorded)[None, :])[:, :, None]
            terms = {k: np.where(valid, x, 0.0) for k, x in terms.items()}
        out: dict[str, np.ndarray] = {}
        for name, x in terms.items():
            ufunc = np.maximum if name.startswith("max_") else np.add
            carry = self._carry[name]
            if len(kept):  # row i: the instants (kept[i − 1], kept[i]], the first with the carry
                starts = np.concatenate(([0], kept[:-1] + 1))
                block = ufunc.reduceat(x[:kept[-1] + 1], starts, axis=0)
                block[0] = ufunc(block[0], carry)
                out[f"index_{name}"] = block
                rest = x[kept[-1] + 1:]
                self._carry[name] = ufunc.reduce(rest, axis=0) if len(rest) else np.zeros_like(carry)
            else:
                self._carry[name] = ufunc(carry, ufunc.reduce(x, axis=0))
        return out
