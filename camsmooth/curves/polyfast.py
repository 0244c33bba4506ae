"""Fast evaluation of a pose path: piecewise polynomials with a checked error bound.

De Casteljau with slerp costs six slerps (trigonometry) per sample. For sampling millions of
frames, each curve segment is instead replaced by polynomials in a local variable
``s = (t - mid) * scale`` in ``[-1, 1]``, interpolating the exact curve at Chebyshev nodes.
The quaternion part is normalised after evaluation. Segments whose interpolant is off by
more than ``tol_rad`` (checked against the exact curve at four times as many points as the
degree, between and beyond the nodes) are split in halves until they are not, so the
accuracy is measured, not assumed. Positions (cubics) are represented exactly.

Evaluation writes into caller-given arrays (no copies afterwards), one cache-sized chunk of
samples at a time, so every temporary stays in cache whatever the number of samples. Each
chunk runs one of two ways, both vectorised:

* sorted times (the usual case, sampling a path): each piece's samples are one contiguous
  run; the powers of ``s`` are built once for the chunk and a piece costs one small matrix
  product over its run;
* otherwise (unsorted, or runs too short to amortise a product per piece): gather the
  coefficients per sample and evaluate with Horner's scheme.

Fitting is batched the same way: the exact curve is evaluated for a bounded number of pieces
at a time, so building a table for a million keys needs memory for the table, not for every
check point at once.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

DEFAULT_DEGREE = 7
DEFAULT_TOL_RAD = 1e-10
# Samples per evaluation chunk: powers and values then take about 2 MB at degree 7, which
# stays in cache; measured fastest among 4k to 64k (1M samples, 786 pieces).
CHUNK = 1 << 14
_MIN_RUN = 40  # below this mean run length per piece, gathering beats per-piece products
# OpenBLAS runs a gemm on one thread while m n k stays under 4 x 65536 (its
# GEMM_MULTITHREAD_THRESHOLD x SMP_THRESHOLD_MIN); a piece's (C x D+1) @ (D+1 x run) product
# past that wakes its threads for every chunk, which measured 3 M samples/s against 22 on one
# thread at 8e6 samples over 200 keys. Products are cut to stay under it.
BLAS_ONE_THREAD = 4 * 65536
_FIT_BATCH = 2048  # pieces whose nodes and check points are evaluated together while fitting
_FIT_BLOCK = 1 << 15  # segments fitted together (their pieces come out in order)


def chebyshev_nodes(degree: int) -> Array:
    """``degree + 1`` Chebyshev points of the first kind in ``[-1, 1]``, ascending."""
    k = np.arange(degree + 1)
    return -np.cos((2 * k + 1) * np.pi / (2 * (degree + 1)))


class _Scratch:
    """Work arrays of one evaluation, reused by every chunk (component-major rows)."""

    def __init__(self, degree: int, components: int, chunk: int) -> None:
        self.powers = np.empty((degree + 1, chunk))  # s**j, row j
        self.powers[0] = 1.0
        self.values = np.empty((components, chunk))
        self.gathered = np.empty((components, chunk))  # one power's coefficients, per sample
        self.norm = np.empty(chunk)
        self.times = np.empty(chunk)  # clamped times


class PiecewisePolynomial:
    """Values ``(M, C)`` on pieces ``[breaks[i], breaks[i+1]]``, monomials in ``s``.

    ``coefficients[i, j, c]`` multiplies ``s**j`` for component ``c`` on piece ``i``, with
    ``s = (t - mid_i) * scale_i``. ``normalize`` names the component slice (the quaternion)
    to rescale to unit norm after evaluation. Times before the first break or after the last
    take the end pieces' polynomials (callers clamp first).

    The coefficients are stored once, power-major ``(D+1, C, P)``: gathering one power's
    coefficients for a chunk of samples then reads rows, and a chunk's pieces are
    transposed into matrices for the products as they are needed (a table for a million
    keys is hundreds of megabytes, so there is no second copy). ``coefficients`` is a view.
    """

    def __init__(self, breaks: Array, coefficients: Array, normalize: slice | None = None) -> None:
        self.breaks = np.asarray(breaks, dtype=np.float64)
        # No copy when ``coefficients`` is already a (P, D+1, C) view of such storage.
        self._coef = np.ascontiguousarray(np.asarray(coefficients, dtype=np.float64).transpose(1, 2, 0))
        self.mid = 0.5 * (self.breaks[1:] + self.breaks[:-1])
        self.scale = 2.0 / (self.breaks[1:] - self.breaks[:-1])
        self.normalize = normalize

    @property
    def coefficients(self) -> Array:
        """``(P, D+1, C)`` (a read-only view of the power-major storage)."""
        view = self._coef.transpose(2, 0, 1)
        view.flags.writeable = False
        return view

    @property
    def degree(self) -> int:
        return self._coef.shape[0] - 1

    @property
    def components(self) -> int:
        return self._coef.shape[1]

    def __len__(self) -> int:
        return len(self.mid)

    def derivative(self) -> PiecewisePolynomial:
        """The table of ``d/dt`` of every component (before any normalisation)."""
        deg = self.degree
        if deg == 0:
            return PiecewisePolynomial(self.breaks, np.zeros_like(self.coefficients), None)
        # Power-major, as stored: the new table takes it without another copy.
        storage = self._coef[1:] * np.arange(1, deg + 1)[:, None, None] * self.scale
        return PiecewisePolynomial(self.breaks, storage.transpose(2, 0, 1), None)

    def raw(self, t: Array, *, clamp: bool = False, chunk: int = CHUNK) -> Array:
        """Values ``(M, C)`` without the normalisation step."""
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        out = np.empty((len(t), self.components))
        self.evaluate_into(t, out, normalize=False, clamp=clamp, chunk=chunk)
        return out

    def __call__(self, t: Array, *, clamp: bool = False, chunk: int = CHUNK) -> Array:
        """Values ``(M, C)`` (C-contiguous) at times ``t``, quaternion part normalised."""
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        out = np.empty((len(t), self.components))
        self.evaluate_into(t, out, clamp=clamp, chunk=chunk)
        return out

    def evaluate_into(self, t: Array, *outs: Array, normalize: bool = True, clamp: bool = False,
                      chunk: int = CHUNK) -> None:
        """Write the values at times ``t (M,)`` into ``outs``, arrays ``(M, c_k)`` whose
        widths add up to ``C``: the first takes the first ``c_0`` components, and so on
        (a path's table fills quaternions ``(M, 4)`` and positions ``(M, 3)`` directly).

        ``clamp``: times outside the breaks take the end values (else the end pieces'
        polynomials extend). Works through ``t`` ``chunk`` samples at a time; the result
        does not depend on ``chunk`` beyond rounding (about 1e-16).
        """
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        targets = self._targets(outs, len(t))
        rows = range(*self.normalize.indices(self.components)) if normalize and self.normalize else range(0)
        chunk = max(1, min(int(chunk), len(t)))
        work = _Scratch(self.degree, self.components, chunk)
        for a in range(0, len(t), chunk):
            b = min(a + chunk, len(t))
            values = self._values(t[a:b], clamp, work)
            inv = self._inverse_norm(values, rows, work) if len(rows) else None
            for out, c0 in targets:
                for c in range(out.shape[1]):
                    if inv is not None and c0 + c in rows:
                        np.multiply(values[c0 + c], inv, out=out[a:b, c])
                    else:
                        out[a:b, c] = values[c0 + c]

    def _targets(self, outs: tuple[Array, ...], m: int) -> list[tuple[Array, int]]:
        """``(array, first component)`` per output, after checking the shapes add up."""
        widths = [o.shape[1] if o.ndim == 2 else -1 for o in outs]
        fits = all(o.shape[0] == m for o in outs) and min(widths, default=-1) >= 1
        if not fits or sum(widths) != self.components:
            raise ValueError(f"outputs {[o.shape for o in outs]} do not hold {m} samples of "
                             f"{self.components} components")
        firsts = np.cumsum([0, *widths[:-1]]).tolist()
        return list(zip(outs, firsts))

    def _values(self, t: Array, clamp: bool, work: _Scratch) -> Array:
        """Un-normalised values ``(C, m)`` of one chunk (a view of the scratch rows)."""
        m = len(t)
        ordered = m > 1 and bool(np.all(t[1:] >= t[:-1]))
        lo, hi = self.breaks[0], self.breaks[-1]
        # Sorted times are inside the breaks when their ends are: no clipping pass then.
        if clamp and not (ordered and lo <= t[0] and t[-1] <= hi):
            t = np.minimum(np.maximum(t, lo, out=work.times[:m]), hi, out=work.times[:m])
        if ordered:
            # The pieces of the first and last samples (the end pieces for times outside).
            first, last = np.clip(np.searchsorted(self.breaks, t[[0, -1]], side="right") - 1,
                                  0, len(self) - 1).tolist()
            if m >= _MIN_RUN * (last - first + 1):
                return self._values_sorted(t, first, last, work)
        return self._values_gather(t, work)

    def _values_sorted(self, t: Array, first: int, last: int, work: _Scratch) -> Array:
        m = len(t)
        # Run boundaries: samples of piece first + k are t[start[k]:start[k+1]].
        start = np.searchsorted(t, self.breaks[first + 1 : last + 1], side="left")
        start = [0, *start.tolist(), m]
        runs = np.diff(start)
        v = work.powers[:, :m]
        s = v[1]
        np.subtract(t, np.repeat(self.mid[first : last + 1], runs), out=s)
        s *= np.repeat(self.scale[first : last + 1], runs)
        for j in range(2, self.degree + 1):
            np.multiply(v[j - 1], s, out=v[j])
        # (k, C, D+1): this chunk's pieces as contiguous matrices, for BLAS.
        mats = np.ascontiguousarray(self._coef[:, :, first : last + 1].transpose(2, 1, 0))
        values = work.values[:, :m]
        run = max(64, (BLAS_ONE_THREAD - 1) // (self.components * (self.degree + 1)))
        for k in range(last - first + 1):
            for a in range(start[k], start[k + 1], run):
                b = min(a + run, start[k + 1])
                np.matmul(mats[k], v[:, a:b], out=values[:, a:b])
        return values

    def _values_gather(self, t: Array, work: _Scratch) -> Array:
        m = len(t)
        i = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, len(self) - 1)
        s = (t - self.mid[i]) * self.scale[i]
        # Horner, component-major: every operation runs along a contiguous row of samples.
        acc, c = work.values[:, :m], work.gathered[:, :m]
        np.take(self._coef[-1], i, axis=1, out=acc, mode="clip")
        for j in range(self.degree - 1, -1, -1):
            acc *= s
            np.take(self._coef[j], i, axis=1, out=c, mode="clip")
            acc += c
        return acc

    @staticmethod
    def _inverse_norm(values: Array, rows: range, work: _Scratch) -> Array:
        """``1 / |values[rows]|`` per sample, in the scratch row."""
        n2 = work.norm[: values.shape[1]]
        part = values[rows.start : rows.stop]
        np.einsum("cm,cm->m", part, part, out=n2)
        np.sqrt(n2, out=n2)
        np.divide(1.0, n2, out=n2)
        return n2


class ToleranceNotReached(RuntimeError):
    """The table could not meet its tolerance within the split and size limits."""

    def __init__(self, segments: int, total: int, tol: float, limit: str) -> None:
        super().__init__(
            f"polynomial table did not reach {tol:g} on {segments} of {total} segments ({limit})"
        )
        self.segments = segments
        self.total = total


class _Interpolation:
    """Chebyshev interpolation of one degree: nodes, their inverse Vandermonde matrix, and
    the check points (and their Vandermonde matrix) where the interpolant is measured."""

    def __init__(self, degree: int) -> None:
        self.degree = degree
        self.nodes = chebyshev_nodes(degree)
        self.vinv = np.linalg.inv(np.vander(self.nodes, degree + 1, increasing=True))
        check = np.cos(np.pi * (np.arange(4 * (degree + 1)) + 0.5) / (4 * (degree + 1)))
        self.check = np.concatenate([[-1.0], check, [1.0]])
        self.vcheck = np.vander(self.check, degree + 1, increasing=True)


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
    pieces above ``tol`` are halved, up to ``max_splits`` times, while the pieces fitted and
    being fitted number at most ``max_pieces`` (default: 16 per segment plus 4096), which
    bounds the work and memory to O(segments). Raises :class:`ToleranceNotReached` past
    either limit (callers fall back to exact evaluation). Returns the table and the largest
    error measured at the check points. Cost O(P log P) in the number of pieces; ``exact``
    sees at most a few thousand pieces' nodes or check points per call, so the memory beyond
    the table itself is bounded.
    """
    basis = _Interpolation(degree)
    err_fn = error or (lambda a, e: np.abs(a - e).max(axis=1))
    nseg = len(knots) - 1
    cap = 16 * nseg + 4096 if max_pieces is None else int(max_pieces)
    lows: list[Array] = []
    coefs: list[Array] = []
    worst = 0.0
    used = 0
    for first in range(0, nseg, _FIT_BLOCK):
        segments = np.arange(first, min(first + _FIT_BLOCK, nseg))
        lo, coef, w = _fit_block(knots, segments, exact, basis, err_fn, normalize, tol, max_splits,
                                 cap - used, (nseg, cap))
        lows.append(lo)
        coefs.append(coef)
        used += len(lo)
        worst = max(worst, w)
    breaks = np.concatenate([*lows, knots[-1:]])
    # Straight into the table's power-major storage: one copy of the coefficients, not two.
    storage = np.concatenate([c.transpose(1, 2, 0) for c in coefs], axis=2)
    del coefs
    return PiecewisePolynomial(breaks, storage.transpose(2, 0, 1), normalize), worst


def _fit_block(
    knots: Array,
    segments: Array,
    exact: Callable[[Array], Array],
    basis: _Interpolation,
    err_fn: Callable[[Array, Array], Array],
    normalize: slice | None,
    tol: float,
    max_splits: int,
    budget: int,
    limits: tuple[int, int],
) -> tuple[Array, Array, float]:
    """Pieces of consecutive ``segments``: their lower ends and coefficients, in time order,
    and the largest error measured. ``budget``: the pieces this block may still use."""
    nseg, cap = limits
    level = np.zeros(len(segments), dtype=int)  # segment k split into 2**level[k] pieces
    todo = np.arange(len(segments))  # positions in ``segments``
    done_seg: list[Array] = []
    done_lo: list[Array] = []
    done_coef: list[Array] = []
    accepted = 0
    worst = 0.0
    for _ in range(max_splits + 1):
        if len(todo) == 0:
            break
        reps = 2 ** level[todo]
        if accepted + int(reps.sum()) > budget:
            raise ToleranceNotReached(len(todo), nseg, tol, f"more than {cap} pieces")
        seg = np.repeat(todo, reps)
        part = np.arange(len(seg)) - np.repeat(np.cumsum(reps) - reps, reps)
        per = reps.repeat(reps)
        t0, t1 = knots[segments[seg]], knots[segments[seg] + 1]
        lo = t0 + (t1 - t0) * part / per
        hi = np.where(part + 1 == per, t1, t0 + (t1 - t0) * (part + 1) / per)
        coef, err = _interpolate_pieces(lo, hi, exact, basis, err_fn, normalize)
        seg_err = np.zeros(len(segments))
        np.maximum.at(seg_err, seg, err)
        ok_seg = np.zeros(len(segments), dtype=bool)
        ok_seg[todo] = seg_err[todo] <= tol
        accept = ok_seg[seg]  # every piece of a segment that met the tolerance
        done_seg.append(seg[accept])
        done_lo.append(lo[accept])
        done_coef.append(coef[accept])
        accepted += int(accept.sum())
        if ok_seg.any():
            worst = max(worst, float(seg_err[ok_seg].max()))
        todo = todo[~ok_seg[todo]]
        level[todo] += 1
    if len(todo):
        raise ToleranceNotReached(len(todo), nseg, tol, f"{max_splits} halvings")
    seg_all = np.concatenate(done_seg)
    lo_all = np.concatenate(done_lo)
    order = np.lexsort((lo_all, seg_all))
    return lo_all[order], np.concatenate(done_coef)[order], worst


def _interpolate_pieces(
    lo: Array,
    hi: Array,
    exact: Callable[[Array], Array],
    basis: _Interpolation,
    err_fn: Callable[[Array, Array], Array],
    normalize: slice | None,
) -> tuple[Array, Array]:
    """Coefficients ``(P, D+1, C)`` interpolating ``exact`` on pieces ``[lo, hi]`` at the
    Chebyshev nodes, and each piece's largest error at the check points; ``exact`` is called
    on at most ``_FIT_BATCH`` pieces at a time."""
    coef: Array | None = None
    err = np.empty(len(lo))
    nodes, check, deg = basis.nodes, basis.check, basis.degree
    for a in range(0, len(lo), _FIT_BATCH):
        b = min(a + _FIT_BATCH, len(lo))
        l, h = lo[a:b, None], hi[a:b, None]
        mid, half = 0.5 * (l + h), 0.5 * (h - l)
        vals = exact((mid + half * nodes).reshape(-1))
        vals = vals.reshape(b - a, deg + 1, -1)
        c = np.einsum("jk,pkc->pjc", basis.vinv, vals)
        if coef is None:
            coef = np.empty((len(lo), deg + 1, c.shape[2]))
        coef[a:b] = c
        tc = np.clip(mid + half * check, l, h).reshape(-1)
        approx = np.einsum("mj,pjc->pmc", basis.vcheck, c).reshape(len(tc), -1)
        if normalize is not None:
            q = approx[:, normalize]
            q /= np.linalg.norm(q, axis=1, keepdims=True)
        err[a:b] = err_fn(approx, exact(tc)).reshape(b - a, len(check)).max(axis=1)
    assert coef is not None
    return coef, err
