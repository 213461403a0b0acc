"""Gaussian radial-basis-function network, eqs. (26)–(27) of Liu & Zhang (2013).

``φi(x) = exp(−‖x − ci‖² / (2 σi²))``, i = 1…m, with centres ``ci ∈ R^l`` and widths ``σi > 0``;
the network output is ``ŵ = θ̂ᵀ φ(x)`` (eq. 26) with a weight matrix ``θ̂ ∈ R^(m×n)`` that the
controller owns and adapts (eq. 47) — this module only computes the basis ``φ(x)``.

Centre layouts:

- :meth:`RBFNetwork.grid` — the full tensor grid, ``Π_j nodes_j`` nodes: only for low dimension
  (it is refused beyond :data:`MAX_GRID_NODES` nodes).
- :meth:`RBFNetwork.diagonal` — ``m`` centres spaced along the main diagonal of the box
  ``[low, high]``: ``c_i = low + (high − low) · i/(m−1)`` in every coordinate, i = 0…m−1. This is
  the layout of Liu Jinkun-style RBF controllers (one row vector of centre values shared by every
  input), and the only practical one for ``l = 2n = 14`` on a 7-joint arm (a grid with even 3 nodes
  per input would have 3¹⁴ ≈ 4.8 million nodes). Its basis functions vary mainly with the mean of
  the input coordinates (relative to the box) and decay with their spread; it is a coarse,
  low-cost approximator, which is what the paper's controller needs (Remark 5: the weights need not
  converge; the robust term absorbs the approximation error).

- :class:`JointwiseRBF` — one small network per joint on that joint's own pair of inputs
  ``(x_qi, x_vi)`` (position-like and velocity-like coordinate, normalised), every joint with the
  same ``k × k`` grid of centres on ``[−1, 1]²``: ``m = k²`` nodes per joint, ``n·k²`` in all,
  linear in the number of joints. The weight matrix ``θ̂ ∈ R^(m×n)`` is then read column by
  column: ``ŵ_i = θ̂_iᵀ φ_i(x_qi, x_vi)`` (eq. 26 with a block-diagonal θ̂).

Default width of every layout: the Euclidean distance between neighbouring centres (per axis for
the grids), so that two neighbours overlap at ``exp(−½) ≈ 0.61``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DimensionError, ParameterError
from ..validation import integer, strict_keywords

#: Largest number of nodes :meth:`RBFNetwork.grid` accepts.
MAX_GRID_NODES = 10_000


def _box(name_low: str, low: ArrayLike, name_high: str, high: ArrayLike,
         dim: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    lo = np.atleast_1d(np.asarray(low, dtype=float))
    hi = np.atleast_1d(np.asarray(high, dtype=float))
    if dim is not None:
        lo = np.broadcast_to(lo, (dim,)) if lo.size == 1 else lo
        hi = np.broadcast_to(hi, (dim,)) if hi.size == 1 else hi
    if lo.ndim != 1 or hi.shape != lo.shape:
        raise DimensionError(
            f"{name_low} and {name_high} must be 1-D of the same length, got {lo.shape} and "
            f"{hi.shape}"
        )
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ParameterError(f"{name_low} and {name_high} must be finite, got {lo} and {hi}")
    if np.any(hi <= lo):
        raise ParameterError(f"{name_high} must exceed {name_low} in every coordinate, got "
                             f"{name_low} = {lo.tolist()}, {name_high} = {hi.tolist()}")
    return np.array(lo), np.array(hi)


@strict_keywords
class RBFNetwork:
    """Gaussian RBF basis of eq. (27).

    Args:
        centers: ``c_i`` stacked, shape (m, l), finite.
        widths: ``σ_i`` > 0, shape (m,) or a scalar for every node.

    Attributes:
        centers: shape (m, l) (read-only).
        widths: shape (m,) (read-only).
        m: number of nodes; ``dim``: input dimension l.

    """

    def __init__(self, centers: ArrayLike, widths: ArrayLike) -> None:
        c = np.asarray(centers, dtype=float)
        if c.ndim != 2 or c.shape[0] < 1 or c.shape[1] < 1:
            raise DimensionError(f"RBF centers must have shape (m, l) with m, l ≥ 1, got {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ParameterError("RBF centers must be finite")
        m = c.shape[0]
        w = np.asarray(widths, dtype=float)
        if w.ndim == 0:
            w = np.full(m, float(w))
        elif w.shape != (m,):
            raise DimensionError(
                f"RBF widths must be a scalar or have shape ({m},) (one per centre), got {w.shape}"
            )
        else:
            w = w.copy()
        if not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ParameterError(f"RBF widths must be finite and > 0, got {w.tolist()}")
        c = c.copy()
        c.setflags(write=False)
        w.setflags(write=False)
        self.centers, self.widths = c, w
        self.m, self.dim = c.shape
        self._neg_inv_2s2 = -0.5 / (w * w)  # exponent factor −1/(2σ²), shape (m,)

    def features(self, x: np.ndarray) -> np.ndarray:
        """``φ(x)``, shape (m,), for one input ``x`` of shape (l,); or (N, m) for x of shape (N, l).

        Vectorised over nodes (and samples): ``exp(−‖x − c_i‖² / (2σ_i²))``.
        """
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (self.dim,) or x.ndim > 2:
            raise DimensionError(f"RBF input must have shape ({self.dim},) or (N, {self.dim}), "
                                 f"got {x.shape}")
        if x.ndim == 1:
            return self.features_unchecked(x)
        d = x[:, None, :] - self.centers  # (N, m, l)
        return np.exp(np.square(d).sum(axis=-1) * self._neg_inv_2s2)

    def features_unchecked(self, x: np.ndarray) -> np.ndarray:
        """:meth:`features` for a float array of shape (l,), without the shape check (hot path)."""
        d = x - self.centers  # (m, l)
        return np.exp(np.square(d).sum(axis=1) * self._neg_inv_2s2)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Alias of :meth:`features`."""
        return self.features(x)

    def __repr__(self) -> str:
        return f"RBFNetwork(m={self.m}, dim={self.dim})"

    @classmethod
    def grid(cls, lows: ArrayLike, highs: ArrayLike, nodes_per_dim: int | Sequence[int],
             width: float | None = None) -> RBFNetwork:
        """Centres on the full tensor grid of ``[lows, highs]`` (low dimension only).

        Args:
            lows, highs: shape (l,) box corners (highs > lows).
            nodes_per_dim: int ≥ 2, or shape (l,) ints ≥ 2, nodes along each coordinate (the
                ends included).
            width: σ shared by every node; default the largest grid spacing (so neighbours
                overlap at ≥ exp(−½) in every direction).

        """
        lo, hi = _box("lows", lows, "highs", highs)
        dim = lo.size
        k = np.asarray(nodes_per_dim, dtype=float)
        if k.ndim == 0:
            k = np.full(dim, float(k))
        if k.shape != (dim,) or not np.all(k == np.round(k)) or np.any(k < 2):
            raise ParameterError(
                f"nodes_per_dim must be an integer ≥ 2 or {dim} of them, got {nodes_per_dim!r}"
            )
        k = k.astype(int)
        total = int(np.prod(k.astype(float)))
        if total > MAX_GRID_NODES:
            raise ParameterError(
                f"a grid with nodes_per_dim = {k.tolist()} has {total} nodes (> {MAX_GRID_NODES}): "
                "use RBFNetwork.diagonal for high-dimensional inputs"
            )
        axes = [np.linspace(lo[j], hi[j], k[j]) for j in range(dim)]
        centers = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
        if width is None:
            width = float(np.max((hi - lo) / (k - 1)))
        return cls(centers, width)

    @classmethod
    def diagonal(cls, low: ArrayLike, high: ArrayLike, m: int, width: float | None = None,
                 dim: int | None = None) -> RBFNetwork:
        """``m`` centres along the diagonal of the box: ``c_i = low + (high − low) i/(m−1)``.

        Args:
            low, high: shape (l,) box corners, or scalars with ``dim``.
            m: number of nodes, ≥ 2 (the two corners included).
            width: σ shared by every node; default the distance between neighbouring centres,
                ``‖high − low‖ / (m − 1)``.
            dim: input dimension l when ``low`` and ``high`` are scalars.

        """
        lo, hi = _box("low", low, "high", high, dim)
        m = integer("the number of RBF nodes m", m, minimum=2)
        s = np.arange(m, dtype=float) / (m - 1)
        centers = lo + s[:, None] * (hi - lo)
        if width is None:
            width = float(np.linalg.norm(hi - lo)) / (m - 1)
        return cls(centers, width)


@strict_keywords
class JointwiseRBF:
    """Per-joint Gaussian networks on a ``k × k`` grid over ``[−1, 1]²`` (see the module docstring).

    Args:
        nodes: k ≥ 2, nodes per axis (the ends ±1 included); ``m = k²`` nodes per joint.
        width: σ in normalised units; default the grid spacing ``2/(k − 1)``.

    Attributes:
        m: nodes per joint (k²). ``grid``: the k node positions on each axis (read-only).

    """

    def __init__(self, nodes: int = 5, width: float | None = None) -> None:
        nodes = integer("nodes (per axis of the per-joint grid)", nodes, minimum=2)
        self.k = nodes
        self.m = self.k * self.k
        spacing = 2.0 / (self.k - 1)
        if width is not None and np.ndim(width) != 0:
            raise DimensionError(f"widths of the per-joint network must be one scalar σ, got "
                                 f"shape {np.shape(width)}")
        sigma = spacing if width is None else float(width)
        if not (np.isfinite(sigma) and sigma > 0):
            raise ParameterError(f"RBF widths must be finite and > 0, got {width!r}")
        self.width = sigma
        grid = np.linspace(-1.0, 1.0, self.k)
        grid.setflags(write=False)
        self.grid = grid
        self._col = grid[:, None]  # (k, 1)
        self._neg_inv_2s2 = -0.5 / (sigma * sigma)

    def features(self, xq: np.ndarray, xv: np.ndarray) -> np.ndarray:
        """``φ`` of every joint, shape (m, n).

        ``φ[a·k + b, i] = exp(−((xq_i − g_a)² + (xv_i − g_b)²)/(2σ²))`` with g the grid.

        Args:
            xq, xv: normalised position-like and velocity-like inputs, each shape (n,).

        """
        return self.features_stacked(np.concatenate((xq, xv)))

    def features_stacked(self, x: np.ndarray) -> np.ndarray:
        """:meth:`features` of ``x = [xq; xv]``, shape (2n,) (the hot path: one exp for both).

        A Gaussian on the grid is separable, ``exp(−(dq² + dv²)/(2σ²)) = exp(−dq²/(2σ²))
        exp(−dv²/(2σ²))``: the k one-dimensional factors of every coordinate, then their products.
        """
        n = x.shape[0] // 2
        e = np.exp(np.square(x - self._col) * self._neg_inv_2s2)  # (k, 2n)
        return self._products(e, n)

    def raw_features(self, x: np.ndarray, grid: np.ndarray, factor: np.ndarray) -> np.ndarray:
        """:meth:`features_stacked` of ``(x − o)·s`` without forming it (the hot path).

        ``((x − o) s − g)² = (x − (o + g/s))² s²``, so with ``grid, factor = raw_grid(o, s)``
        (the centres in raw units, (k, 2n), and ``−s²/(2σ²)``, (2n,)) a step costs one
        subtraction, one square, one product and one exp.
        """
        e = np.exp(np.square(x - grid) * factor)  # (k, 2n), or (B, k, 2n) for x (B, 1, 2n)
        return self._products(e, x.shape[-1] // 2)

    def raw_grid(self, offset: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(o + g/s, −s²/(2σ²))`` for :meth:`raw_features`, shapes (k, 2n) and (2n,)."""
        return offset + self._col / scale, (scale * scale) * self._neg_inv_2s2

    def _products(self, e: np.ndarray, n: int) -> np.ndarray:
        """φ (m, n) from the k one-dimensional factors of each coordinate, e (k, 2n); with
        leading batch axes, e (..., k, 2n) gives φ (..., m, n).
        """
        return (e[..., :, None, :n] * e[..., None, :, n:]).reshape(*e.shape[:-2], self.m, n)

    def __repr__(self) -> str:
        return f"JointwiseRBF(k={self.k}, m={self.m} per joint, sigma={self.width:g})"
