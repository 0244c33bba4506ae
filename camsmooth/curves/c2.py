"""A C2 orientation curve: the spherical Bezier whose control points make the angular
acceleration continuous at every key.

Shoemake's construction (:mod:`camsmooth.curves.sbezier`) is C1: the angular velocity is
continuous across a key, the angular acceleration jumps. Here the same cubic spherical
Bezier segments (De Casteljau with slerp) get other inner control points, solved so that the
angular acceleration is continuous too, in seconds, for uneven key times. Everything that
works on a :class:`~camsmooth.curves.sbezier.SphericalBezier` (exact jets, the fast table,
constant speed, exports) works on it unchanged, since only ``a`` and ``b`` differ.

Unknowns. One tangent ``V_n`` per key, a 3-vector in the key's body frame (half-angle
units per second: the body angular velocity at the key is ``2 V_n``). The control points
around key ``n`` are::

    a_n = q_n exp( V_n h_n / 3),    b_n = q_n exp(-V_n h_{n-1} / 3)

so that ``q* dq/dt = V_n`` leaves the key on both sides: C1 for any tangents. (Shoemake's
Bessel tangents are one choice; :func:`tangents_of` reads them back.)

The second derivative at a segment's end, exactly. With ``x = log(q_0* a)`` and
``y = log(a* b)``, De Casteljau's construction expands as ``q_0* q(u) = exp(3x u +
3(Jr^-1(x) y - x) u^2 + O(u^3))``, where ``Jr^-1`` is the inverse right Jacobian of the
quaternion exponential (half-angle units)::

    Jr^-1(x) y = y + x cross y + k(|x|) x cross (x cross y),   k(s) = (1 - s cot s) / s^2

(by the Baker-Campbell-Hausdorff formula through the three levels of slerps; the
cross-check against the exact jets is in the tests). So the body-frame second derivative in
log coordinates is ``W = 6 (Jr^-1(x) y - x) / h^2``, and the body angular acceleration
``2 W``; at the segment's other end the same formula holds for the reversed segment. In flat
space it is ``6 (P_0 - 2 P_1 + P_2) / h^2``, the Euclidean Bezier's.

The equations: at each interior key, ``W`` from the segment after equals ``W`` from the
segment before; at the ends as for cubic splines (``natural``: zero angular acceleration;
``clamped``: zero angular velocity; ``closed``: periodic). They are solved by a quasi-Newton
iteration whose Jacobian is the Euclidean cubic spline's (the tridiagonal system of the
tangents), each off-diagonal block turned by the rotation between the neighbouring keys'
frames: exact in the limit of small steps, so the iteration contracts by a factor of order
(step angle)^2 and reaches rounding in a few steps for camera motion. The Jacobian depends
on the keys only, so it is factored once.

On keys along one great arc at constant angular speed the Bessel tangents already satisfy
every equation (the curve is the arc, at constant speed, with zero acceleration), so the C2
curve equals Shoemake's there. The construction uses only products, ``log`` and ``exp`` of
relative rotations, so it is invariant under rotations of the world and of the camera.
NumPy only (the solve uses LAPACK's banded LU, or scipy's sparse LU for a closed curve):
linear in the number of keys, in time and memory.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.curves.gaps import bridge_orientations
from camsmooth.curves.sbezier import SphericalBezier, control_points
from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.quaternion import QuatArray, QuatLike
from camsmooth.geometry.rotations import matrix_from_quat

Array = NDArray[np.float64]

_K_SERIES = 0.1  # below this |x|, k(s) by its series: the closed form cancels digits there
# k(s) = (1 - s cot s)/s^2 = sum 2^(2n) |B_2n| s^(2n-2) / (2n)!, n >= 1
_K_COEFFS = (1.0 / 3.0, 1.0 / 45.0, 2.0 / 945.0, 1.0 / 4725.0, 2.0 / 93555.0)

RELATIVE_TOL = 1e-13  # stop when every jump is this small against the curve's scale
MAX_ITERATIONS = 60


def inverse_right_jacobian(x: Array, y: Array) -> Array:
    """``Jr^-1(x) y``: ``log(exp(x) exp(e y)) = x + e Jr^-1(x) y + O(e^2)`` (half-angle
    3-vectors, broadcast over leading axes)."""
    s2 = np.sum(x * x, axis=-1, keepdims=True)
    s = np.sqrt(s2)
    small = s < _K_SERIES
    series = sum(c * s2**i for i, c in enumerate(_K_COEFFS))
    safe = np.where(small, 1.0, s)
    closed = (1.0 - safe * np.cos(safe) / np.sin(safe)) / (safe * safe)
    k = np.where(small, series, closed)
    xy = np.cross(x, y)
    return y + xy + k * np.cross(x, xy)


def end_second_derivatives(keys: Array, a: Array, b: Array, h: Array) -> tuple[Array, Array]:
    """Body-frame second derivatives in log coordinates (``W``, 1/s^2) at both ends of every
    segment: ``W_start[n]`` at key ``n`` (frame of ``q_n``) from segment ``n``, ``W_end[n]``
    at key ``n+1`` (frame of ``q_{n+1}``) from the same segment. Body angular acceleration is
    ``2 W``. Shapes ``(N-1, 3)``."""
    q0, q1 = keys[:-1], keys[1:]
    x = qt.log(qt.multiply(qt.conjugate(q0), a))
    y = qt.log(qt.multiply(qt.conjugate(a), b))
    xr = qt.log(qt.multiply(qt.conjugate(q1), b))
    yr = qt.log(qt.multiply(qt.conjugate(b), a))
    h2 = (h * h)[:, None]
    return (6.0 * (inverse_right_jacobian(x, y) - x) / h2,
            6.0 * (inverse_right_jacobian(xr, yr) - xr) / h2)


def controls_from_tangents(times: QuatArray, keys: QuatArray,
                           tangents: QuatArray) -> tuple[QuatArray, QuatArray]:
    """Inner control points ``A[n] = a_n``, ``B[n] = b_{n+1}`` from per-key body tangents
    ``V (N, 3)`` (see the module docstring). Array API: runs on tensors too (the torch
    backend builds a C2 path's control points from tensor keys and the solved tangents)."""
    h = (times[1:] - times[:-1])[:, None]
    a = qt.multiply(keys[:-1], qt.exp(tangents[:-1] * h / 3.0))
    b = qt.multiply(keys[1:], qt.exp(-tangents[1:] * h / 3.0))
    return a, b


def tangents_of(times: Array, keys: Array, a: Array, b: Array) -> Array:
    """The per-key body tangents ``V (N, 3)`` of a C1 spherical Bezier's control points (read
    from ``a`` for every key but the last, from ``b`` for the last)."""
    h = np.diff(times)[:, None]
    v = np.empty((len(keys), 3))
    v[:-1] = 3.0 * qt.log(qt.multiply(qt.conjugate(keys[:-1]), a)) / h
    v[-1] = -3.0 * qt.log(qt.multiply(qt.conjugate(keys[-1]), b[-1])) / h[-1]
    return v


@dataclass(frozen=True)
class C2Solve:
    """How the C2 equations were solved: iterations, and the largest jump of the body
    angular acceleration left at a key (rad/s^2) against the curve's scale (rad/s^2)."""

    iterations: int
    largest_jump: float
    scale: float


def _residual(times: Array, keys: Array, v: Array, end: str) -> tuple[Array, Array]:
    """The C2 equations' residuals ``(N, 3)`` (or ``(N-1, 3)`` closed) and all the W's."""
    h = np.diff(times)
    a, b = controls_from_tangents(times, keys, v)
    w_start, w_end = end_second_derivatives(keys, a, b, h)
    n = len(keys)
    if end == "closed":
        r = np.empty((n - 1, 3))
        r[1:] = w_start[1:] - w_end[:-1]
        r[0] = w_start[0] - w_end[-1]
    else:
        r = np.empty((n, 3))
        r[1:-1] = w_start[1:] - w_end[:-1]
        if end == "natural":
            r[0], r[-1] = w_start[0], w_end[-1]
        else:  # clamped: the end tangents are held at zero, nothing to solve there
            r[0] = r[-1] = 0.0
    return r, np.concatenate([w_start, w_end])


HALF_BAND = 5  # a 3x3-block tridiagonal matrix reaches 5 columns either side of its diagonal


class BlockTridiagonal:
    """A ``(3m, 3m)`` matrix of 3x3 blocks on three block diagonals (and, for a closed curve,
    the two corner blocks that join its ends), assembled block by block and factored once for
    repeated solves.

    Open ends: LAPACK's banded LU (``gbtrf``/``gbtrs``, partial pivoting) in band storage,
    O(m) time and memory (about 17 x 3m numbers). Closed: SuperLU in the natural order, whose
    fill from the two corners is confined to the last block row and column, O(m) too.
    """

    def __init__(self, m: int, closed: bool) -> None:
        self.m, self.closed = m, closed
        if closed:
            self._rows: list[Array] = []
            self._cols: list[Array] = []
            self._vals: list[Array] = []
        else:  # gbtrf's layout: HALF_BAND rows of room for the fill above the band itself
            self._ab = np.zeros((3 * HALF_BAND + 1, 3 * m))

    def add(self, i: NDArray[np.intp], j: NDArray[np.intp], blocks: Array) -> None:
        """Add ``blocks (len(i), 3, 3)`` at block rows ``i`` and columns ``j`` (pairs unique
        within a call; ``|i - j| <= 1``, or a corner of a closed curve)."""
        if not self.closed and len(j) > 1 and np.all(np.diff(j) == 1) and np.all(i - j == i[0] - j[0]):
            # one block diagonal over a run of columns: nine strided slices of the band
            first, off, stop = 3 * int(j[0]), 3 * int(i[0] - j[0]), 3 * int(j[-1]) + 3
            for e in range(3):
                for d in range(3):
                    self._ab[2 * HALF_BAND + off + e - d, first + d : stop : 3] += blocks[:, e, d]
            return
        rows = 3 * i[:, None, None] + np.arange(3)[None, :, None]
        cols = 3 * j[:, None, None] + np.arange(3)[None, None, :]
        rows, cols = np.broadcast_arrays(rows, cols)
        if self.closed:
            self._rows.append(rows.ravel())
            self._cols.append(cols.ravel())
            self._vals.append(np.asarray(blocks, dtype=np.float64).ravel())
        else:
            self._ab[2 * HALF_BAND + rows - cols, cols] += blocks

    def factor(self) -> Callable[[Array], Array]:
        """``solve(rhs (3m,)) -> x``, with the factorisation done once, here."""
        if self.closed:
            from scipy import sparse
            from scipy.sparse.linalg import splu

            mat = sparse.csc_matrix((np.concatenate(self._vals),
                                     (np.concatenate(self._rows), np.concatenate(self._cols))),
                                    shape=(3 * self.m, 3 * self.m))
            return splu(mat, permc_spec="NATURAL").solve
        from scipy.linalg import lapack

        lu, piv, info = lapack.dgbtrf(self._ab, HALF_BAND, HALF_BAND, overwrite_ab=True)
        if info > 0:
            raise np.linalg.LinAlgError("singular C2 Jacobian")

        def solve(rhs: Array) -> Array:
            x, info = lapack.dgbtrs(lu, HALF_BAND, HALF_BAND, rhs, piv)
            return x

        return solve


def _jacobian(times: Array, keys: Array, end: str) -> BlockTridiagonal:
    """The quasi-Newton Jacobian ``dR/dV``: the Euclidean cubic spline's coefficients, with
    each neighbour's block turned from its key's frame into this key's frame."""
    h = np.diff(times)
    n = len(keys)
    m = n - 1 if end == "closed" else n
    rel = matrix_from_quat(qt.multiply(qt.conjugate(keys[:-1]), keys[1:]))  # frame n+1 -> frame n
    jac = BlockTridiagonal(m, end == "closed")

    def block(i: int | NDArray[np.intp], j: int | NDArray[np.intp], coef: Array, mat: Array | None) -> None:
        i, j = np.atleast_1d(i), np.atleast_1d(j)
        coef = np.broadcast_to(coef, i.shape)
        jac.add(i, j, coef[:, None, None] * (np.eye(3) if mat is None else mat))

    # Interior rows (and, closed, row 0 with its neighbours across the join):
    # R_k = W_start[k] - W_end[k-1];  dW_start[k]/dV_k = -4/h_k, dW_start[k]/dV_{k+1} = -2/h_k,
    # dW_end[k-1]/dV_{k-1} = 2/h_{k-1}, dW_end[k-1]/dV_k = 4/h_{k-1}.
    k = np.arange(1, n - 1)
    if end == "closed":
        k = np.arange(0, n - 1)
    hk, hp = h[k], h[k - 1]
    nxt = (k + 1) % m
    prv = (k - 1) % m
    block(k, k, -4.0 / hk - 4.0 / hp, None)
    block(k, nxt, -2.0 / hk, rel[k])
    block(k, prv, -2.0 / hp, np.swapaxes(rel[k - 1], -1, -2))
    if end == "natural":
        block(0, 0, np.array([-4.0 / h[0]]), None)
        block(0, 1, np.array([-2.0 / h[0]]), rel[:1])
        block(n - 1, n - 1, np.array([4.0 / h[-1]]), None)
        block(n - 1, n - 2, np.array([2.0 / h[-1]]), np.swapaxes(rel[-1:], -1, -2))
    elif end == "clamped":
        block(np.array([0, n - 1]), np.array([0, n - 1]), np.ones(2), None)
    return jac


def _colours(m: int, closed: bool) -> NDArray[np.intp]:
    """Colours of the ``m`` unknown tangents such that any three neighbours (cyclically when
    ``closed``) differ: one finite-difference probe per colour finds every Jacobian block."""
    c = np.arange(m) % 3
    if closed and m % 3:
        c[m - m % 3:] = 3 + np.arange(m % 3)
    return c


def _fd_jacobian(times: Array, keys: Array, v: Array, end: str, r0: Array) -> BlockTridiagonal:
    """``dR/dV`` at ``v`` by forward differences, probing every unknown of one colour at once
    (the residual at a key depends only on its own and its neighbours' tangents)."""
    m = len(r0)
    closed = end == "closed"
    colours = _colours(m, closed)
    step = 1e-7 * max(float(np.abs(v).max()), 1.0 / float(np.median(np.diff(times))))
    jac = BlockTridiagonal(m, closed)
    idx = np.arange(m)
    for colour in range(int(colours.max()) + 1):
        mine = idx[colours == colour]
        columns = np.empty((3, len(mine), 3, 3))  # (offset, unknown, row e, column d)
        for d in range(3):
            probe = v.copy()
            probe[mine, d] += step
            if closed:
                probe[-1] = probe[0]
            dr = (_residual(times, keys, probe, end)[0] - r0) / step
            # column (j, d) of the Jacobian sits in the rows of j's neighbours
            for o, offset in enumerate((-1, 0, 1)):
                k = (mine + offset) % m if closed else np.clip(mine + offset, 0, m - 1)
                columns[o, :, :, d] = dr[k]
        for o, offset in enumerate((-1, 0, 1)):
            k = (mine + offset) % m if closed else mine + offset
            ok = (k >= 0) & (k < m)
            jac.add(k[ok], mine[ok], columns[o, ok])
    if end == "clamped":
        # The ends are held: their residual rows are identically zero above, so adding the
        # identity there leaves exactly the identity.
        ends = np.array([0, m - 1])
        jac.add(ends, ends, np.broadcast_to(np.eye(3), (2, 3, 3)))
    return jac


def solve_tangents(times: Array, keys: Array, end: str = "natural") -> tuple[Array, C2Solve]:
    """Body tangents ``V (N, 3)`` that make the spherical Bezier through lifted ``keys`` at
    ``times`` C2, starting from Shoemake's (time-aware Bessel) tangents.

    Quasi-Newton with the rotated Euclidean spline Jacobian while it contracts fast (small
    steps between keys: a handful of cheap iterations); where it does not (large turns between
    keys), Newton with the Jacobian by finite differences, refreshed as it goes.
    """
    n = len(keys)
    a0, b0 = control_points(times, keys, end)
    v = tangents_of(times, keys, a0, b0)
    if end == "clamped":
        v[0] = v[-1] = 0.0
    if end == "closed":
        v[-1] = v[0]
    if n == 2 and end != "clamped":
        return v, C2Solve(0, 0.0, 0.0)  # one slerp: no key to join
    m = n - 1 if end == "closed" else n
    r, w = _residual(times, keys, v, end)
    # the curve's scale of acceleration: its largest W, or a velocity change over a typical step
    scale = max(float(np.abs(w).max()), float(np.abs(v).max() / np.median(np.diff(times))), 1e-300)
    err = float(np.abs(r).max())
    # Rounding floor of a residual: W is 6 log(a* b) / h^2 with log(a* b) known to about an ulp,
    # so iterating below a few times 6 eps / h^2 only chases rounding.
    floor = 48.0 * np.finfo(float).eps / float(np.diff(times).min()) ** 2
    solve = _jacobian(times, keys, end).factor()
    fresh = False  # whether ``solve`` uses the finite-difference Jacobian at the current tangents
    iterations = 0
    while err > max(RELATIVE_TOL * scale, floor) and iterations < MAX_ITERATIONS:
        step = solve(r[:m].reshape(-1)).reshape(m, 3)
        damping = 1.0
        while True:
            trial = v.copy()
            trial[:m] -= damping * step
            if end == "closed":
                trial[-1] = trial[0]
            r_new, w_new = _residual(times, keys, trial, end)
            err_new = float(np.abs(r_new).max())
            if err_new < err or damping < 1e-4:
                break
            damping *= 0.5
        iterations += 1
        if err_new < err:
            contraction = err_new / err
            v, r, w, err = trial, r_new, w_new, err_new
            scale = max(scale, float(np.abs(w).max()))
            fresh = False
            if contraction > 0.05 and err > max(RELATIVE_TOL * scale, floor):
                solve, fresh = _fd_jacobian(times, keys, v, end, r).factor(), True  # a real Newton step
        elif fresh:
            break  # not even a fresh Newton step improves: rounding reached
        else:
            solve, fresh = _fd_jacobian(times, keys, v, end, r).factor(), True
    if err > 1e-9 * scale:
        worst = int(np.argmax(np.abs(r).max(axis=1)))
        raise CamsmoothError(
            f"the C2 orientation curve found no solution near key {worst} (t = {times[worst]:.6g} s; "
            f"the angular acceleration still jumps by {2 * err:.3g} rad/s^2 there): the keys turn too far, "
            "or too unevenly in time, for continuous acceleration; add keys, smooth first, or use the "
            "default curve"
        )
    return v, C2Solve(iterations, 2.0 * err, 2.0 * scale)


class C2SphericalBezier(SphericalBezier):
    """An interpolating orientation curve with continuous angular acceleration (C2).

    The same spherical Bezier segments as :class:`SphericalBezier`, with the control points
    of :func:`solve_tangents`. ``times (N,)`` seconds, ``quaternions (N, 4)`` wxyz (any
    signs: lifted first); ``end`` ``natural`` (zero angular acceleration at the ends),
    ``clamped`` (at rest) or ``closed`` (periodic, C2 across the join). NumPy only.
    :attr:`solve` records the iteration.
    """

    kind = "c2"

    def __init__(self, times: QuatLike, quaternions: QuatLike, end: str = "natural",
                 breaks: ArrayLike | None = None) -> None:
        super().__init__(times, quaternions, end, breaks)
        if qt.is_tensor(self.keys):
            raise CamsmoothError("the C2 curve is built on NumPy arrays (convert tensors first)")
        self.tangents, self.solve = solve_tangents(self.times, self.keys, end)
        self.a, self.b = controls_from_tangents(self.times, self.keys, self.tangents)
        if len(self.breaks):
            # the tangents are solved across the gaps; the gaps themselves are bridged
            bridge_orientations(self.times, self.keys, self.a, self.b, self.breaks, natural_runs=False)
