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
NumPy only (the solve uses scipy's sparse LU).
"""

from __future__ import annotations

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


def _jacobian(times: Array, keys: Array, end: str):  # -> scipy.sparse matrix
    """The quasi-Newton Jacobian ``dR/dV``: the Euclidean cubic spline's coefficients, with
    each neighbour's block turned from its key's frame into this key's frame."""
    from scipy import sparse

    h = np.diff(times)
    n = len(keys)
    m = n - 1 if end == "closed" else n
    rel = matrix_from_quat(qt.multiply(qt.conjugate(keys[:-1]), keys[1:]))  # frame n+1 -> frame n
    rows, cols, vals = [], [], []

    def block(i: int | NDArray[np.intp], j: int | NDArray[np.intp], coef: Array, mat: Array | None) -> None:
        i, j = np.atleast_1d(i), np.atleast_1d(j)
        coef = np.broadcast_to(coef, i.shape)
        blk = coef[:, None, None] * (np.eye(3) if mat is None else mat)
        rr, cc = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
        rows.append((3 * i[:, None, None] + rr).ravel())
        cols.append((3 * j[:, None, None] + cc).ravel())
        vals.append(blk.ravel())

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
    jac = sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                            shape=(3 * m, 3 * m))
    return jac.tocsc()


def _colours(m: int, closed: bool) -> NDArray[np.intp]:
    """Colours of the ``m`` unknown tangents such that any three neighbours (cyclically when
    ``closed``) differ: one finite-difference probe per colour finds every Jacobian block."""
    c = np.arange(m) % 3
    if closed and m % 3:
        c[m - m % 3:] = 3 + np.arange(m % 3)
    return c


def _fd_jacobian(times: Array, keys: Array, v: Array, end: str, r0: Array):  # -> scipy.sparse matrix
    """``dR/dV`` at ``v`` by forward differences, probing every unknown of one colour at once
    (the residual at a key depends only on its own and its neighbours' tangents)."""
    from scipy import sparse

    m = len(r0)
    closed = end == "closed"
    colours = _colours(m, closed)
    step = 1e-7 * max(float(np.abs(v).max()), 1.0 / float(np.median(np.diff(times))))
    rows, cols, vals = [], [], []
    idx = np.arange(m)
    for colour in range(int(colours.max()) + 1):
        mine = idx[colours == colour]
        for d in range(3):
            probe = v.copy()
            probe[mine, d] += step
            if closed:
                probe[-1] = probe[0]
            dr = (_residual(times, keys, probe, end)[0] - r0) / step
            # column (j, d) of the Jacobian sits in the rows of j's neighbours
            for offset in (-1, 0, 1):
                j = mine
                k = (j + offset) % m if closed else j + offset
                ok = (k >= 0) & (k < m)
                j, k = j[ok], k[ok]
                for e in range(3):
                    rows.append(3 * k + e)
                    cols.append(3 * j + d)
                    vals.append(dr[k, e])
    if end == "clamped":
        # The ends are held: their residual rows are identically zero above, so the summed
        # duplicates of the COO matrix leave exactly the identity there.
        held = 3 * np.array([0, m - 1])[:, None] + np.arange(3)
        rows.append(held.ravel())
        cols.append(held.ravel())
        vals.append(np.ones(held.size))
    jac = sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                            shape=(3 * m, 3 * m))
    return jac.tocsc()


def solve_tangents(times: Array, keys: Array, end: str = "natural") -> tuple[Array, C2Solve]:
    """Body tangents ``V (N, 3)`` that make the spherical Bezier through lifted ``keys`` at
    ``times`` C2, starting from Shoemake's (time-aware Bessel) tangents.

    Quasi-Newton with the rotated Euclidean spline Jacobian while it contracts fast (small
    steps between keys: a handful of cheap iterations); where it does not (large turns between
    keys), Newton with the Jacobian by finite differences, refreshed as it goes.
    """
    from scipy.sparse.linalg import splu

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
    lu = splu(_jacobian(times, keys, end))
    fresh = False  # whether ``lu`` is the finite-difference Jacobian at the current tangents
    iterations = 0
    while err > max(RELATIVE_TOL * scale, floor) and iterations < MAX_ITERATIONS:
        step = lu.solve(r[:m].reshape(-1)).reshape(m, 3)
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
                lu, fresh = splu(_fd_jacobian(times, keys, v, end, r)), True  # slow: a real Newton step
        elif fresh:
            break  # not even a fresh Newton step improves: rounding reached
        else:
            lu, fresh = splu(_fd_jacobian(times, keys, v, end, r)), True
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
