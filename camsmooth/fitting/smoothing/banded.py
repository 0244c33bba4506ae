"""Banded linear algebra of the penalised fits: the curve's basis at the samples, the
divided-difference penalty on (irregular) knots, and the normal equations, assembled in O(N).

The fit minimises ``sum_i w_i |B x - y|_i^2 + lam sum_r h_r c_r |(D x)_r|^2``: ``B`` is the
banded basis of the Hermite-Bessel curve (four keys per sample), ``D`` the ``order``-th divided
difference of the keys (a derivative estimate on any knot spacing), ``h_r`` the mean knot step
under row ``r`` and ``c_r`` a per-row factor (zero across a gap, below one where a level is
relaxed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solveh_banded

from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.sbezier import BLOCK
from camsmooth.errors import CamsmoothError
from camsmooth.vocabulary import EndCondition

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Basis:
    """``B`` of the Hermite-Bessel curve: sample ``i`` depends on keys ``cols[i, :]``."""

    cols: NDArray[np.intp]  # (N, width) key indices (clipped; unused slots have value 0)
    vals: Array  # (N, width): 4 from hermite_basis, fewer after compact()
    n_keys: int

    def compact(self) -> Basis:
        """The same ``B`` in the fewest slots per row: each row's non-zero values first (in
        order), as many slots as the fullest row needs. A sample at a knot depends on that
        key alone, so with a knot on every frame ``B`` is a single slot per row and the
        normal equations' data part is diagonal: every assembly and product is then a
        quarter of the work, with the same sums (only exact zeros are dropped)."""
        nonzero = self.vals != 0
        width = max(int(nonzero.sum(axis=1).max(initial=0)), 1)
        if width >= self.vals.shape[1]:
            return self
        slots = np.argsort(~nonzero, axis=1, kind="stable")[:, :width]
        rows = np.arange(len(self.vals))[:, None]
        return Basis(self.cols[rows, slots], self.vals[rows, slots], self.n_keys)


def hermite_basis(knots: Array, times: Array, end: EndCondition,
                  breaks: NDArray[np.intp] | None = None) -> Basis:
    """The banded basis of :class:`HermiteCurve` (Bessel tangents) on ``knots`` at ``times``.

    The curve is linear in its keys and a sample only sees four of them, so five curves with
    every fifth key set to one (no two of a colour share a sample) give all of ``B``.
    """
    k = len(knots)
    seg = np.clip(np.searchsorted(knots, times, side="right") - 1, 0, k - 2)
    cols = seg[:, None] + np.arange(-1, 3)[None, :]
    valid = (cols >= 0) & (cols < k)
    colours = np.arange(k) % 5
    per_colour = np.stack(
        [
            HermiteCurve(knots, (colours == c).astype(float)[:, None], end,
                         breaks=breaks).evaluate(times, clamp=True)[:, 0]
            for c in range(5)
        ]
    )  # (5, N)
    cc = np.clip(cols, 0, k - 1)
    vals = per_colour[cc % 5, np.arange(len(times))[:, None]]
    vals = np.where(valid, vals, 0.0)
    return Basis(cc, vals, k)


def difference_operator(knots: Array, order: int) -> tuple[NDArray[np.intp], Array, Array]:
    """Rows of the ``order``-th divided difference on (irregular) knots:
    ``(cols (K-order, order+1), coefficients, weights h)``, so ``sum_rows h |D x|^2``
    approximates ``integral |x^(order)|^2 dt``.

    Row ``r`` is the derivative estimate ``order! x[t_r .. t_{r+order}]`` (the divided
    difference), built by ``D^(k)_r = k (D^(k-1)_{r+1} - D^(k-1)_r) / (t_{r+k} - t_r)``; on
    regular knots it is ``Delta^order x / h^order``. ``h_r = (t_{r+order} - t_r) / order``, the
    mean knot step under the row."""
    t = np.asarray(knots, dtype=np.float64)
    rows = len(t) - order
    cols = np.arange(rows)[:, None] + np.arange(order + 1)[None, :]
    coef = np.ones((len(t), 1))  # order 0: the identity, one column per row
    for k in range(1, order + 1):
        span = (t[k:] - t[:-k])[:, None]
        nxt = np.zeros((len(t) - k, k + 1))
        nxt[:, 1:] += coef[1:]
        nxt[:, :-1] -= coef[:-1]
        coef = k * nxt / span
    return cols, coef, (t[order:] - t[:-order]) / order


class BandScatter:
    """``sum_rows w (vals_a vals_b)`` into upper banded storage at ``(cols_a, cols_b)``,
    with the scatter found once.

    Rows ``r`` touch the matrix entries ``(cols[r, a], cols[r, b])``; that pattern does not
    change between the Gauss-Newton steps, reweightings and folds of a fit, only the
    weights do. In a banded basis nearly every row has ``cols[r, b] - cols[r, a] = b - a``,
    so the product of columns ``a, b`` lands on super-diagonal ``b - a`` in column
    ``cols[r, b]``: one ``bincount`` per column pair, with nothing stored. The few other rows
    (columns clipped at the ends) have their places stored here. Each entry sums its rows
    in row order and the pairs in order, as a per-pair, per-offset ``bincount`` would.
    """

    def __init__(self, cols: NDArray[np.intp], n: int, u: int = 3) -> None:
        self.shape = (u + 1, n)
        self.cols_t = np.ascontiguousarray(cols.T)  # (width, rows), each column contiguous
        width = cols.shape[1]
        # per column pair (a, b): rows off the regular diagonal, their flat places in the
        # band, and whether each counts twice (coinciding columns: both cross products)
        self.pairs: list[tuple[int, int, NDArray[np.intp], NDArray[np.intp], Array]] = []
        for a in range(width):
            for b in range(a, width):
                ca, cb = self.cols_t[a], self.cols_t[b]
                hi = np.maximum(ca, cb)
                off = hi - np.minimum(ca, cb)
                if off.size and int(off.max()) > u:
                    raise ValueError(f"columns {int(off.max())} apart do not fit {u} super-diagonals")
                if b - a > u:
                    raise ValueError(f"columns {a} and {b} of a row cannot both fit {u} super-diagonals")
                odd = np.flatnonzero(cb - ca != b - a)
                factor = np.where((off[odd] == 0) & (a != b), 2.0, 1.0)
                self.pairs.append((a, b, odd, (u - off[odd]) * n + hi[odd], factor))

    def assemble(self, vals_t: Array, w: Array) -> Array:
        """``sum_rows w vals_a vals_b`` in upper banded storage; ``vals_t``: the values
        column-first, ``(width, rows)``."""
        u, n = self.shape[0] - 1, self.shape[1]
        ab = np.zeros(self.shape)
        for a, b, odd, flat, factor in self.pairs:
            contrib = w * vals_t[a] * vals_t[b]
            if len(odd):
                # entries of their own (no regular row shares them): added on their own
                ab += np.bincount(flat, weights=factor * contrib[odd], minlength=ab.size).reshape(self.shape)
                contrib[odd] = 0.0
            ab[u - (b - a)] += np.bincount(self.cols_t[b], weights=contrib, minlength=n)
        return ab


def bincount_columns(cols_t: NDArray[np.intp], weights: Array, y: Array, n: int) -> Array:
    """``out[k, d] = sum_{r, a: cols[r, a] = k} weights[a, r] y[r, d]``, ``cols_t (width, rows)``."""
    out = np.zeros((n, y.shape[1]))
    y_t = np.ascontiguousarray(y.T)
    for a in range(cols_t.shape[0]):
        for d in range(y.shape[1]):
            out[:, d] += np.bincount(cols_t[a], weights=weights[a] * y_t[d], minlength=n)
    return out


class PenalisedSystem:
    """Banded normal equations ``(B^T W B + lam P) x = B^T W y - lam c`` for one problem.

    The sparsity pattern is fixed by the basis and the knots, so its scatter is found once
    (:class:`BandScatter`) and every assembly is linear in the number of samples."""

    def __init__(self, basis: Basis, knots: Array, order: int,
                 breaks: NDArray[np.intp] | None = None) -> None:
        self.order = order
        self.n = basis.n_keys
        basis = basis.compact()
        # Column-first copies (each column contiguous); the basis keeps views of them, so the
        # values are held once.
        self._cols_t = np.ascontiguousarray(basis.cols.T)
        self._vals_t = np.ascontiguousarray(basis.vals.T)
        self.basis = Basis(self._cols_t.T, self._vals_t.T, basis.n_keys)
        self._data = BandScatter(self.basis.cols, self.n)
        pen = np.zeros((4, self.n))
        rows = max(self.n - order, 0)
        # rows that span a gap penalise nothing: each side of a gap is smoothed on its own
        self.base_weights = np.ones(rows)
        if breaks is not None and len(breaks) and rows:
            spans = np.zeros(self.n, np.int64)
            spans[np.asarray(breaks)] = 1
            c = np.r_[0, np.cumsum(spans)]
            self.base_weights[(c[order:order + rows] - c[:rows]) > 0] = 0.0
        self.row_weights = self.base_weights
        if self.n > order:
            dcols, dcoef, dweight = difference_operator(knots, order)
            self.dweight = dweight * self.base_weights
            self._dcols_t = np.ascontiguousarray(dcols.T)
            self._dcoef_t = np.ascontiguousarray(dcoef.T)
            self.dcols, self.dcoef = self._dcols_t.T, self._dcoef_t.T
            self._penalty = BandScatter(self.dcols, self.n)
            pen = self._penalty.assemble(self._dcoef_t, self.dweight)
        self.penalty = pen
        self._uniform_penalty = pen

    def set_row_weights(self, f: Array | None) -> None:
        """Scale the penalty row by row (``None``: back to uniform): a level that varies
        along the path. Row ``r`` is the jerk of knots ``r .. r + order``."""
        if f is None or self.n <= self.order:
            self.row_weights = self.base_weights
            self.penalty = self._uniform_penalty
            return
        self.row_weights = np.asarray(f, dtype=np.float64) * self.base_weights
        self.penalty = self._penalty.assemble(self._dcoef_t, self.dweight * self.row_weights)

    def data_matrix(self, w: Array) -> Array:
        """``B^T W B`` in upper banded storage ``(4, K)``; ``w``: per-sample weights."""
        return self._data.assemble(self._vals_t, w)

    def rhs(self, w: Array, y: Array) -> Array:
        """``B^T W y``, ``(K, d)``."""
        return bincount_columns(self._cols_t, [w * v for v in self._vals_t], y, self.n)

    def penalty_rhs(self, g: Array) -> Array:
        """``P``-side offset ``D^T H g`` for an offset ``g (K-2, d)`` of the differences."""
        hw = self.dweight * self.row_weights
        return bincount_columns(self._dcols_t, [hw * c for c in self._dcoef_t], g, self.n)

    def solve(self, data_ab: Array, rhs: Array, lam: float) -> Array:
        ab = data_ab + lam * self.penalty
        ridge = 1e-12 * max(float(ab[-1].max()), 1e-300)
        ab[-1] += ridge
        try:
            return solveh_banded(ab, rhs, lower=False, check_finite=False)
        except np.linalg.LinAlgError:
            raise CamsmoothError(
                "the smoothing problem is singular: too few usable poses for the keys"
            ) from None

    def rows(self, rows: NDArray[np.intp]) -> Basis:
        """The basis at the samples ``rows`` only (what a held-out fold is scored on)."""
        return Basis(self.basis.cols[rows], self.basis.vals[rows], self.n)

    def predict(self, x: Array, at: Basis | None = None) -> Array:
        """``B x`` at every sample, or at the samples of ``at`` (from :meth:`rows`), in blocks
        so that the ``(rows, 4, d)`` gather stays small."""
        vals, cols = (self.basis.vals, self.basis.cols) if at is None else (at.vals, at.cols)
        out = np.empty((len(vals),) + x.shape[1:])
        for s in range(0, len(vals), BLOCK):
            out[s : s + BLOCK] = np.einsum("nk,nkd->nd", vals[s : s + BLOCK], x[cols[s : s + BLOCK]])
        return out
