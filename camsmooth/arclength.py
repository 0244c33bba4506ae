"""Constant-speed re-timing: the paper's open question of arc-length parameterisation.

The path's speed ``sigma(t)`` is one of

* ``rotation``: ``|omega|`` (rad/s), the angular speed;
* ``position``: ``|v|`` (m/s);
* ``both``: ``sqrt(|v|^2 + (L |omega|)^2)`` with a length scale ``L`` (metres per radian).

Its integral ``S(t)`` is tabulated once (Gauss-Legendre on sub-intervals of every knot
segment, with exact speeds from the curves' derivatives) and inverted by monotone cubic
Hermite interpolation, whose slopes are the exact ``dt/ds = 1/sigma`` at the table nodes. So
re-timing costs a binary search and a cubic per frame, not a root-find per frame, and the
speed of the re-timed samples is constant to far better than 0.1 percent.

An optional ease (a fraction of the duration at each end) turns the constant speed into a
smooth trapezoid: speed ramps up with a smoothstep, holds, and ramps down to rest.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from .errors import CamsmoothError

Array = NDArray[np.float64]

MODES = ("rotation", "position", "both")
_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)


class ArcLengthTable:
    """Cumulative arc length ``S`` at nodes ``t`` and its inverse ``t(S)``.

    ``speed(t) -> (M,)`` must be exact and non-negative; ``knots`` are the curve's key times
    (the speed is smooth between them). Cells start as ``per_segment`` equal parts of each
    knot segment; a cell is halved while the cubic inverse misses the quadrature at its
    quarter points by more than ``rtol`` of the cell's duration (speed dips inside a cell,
    where ``t(s)`` bends sharply, are what this catches).
    """

    def __init__(
        self,
        knots: Array,
        speed: Callable[[Array], Array],
        per_segment: int = 8,
        rtol: float = 1e-5,
        max_rounds: int = 20,
    ) -> None:
        knots = np.asarray(knots, dtype=np.float64)
        frac = np.linspace(0.0, 1.0, per_segment + 1)
        lo = (knots[:-1, None] + np.diff(knots)[:, None] * frac[None, :-1]).reshape(-1)
        hi = np.append(lo[1:], knots[-1])
        accepted: list[tuple[Array, Array, Array, Array, Array]] = []
        checks = np.array([0.25, 0.5, 0.75])
        for round_ in range(max_rounds + 1):
            h = hi - lo
            # Quadrature points: the whole cell, then [lo, lo + f h] for each check f.
            ends = np.concatenate([[1.0], checks])
            span = h[:, None] * ends[None, :]  # (C, 4)
            tq = lo[:, None, None] + 0.5 * span[:, :, None] * (1.0 + _GL_X[None, None, :])
            tq = np.clip(tq, knots[0], knots[-1])
            sp = speed(np.concatenate([tq.reshape(-1), lo, hi]))
            nq = tq.size
            sq = sp[:nq].reshape(tq.shape)
            v_lo = np.maximum(sp[nq : nq + len(lo)], 0.0)
            v_hi = np.maximum(sp[nq + len(lo) :], 0.0)
            integ = 0.5 * span * (sq @ _GL_W)  # (C, 4): cell length and partial lengths
            ds = integ[:, 0]
            # Where does the cubic inverse put the partial lengths?
            pred = _hermite_inverse(integ[:, 1:], ds[:, None], h[:, None], v_lo[:, None], v_hi[:, None])
            err = np.abs(pred - checks[None, :] * h[:, None]).max(axis=1)
            ok = (err <= rtol * h) | (ds <= 0) | (round_ == max_rounds)
            accepted.append((lo[ok], hi[ok], ds[ok], v_lo[ok], v_hi[ok]))
            if ok.all():
                break
            bad_lo, bad_hi = lo[~ok], hi[~ok]
            mid = 0.5 * (bad_lo + bad_hi)
            lo = np.concatenate([bad_lo, mid])
            hi = np.concatenate([mid, bad_hi])
        cells = [np.concatenate(parts) for parts in zip(*accepted)]
        order = np.argsort(cells[0])
        c_lo, c_hi, c_ds, c_vlo, c_vhi = (c[order] for c in cells)
        self.t = np.append(c_lo, c_hi[-1])
        self.s = np.concatenate([[0.0], np.cumsum(c_ds)])
        self.node_speed = np.append(c_vlo, c_vhi[-1])
        self.cells = len(c_lo)

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def time_at(self, s: Array) -> Array:
        """Times ``t`` where the arc length reaches ``s`` (``0 <= s <= length``)."""
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        keep = np.concatenate([[True], np.diff(self.s) > 0])  # drop resting cells
        ts, ss, vs = self.t[keep], self.s[keep], self.node_speed[keep]
        if len(ss) < 2:
            return np.full_like(s, self.t[0])
        i = np.clip(np.searchsorted(ss, s, side="right") - 1, 0, len(ss) - 2)
        return ts[i] + _hermite_inverse(s - ss[i], ss[i + 1] - ss[i], ts[i + 1] - ts[i], vs[i], vs[i + 1])


def _hermite_inverse(s: Array, ds: Array, dt: Array, v0: Array, v1: Array) -> Array:
    """Time into a cell at arc length ``s`` into it: the cubic Hermite ``t(s)`` with slopes
    ``dt/ds = 1/speed`` at both ends, limited (Fritsch-Carlson) to stay monotone; an end at
    rest (speed 0) takes the secant slope."""
    with np.errstate(divide="ignore", invalid="ignore"):
        secant = dt / ds
        m0 = np.where(v0 > 0, 1.0 / v0, np.inf)
        m1 = np.where(v1 > 0, 1.0 / v1, np.inf)
        m0 = np.where(np.isfinite(m0), np.minimum(m0, 3.0 * secant), secant)
        m1 = np.where(np.isfinite(m1), np.minimum(m1, 3.0 * secant), secant)
        x = np.where(ds > 0, s / ds, 0.0)
    x2, x3 = x * x, x * x * x
    out = (x3 - 2 * x2 + x) * ds * m0 + (-2 * x3 + 3 * x2) * dt + (x3 - x2) * ds * m1
    return np.where(ds > 0, out, 0.0)


def ease_profile(x: Array, ease: float) -> Array:
    """Fraction of the way ``E(x)`` at time fraction ``x`` in [0, 1] with eased ends.

    Speed is a smoothstep ramp over the first and last ``ease`` of the time, constant
    between: ``E(0) = 0``, ``E(1) = 1``, ``E'`` continuous, at rest at both ends.
    ``ease = 0`` is the identity.
    """
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    if ease <= 0:
        return x
    if not ease <= 0.5:
        raise CamsmoothError(f"ease must be at most 0.5 of the duration, got {ease}")
    v = 1.0 / (1.0 - ease)

    def ramp(y: Array) -> Array:  # integral of smoothstep from 0 to y, times ease
        return ease * (y**3 - 0.5 * y**4)

    head = v * ramp(np.minimum(x, ease) / ease)
    body = v * (0.5 * ease + (x - ease))
    tail = 1.0 - v * ramp(np.minimum(1.0 - x, ease) / ease)
    return np.where(x < ease, head, np.where(x > 1.0 - ease, tail, body))
