"""Position curves on the orientation's knots: piecewise cubic Hermite, C1.

On ``[t_n, t_{n+1}]`` with ``h = t_{n+1} - t_n`` and ``u = (t - t_n)/h``::

    p(u) = p_n + c1 u + c2 u^2 + c3 u^3,
    c1 = h m_n,  c2 = 3(p_{n+1} - p_n) - h(2 m_n + m_{n+1}),  c3 = 2(p_n - p_{n+1}) + h(m_n + m_{n+1})

Tangents ``m_n`` (metres per second):

* ``bessel`` (default): the derivative of the parabola through three neighbouring keys,
  ``m_n = (h_n d_{n-1} + h_{n-1} d_n)/(h_{n-1} + h_n)`` with chord slopes ``d``; the same
  weights as the orientation curve's time-aware tangents, so both are built alike.
* ``pchip``: Fritsch-Carlson monotone tangents per coordinate (as scipy's
  ``PchipInterpolator``): no overshoot between close keys, at the price of depending on
  the axes and of zero velocity at every per-axis extremum.
* ``spline``: the cubic spline's tangents (continuous acceleration, C2), as scipy's
  ``CubicSpline`` solves them: the positions of the C2 curve (:mod:`camsmooth.curves.c2`).

End conditions as for orientations: ``natural`` (zero acceleration at the ends),
``clamped`` (at rest), ``closed`` (periodic; the last key must repeat the first).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.curves.gaps import bridge_positions, runs_between
from camsmooth.curves.sbezier import KnotCurve, locate_segments
from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.quaternion import QuatArray, QuatLike
from camsmooth.vocabulary import END_CONDITIONS, TANGENTS


def bessel_tangents(h: QuatArray, d: QuatArray, end: str) -> QuatArray:
    """Bessel tangents ``(N, 3)`` from steps ``h (N-1,)`` and chord slopes ``d (N-1, 3)``."""
    xp = qt.namespace(h, d)
    if h.shape[0] == 1:
        m = xp.concat([d, d], axis=0)
        return m * 0.0 if end == "clamped" else m
    hi, ho = h[:-1, None], h[1:, None]
    mid = (ho * d[:-1] + hi * d[1:]) / (hi + ho)
    if end == "clamped":
        first = last = xp.zeros_like(d[:1])
    elif end == "closed":
        hl, h0 = h[-1:, None], h[:1, None]
        first = last = (h0 * d[-1:] + hl * d[:1]) / (hl + h0)
    else:  # natural: zero second derivative at the ends
        first = (3.0 * d[:1] - mid[:1]) / 2.0
        last = (3.0 * d[-1:] - mid[-1:]) / 2.0
    return xp.concat([first, mid, last], axis=0)


def pchip_tangents(h: NDArray[np.float64], d: NDArray[np.float64], end: str) -> NDArray[np.float64]:
    """Fritsch-Carlson monotone tangents per coordinate (scipy's PCHIP for ``natural``)."""
    h = np.asarray(h)
    d = np.asarray(d)
    n = len(h) + 1
    m = np.zeros((n, d.shape[1]))
    if n == 2:
        m[:] = 0.0 if end == "clamped" else d[0]
        return m
    hi, ho = h[:-1, None], h[1:, None]
    w1, w2 = 2 * ho + hi, ho + 2 * hi
    same = (np.sign(d[:-1]) * np.sign(d[1:])) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harm = (w1 + w2) / (w1 / d[:-1] + w2 / d[1:])
    m[1:-1] = np.where(same, harm, 0.0)
    if end == "clamped":
        return m
    if end == "closed":
        hl, h0 = h[-1], h[0]
        w1, w2 = 2 * h0 + hl, h0 + 2 * hl
        same = np.sign(d[-1]) * np.sign(d[0]) > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            harm = (w1 + w2) / (w1 / d[-1] + w2 / d[0])
        m[0] = m[-1] = np.where(same, harm, 0.0)
        return m
    m[0] = _pchip_edge(h[0], h[1], d[0], d[1])
    m[-1] = _pchip_edge(h[-1], h[-2], d[-1], d[-2])
    return m


def spline_tangents(t: NDArray[np.float64], p: NDArray[np.float64], end: str) -> NDArray[np.float64]:
    """The C2 cubic spline's tangents ``(N, 3)`` at the keys (scipy's ``CubicSpline``:
    ``natural`` zero acceleration at the ends, ``clamped`` at rest, ``closed`` periodic)."""
    from scipy.interpolate import CubicSpline

    if len(t) == 2 and end != "clamped":
        return np.repeat((p[1:] - p[:1]) / (t[1] - t[0]), 2, axis=0)
    bc = {"natural": "natural", "clamped": "clamped", "closed": "periodic"}[end]
    if end == "closed":
        p = np.concatenate([p[:-1], p[:1]])  # periodic wants the ends exactly equal
    return CubicSpline(t, p, bc_type=bc, axis=0)(t, 1)


def _pchip_edge(h0: float, h1: float, d0: NDArray, d1: NDArray) -> NDArray:
    """One-sided three-point end tangent, limited to keep monotonicity (scipy's rule)."""
    m = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
    m = np.where(np.sign(m) != np.sign(d0), 0.0, m)
    limit = (np.sign(d0) != np.sign(d1)) & (np.abs(m) > 3 * np.abs(d0))
    return np.where(limit, 3 * d0, m)


class HermiteCurve(KnotCurve):
    """A C1 piecewise cubic through ``positions (N, 3)`` at ``times (N,)`` seconds.

    ``breaks``: segments that are gaps (NumPy only): each run between them gets its own
    tangents (natural at the gaps) and each gap a monotone bridge on the chord
    (:mod:`camsmooth.curves.gaps`)."""

    def __init__(
        self, times: QuatLike, positions: QuatLike, end: str = "natural", tangents: str = "bessel",
        breaks: ArrayLike | None = None,
    ) -> None:
        t, p = qt.asarray(times), qt.asarray(positions)
        xp = qt.namespace(t, p)
        if end not in END_CONDITIONS:
            raise CamsmoothError(f"unknown end condition {end!r}; choose one of {', '.join(END_CONDITIONS)}")
        if tangents not in TANGENTS:
            raise CamsmoothError(
                f"unknown position tangents {tangents!r}; choose one of {', '.join(TANGENTS)}"
            )
        n = p.shape[0]
        if n < 2:
            raise CamsmoothError(f"a position curve needs at least 2 keys, got {n}")
        if end == "closed":
            if n < 3:
                raise CamsmoothError("a closed curve needs at least 3 keys (the last equal to the first)")
            gap = float(xp.max(xp.abs(p[-1] - p[0])))
            scale = max(float(xp.max(xp.abs(p))), 1.0)
            if gap > 1e-9 * scale:
                raise CamsmoothError(
                    f"end='closed' needs the last key to repeat the first position (they differ by {gap:.3g})"
                )
        h = t[1:] - t[:-1]
        d = (p[1:] - p[:-1]) / h[:, None]
        self.breaks = np.zeros(0, np.intp) if breaks is None else np.asarray(breaks, dtype=np.intp)
        if len(self.breaks):
            self._split(t, p, end, tangents)
            return
        if tangents == "pchip":
            m = pchip_tangents(np.asarray(h), np.asarray(d), end)
            m = xp.asarray(m, dtype=p.dtype) if qt.is_tensor(p) else m
        elif tangents == "spline":
            if qt.is_tensor(p):
                # the tangents are linear in the keys: m = S p, with S the spline's tangent
                # operator (dense, N x N: meant for the torch backend's moderate key counts)
                tn = t.detach().cpu().numpy()
                m = xp.asarray(spline_tangents(tn, np.eye(n), end), dtype=p.dtype, device=p.device) @ p
            else:
                m = spline_tangents(np.asarray(t), np.asarray(p), end)
        else:
            m = bessel_tangents(h, d, end)
        self.times, self.keys, self.tangents, self.end, self.kind = t, p, m, end, tangents
        hh = h[:, None]
        dp = p[1:] - p[:-1]
        # Monomial coefficients in the local parameter u, per segment: (N-1, 4, 3).
        self.coefficients = xp.stack(
            [
                p[:-1],
                hh * m[:-1],
                3.0 * dp - hh * (2.0 * m[:-1] + m[1:]),
                -2.0 * dp + hh * (m[:-1] + m[1:]),
            ],
            axis=1,
        )

    def _split(self, t: NDArray[np.float64], p: NDArray[np.float64], end: str, tangents: str) -> None:
        """A curve per run between the gaps (natural where it meets a gap; at rest at the
        path's own ends when ``clamped``), and monotone bridges across the gaps."""
        n = len(t)
        m = np.zeros_like(p)
        for lo, hi in runs_between(n, self.breaks):
            if hi > lo:
                run = HermiteCurve(t[lo : hi + 1], p[lo : hi + 1], "natural", tangents)
                m[lo : hi + 1] = run.tangents
        if end == "clamped":
            m[0] = m[-1] = 0.0
        h = (t[1:] - t[:-1])[:, None]
        dp = p[1:] - p[:-1]
        coefficients = np.stack([p[:-1], h * m[:-1], 3.0 * dp - h * (2.0 * m[:-1] + m[1:]),
                                 -2.0 * dp + h * (m[:-1] + m[1:])], axis=1)
        # a key alone between two gaps has no velocity of its own: the bridge takes its chord's
        chord = dp[self.breaks] / h[self.breaks]
        lone = np.zeros(n, bool)
        for lo, hi in runs_between(n, self.breaks):
            lone[lo] = lone[lo] or lo == hi
        out = np.where(lone[self.breaks][:, None], chord, m[self.breaks])
        into = np.where(lone[self.breaks + 1][:, None], chord, m[self.breaks + 1])
        coefficients[self.breaks] = bridge_positions(t, p, out, into, self.breaks)
        self.times, self.keys, self.tangents, self.end, self.kind = t, p, m, end, tangents
        self.coefficients = coefficients

    def derivative(self, t: QuatLike, order: int = 0, clamp: bool = False) -> QuatArray:
        """The ``order``-th time derivative (0: position, m; 1: velocity, m/s; ...)."""
        idx, u, h = locate_segments(self.times, t, clamp)
        return self._on_segments(idx, u, h, order)

    def evaluate_located(self, idx: QuatArray, u: QuatArray) -> QuatArray:
        """Positions ``(M, 3)`` at samples whose segments ``idx`` and local parameters ``u``
        are known (from :func:`~camsmooth.curves.sbezier.locate_segments` on these knots):
        the values of :meth:`evaluate`, without locating the samples again."""
        return self._on_segments(idx, u, None, 0)

    def _on_segments(self, idx: QuatArray, u: QuatArray, h: QuatArray | None, order: int) -> QuatArray:
        xp = qt.namespace(self.times)
        c = xp.take(self.coefficients, idx, axis=0)  # (M, 4, 3)
        # d^k/du^k of sum c_j u^j, then divide by h^k for time.
        out = xp.zeros_like(c[:, 0])
        for j in range(3, order - 1, -1):
            fall = float(np.prod(np.arange(j - order + 1, j + 1))) if order else 1.0
            out = out * u[:, None] + fall * c[:, j]
        return out if order == 0 else out / h[:, None] ** order

    def evaluate(self, t: QuatLike, clamp: bool = False) -> QuatArray:
        """Positions ``(M, 3)`` at times ``t``."""
        return self.derivative(t, 0, clamp)

    __call__ = evaluate

    def velocity(self, t: QuatLike, clamp: bool = False) -> QuatArray:
        return self.derivative(t, 1, clamp)

    def acceleration(self, t: QuatLike, clamp: bool = False) -> QuatArray:
        return self.derivative(t, 2, clamp)

    def jerk(self, t: QuatLike, clamp: bool = False) -> QuatArray:
        return self.derivative(t, 3, clamp)

