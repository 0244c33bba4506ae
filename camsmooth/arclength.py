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

    ``speed(t) -> (M,)`` must be exact (or nearly so) and non-negative; ``knots`` are the
    curve's key times (the speed is smooth between them).
    """

    def __init__(self, knots: Array, speed: Callable[[Array], Array], per_segment: int = 16) -> None:
        knots = np.asarray(knots, dtype=np.float64)
        frac = np.linspace(0.0, 1.0, per_segment + 1)
        nodes = (knots[:-1, None] + np.diff(knots)[:, None] * frac[None, :-1]).reshape(-1)
        nodes = np.append(nodes, knots[-1])
        a, b = nodes[:-1], nodes[1:]
        half = 0.5 * (b - a)
        tq = (0.5 * (a + b))[:, None] + half[:, None] * _GL_X[None, :]
        # One call for quadrature points and nodes; clip guards the last rounding ulp.
        tq = np.clip(tq, knots[0], knots[-1])
        sp = speed(np.concatenate([tq.reshape(-1), nodes]))
        sq = sp[: tq.size].reshape(tq.shape)
        self.node_speed = np.maximum(sp[tq.size :], 0.0)
        pieces = half * (sq @ _GL_W)
        self.t = nodes
        self.s = np.concatenate([[0.0], np.cumsum(pieces)])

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
        ds, dt = np.diff(ss), np.diff(ts)
        secant = dt / ds
        slope = np.where(vs > 0, 1.0 / np.where(vs > 0, vs, 1.0), np.inf)
        # Fritsch-Carlson limit keeps t(s) monotone; rest points (speed 0) use the secant.
        lo = np.minimum(slope[:-1], 3.0 * secant)
        hi = np.minimum(slope[1:], 3.0 * secant)
        i = np.clip(np.searchsorted(ss, s, side="right") - 1, 0, len(ds) - 1)
        h = ds[i]
        x = (s - ss[i]) / h
        x2, x3 = x * x, x * x * x
        return (
            (2 * x3 - 3 * x2 + 1) * ts[i]
            + (x3 - 2 * x2 + x) * h * lo[i]
            + (-2 * x3 + 3 * x2) * ts[i + 1]
            + (x3 - x2) * h * hi[i]
        )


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
