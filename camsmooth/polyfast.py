"""Fast evaluation of a pose path: piecewise polynomials with a checked error bound.

De Casteljau with slerp costs six slerps (trigonometry) per sample. For sampling millions of
frames, each curve segment is instead replaced by polynomials in a local variable
``s = (t - mid) * scale`` in ``[-1, 1]``, interpolating the exact curve at Chebyshev nodes.
The quaternion part is normalised after evaluation. Segments whose interpolant is off by
more than ``tol_rad`` (checked against the exact curve at four times as many points as the
degree, between and beyond the nodes) are split in halves until they are not, so the
accuracy is measured, not assumed. Positions (cubics) are represented exactly.

Evaluation runs two ways, both vectorised:

* sorted sample times (the usual case, sampling a path): each piece's samples are one
  contiguous run, so a piece costs one small matrix product over its run;
* otherwise (or for runs too short to amortise that): gather the coefficients per sample
  and evaluate with Horner's scheme, in cache-sized chunks.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

DEFAULT_DEGREE = 7
DEFAULT_TOL_RAD = 1e-10
_CHUNK = 1 << 15
_MIN_RUN = 48  # below this mean run length per piece, gathering beats per-piece products


def chebyshev_nodes(degree: int) -> Array:
    """``degree + 1`` Chebyshev points of the first kind in ``[-1, 1]``, ascending."""
    k = np.arange(degree + 1)
    return -np.cos((2 * k + 1) * np.pi / (2 * (degree + 1)))


class PiecewisePolynomial:
    """Values ``(M, C)`` on pieces ``[breaks[i], breaks[i+1]]``, monomials in ``s``.

    ``coefficients[i, j, c]`` multiplies ``s**j`` for component ``c`` on piece ``i``, with
    ``s = (t - mid_i) * scale_i``. ``normalize`` lists the component slice (the quaternion)
    to rescale to unit norm after evaluation.
    """

    def __init__(self, breaks: Array, coefficients: Array, normalize: slice | None = None) -> None:
        self.breaks = np.asarray(breaks, dtype=np.float64)
        self.coefficients = np.ascontiguousarray(coefficients, dtype=np.float64)
        self.mid = 0.5 * (self.breaks[1:] + self.breaks[:-1])
        self.scale = 2.0 / (self.breaks[1:] - self.breaks[:-1])
        self.normalize = normalize

    @property
    def degree(self) -> int:
        return self.coefficients.shape[1] - 1

    def __len__(self) -> int:
        return len(self.mid)

    def derivative(self) -> PiecewisePolynomial:
        """The table of ``d/dt`` of every component (before any normalisation)."""
        deg = self.degree
        j = np.arange(1, deg + 1)[None, :, None]
        coef = self.coefficients[:, 1:] * j * self.scale[:, None, None]
        if deg == 0:
            coef = np.zeros_like(self.coefficients)
        return PiecewisePolynomial(self.breaks, coef, None)

    def raw(self, t: Array) -> Array:
        """Values without the normalisation step."""
        saved, self.normalize = self.normalize, None
        try:
            return self(t)
        finally:
            self.normalize = saved

    def __call__(self, t: Array) -> Array:
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        # Components first: every inner loop below runs over contiguous rows.
        out = np.empty((self.coefficients.shape[2], len(t)))
        if len(t) == 0:
            return out.T
        if len(t) > 1 and bool(np.all(t[1:] >= t[:-1])):
            self._eval_sorted(t, out)
        else:
            self._eval_gather(t, out)
        if self.normalize is not None:
            q = out[self.normalize]
            n2 = q[0] * q[0]
            for row in q[1:]:
                n2 += row * row
            q /= np.sqrt(n2)
        return out.T

    def _eval_sorted(self, t: Array, out: Array) -> None:
        # Run boundaries: samples of piece i are t[start[i]:start[i+1]].
        start = np.searchsorted(t, self.breaks, side="left")
        start[0], start[-1] = 0, len(t)
        start = np.maximum.accumulate(start)
        counts = np.diff(start)
        busy = np.flatnonzero(counts)
        if len(t) < _MIN_RUN * len(busy):
            self._eval_gather(t, out)
            return
        deg = self.degree
        coef_t = np.ascontiguousarray(np.swapaxes(self.coefficients, 1, 2))  # (P, C, D+1)
        v = np.empty((deg + 1, int(counts.max())))
        for i in busy:
            a, b = start[i], start[i + 1]
            m = b - a
            s = v[1, :m]
            np.subtract(t[a:b], self.mid[i], out=s)
            s *= self.scale[i]
            v[0, :m] = 1.0
            for j in range(2, deg + 1):
                np.multiply(v[j - 1, :m], s, out=v[j, :m])
            np.matmul(coef_t[i], v[:, :m], out=out[:, a:b])

    def _eval_gather(self, t: Array, out: Array) -> None:
        idx = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, len(self) - 1)
        for a in range(0, len(t), _CHUNK):
            i = idx[a : a + _CHUNK]
            s = ((t[a : a + _CHUNK] - self.mid[i]) * self.scale[i])[:, None]
            c = self.coefficients[i]
            acc = c[:, -1].copy()
            for j in range(self.degree - 1, -1, -1):
                acc *= s
                acc += c[:, j]
            out[:, a : a + _CHUNK] = acc.T


class ToleranceNotReached(RuntimeError):
    """The table could not meet its tolerance within the split and size limits."""

    def __init__(self, segments: int, total: int, tol: float, limit: str) -> None:
        super().__init__(
            f"polynomial table did not reach {tol:g} on {segments} of {total} segments ({limit})"
        )
        self.segments = segments
        self.total = total


def fit_pieces(
    knots: Array,
    exact: Callable[[Array], Array],
    *,
    degree: int = DEFAULT_DEGREE,
    tol: float = DEFAULT_TOL_RAD,
    error: Callable[[Array, Array], Array] | None = None,
    normalize: slice | None = None,
    max_splits: int = 12,
    max_pieces: int | None = None,
) -> tuple[PiecewisePolynomial, float]:
    """Interpolate ``exact(t) -> (M, C)`` piecewise on ``knots`` within ``tol``.

    ``error(approx, exact) -> (M,)`` measures the deviation (default: max abs difference);
    pieces above ``tol`` are halved, up to ``max_splits`` times, while the pieces still being
    fitted number at most ``max_pieces`` (default: 16 per segment plus 4096), which bounds
    the work and memory to O(segments). Raises :class:`ToleranceNotReached` past either
    limit (callers fall back to exact evaluation). Returns the table and the largest error
    measured at the check points. Cost O(P log P) in the number of pieces.
    """
    nodes = chebyshev_nodes(degree)
    vinv = np.linalg.inv(np.vander(nodes, degree + 1, increasing=True))
    check = np.cos(np.pi * (np.arange(4 * (degree + 1)) + 0.5) / (4 * (degree + 1)))
    check = np.concatenate([[-1.0], check, [1.0]])
    err_fn = error or (lambda a, e: np.abs(a - e).max(axis=1))
    nseg = len(knots) - 1
    cap = 16 * nseg + 4096 if max_pieces is None else int(max_pieces)

    level = np.zeros(nseg, dtype=int)  # each segment split into 2**level pieces
    todo = np.arange(nseg)
    done_seg: list[Array] = []
    done_lo: list[Array] = []
    done_coef: list[Array] = []
    worst = 0.0
    for _ in range(max_splits + 1):
        if len(todo) == 0:
            break
        reps = 2 ** level[todo]
        if int(reps.sum()) > cap:
            raise ToleranceNotReached(len(todo), nseg, tol, f"more than {cap} pieces")
        seg = np.repeat(todo, reps)
        starts = np.repeat(np.cumsum(reps) - reps, reps)
        part = np.arange(len(seg)) - starts
        t0, t1 = knots[seg], knots[seg + 1]
        lo = t0 + (t1 - t0) * part / reps.repeat(reps)
        hi = t0 + (t1 - t0) * (part + 1) / reps.repeat(reps)
        hi = np.where(part + 1 == reps.repeat(reps), t1, hi)
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        vals = exact((mid[:, None] + half[:, None] * nodes).reshape(-1))
        vals = vals.reshape(len(lo), degree + 1, -1)
        coef = np.einsum("jk,pkc->pjc", vinv, vals)
        tc = (mid[:, None] + half[:, None] * check).reshape(-1)
        tc = np.clip(tc, np.repeat(lo, len(check)), np.repeat(hi, len(check)))
        approx = np.einsum("pmj,pjc->pmc", np.vander(check, degree + 1, increasing=True)[None], coef)
        approx = approx.reshape(len(tc), -1)
        if normalize is not None:
            q = approx[:, normalize]
            q /= np.linalg.norm(q, axis=1, keepdims=True)
        err = err_fn(approx, exact(tc)).reshape(len(lo), len(check)).max(axis=1)
        seg_err = np.zeros(nseg)
        np.maximum.at(seg_err, seg, err)
        ok_seg = np.zeros(nseg, dtype=bool)
        ok_seg[todo] = seg_err[todo] <= tol
        accept = ok_seg[seg]  # every piece of a segment that met the tolerance
        done_seg.append(seg[accept])
        done_lo.append(lo[accept])
        done_coef.append(coef[accept])
        if ok_seg.any():
            worst = max(worst, float(seg_err[ok_seg].max()))
        todo = todo[~ok_seg[todo]]
        level[todo] += 1
    if len(todo):
        raise ToleranceNotReached(len(todo), nseg, tol, f"{max_splits} halvings")
    seg_all = np.concatenate(done_seg)
    lo_all = np.concatenate(done_lo)
    order = np.lexsort((lo_all, seg_all))
    breaks = np.concatenate([lo_all[order], knots[-1:]])
    coefs = np.concatenate(done_coef)[order]
    return PiecewisePolynomial(breaks, coefs, normalize), worst
