"""An arc length computed independently of camsmooth's tables, for the tests and benchmarks
of constant-speed re-timing: adaptive Gauss-Legendre quadrature of a speed."""

from __future__ import annotations

import numpy as np

_X8, _W8 = np.polynomial.legendre.leggauss(8)


def frame_arcs(speed, knots: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Arc length between consecutive sorted times ``t``: Gauss-Legendre (8 points) on the
    pieces between frames and knots, each in 4 parts, then twice as many wherever halving
    the parts moves the piece's arc by more than 1e-11 of it (speed dips), up to 4096."""
    pts = np.union1d(t, knots[(knots > t[0]) & (knots < t[-1])])
    a, b = pts[:-1], pts[1:]

    def parts(a: np.ndarray, b: np.ndarray, k: int) -> np.ndarray:
        u = np.linspace(0.0, 1.0, k + 1)
        lo = a[:, None] + (b - a)[:, None] * u[None, :-1]
        hi = a[:, None] + (b - a)[:, None] * u[None, 1:]
        tq = 0.5 * (lo + hi)[..., None] + 0.5 * (hi - lo)[..., None] * _X8
        return (0.5 * (hi - lo) * (speed(tq.reshape(-1)).reshape(tq.shape) @ _W8)).sum(axis=1)

    arc, todo, k = parts(a, b, 4), np.arange(len(a)), 4
    while len(todo) and k < 4096:
        k *= 2
        finer = parts(a[todo], b[todo], k)
        unsure = np.abs(finer - arc[todo]) > 1e-11 * np.abs(finer)
        arc[todo] = finer
        todo = todo[unsure]
    return np.add.reduceat(arc, np.searchsorted(pts, t[:-1]))
