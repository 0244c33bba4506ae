"""Truncated Taylor series ("jets") for exact derivatives of the curves.

A jet of order K is an array ``c`` of shape ``(K+1, ...)`` holding the Taylor coefficients
``c[k] = f^(k)(u0) / k!`` of a function of one parameter ``u`` at a point ``u0``. Sums and
products of jets are jets; composing a jet with an analytic scalar function needs that
function's Taylor coefficients at ``c[0]``. Carrying the De Casteljau construction through
these rules gives derivatives exact to rounding: no finite differences, no step size.

The slerp of :func:`slerp_jet` is written as ``p (p* q)^u`` with ``r^u`` expressed through
entire functions of ``u^2 alpha^2`` and ``alpha^2 = arccos(r_w)^2``, which is analytic at
``r_w = 1``. So the derivatives stay exact when two control points coincide (clamped ends,
resting segments), where formulas through ``|q - p|`` or ``sin(theta)`` divide by zero.
"""

from __future__ import annotations

from math import comb, factorial

import numpy as np
from numpy.typing import NDArray

from camsmooth.geometry import quaternion as qt

Jet = NDArray[np.float64]


def constant(x: NDArray[np.float64], order: int) -> Jet:
    """The jet of a value that does not depend on ``u``."""
    out = np.zeros((order + 1,) + np.shape(x))
    out[0] = x
    return out


def variable(u: NDArray[np.float64], order: int) -> Jet:
    """The jet of ``u`` itself at the points ``u``."""
    out = constant(np.asarray(u, dtype=np.float64), order)
    if order >= 1:
        out[1] = 1.0
    return out


def mul(a: Jet, b: Jet) -> Jet:
    """Product of jets (Cauchy product of the coefficient sequences)."""
    k1 = min(len(a), len(b))
    out = np.zeros(np.broadcast_shapes(a.shape[1:], b.shape[1:]))[None].repeat(k1, axis=0)
    for k in range(k1):
        for i in range(k + 1):
            out[k] += a[i] * b[k - i]
    return out


def quat_mul(p: Jet, q: Jet) -> Jet:
    """Hamilton product of quaternion jets ``(K+1, ..., 4)``."""
    k1 = min(len(p), len(q))
    out = np.zeros((k1,) + np.broadcast_shapes(p.shape[1:], q.shape[1:]))
    for k in range(k1):
        for i in range(k + 1):
            out[k] += qt.multiply(p[i], q[k - i])
    return out


def derivative(a: Jet) -> Jet:
    """The jet of ``da/du`` (one order less)."""
    k = np.arange(1, len(a)).reshape((-1,) + (1,) * (a.ndim - 1))
    return a[1:] * k


def compose(taylor: Jet, x: Jet) -> Jet:
    """``f(x)`` for a jet ``x``, given ``taylor[j] = f^(j)(x[0]) / j!``."""
    order = len(x) - 1
    delta = x.copy()
    delta[0] = 0.0
    out = constant(taylor[0], order)
    power = constant(np.ones_like(x[0]), order)
    for j in range(1, order + 1):
        power = mul(power, delta)
        out = out + taylor[j] * power
    return out


def _series_taylor(coeffs: list[float], y0: NDArray[np.float64], order: int) -> Jet:
    """Taylor coefficients at ``y0`` of the power series ``sum_k coeffs[k] y^k``."""
    n = len(coeffs)
    powers = y0[None] ** np.arange(n).reshape((-1,) + (1,) * y0.ndim)
    out = np.zeros((order + 1,) + y0.shape)
    for j in range(order + 1):
        for k in range(j, n):
            out[j] += coeffs[k] * comb(k, j) * powers[k - j]
    return out


# cos(sqrt(y)) and sin(sqrt(y))/sqrt(y): entire in y. 30 terms are exact to rounding for
# y <= 4 pi^2 (rotations between control points up to 360 degrees).
_COS_SQRT = [(-1) ** k / factorial(2 * k) for k in range(30)]
_SINC_SQRT = [(-1) ** k / factorial(2 * k + 1) for k in range(30)]
# arccos(1 - x)^2 = 2 sum_{n>=1} (2x)^n / (n^2 C(2n, n)), convergent for |x| < 2.
_ACOS2 = [0.0] + [2.0 * 2.0**n / (n * n * comb(2 * n, n)) for n in range(1, 16)]


def cos_sqrt(y: Jet) -> Jet:
    """``cos(sqrt(y))`` of a jet ``y >= 0``."""
    return compose(_series_taylor(_COS_SQRT, y[0], len(y) - 1), y)


def sinc_sqrt(y: Jet) -> Jet:
    """``sin(sqrt(y))/sqrt(y)`` of a jet ``y >= 0``."""
    return compose(_series_taylor(_SINC_SQRT, y[0], len(y) - 1), y)


def acos_squared(w: Jet) -> Jet:
    """``arccos(w)^2`` of a jet ``w`` in ``(-1, 1]``, analytic through ``w = 1``.

    Near 1 (``1 - w < 0.01``) the series in ``x = 1 - w``; elsewhere the closed form for the
    first derivative and the recurrence ``(1-w^2) y^(n+2) = (2n+1) w y^(n+1) + n^2 y^(n)``.
    """
    order = len(w) - 1
    w0 = np.clip(w[0], -1.0, 1.0)
    x0 = 1.0 - w0
    near = x0 < 1e-2
    taylor = np.zeros((order + 1,) + w0.shape)
    if np.any(near):
        ser = _series_taylor(_ACOS2, np.where(near, x0, 0.0), order)
        signs = (-1.0) ** np.arange(order + 1).reshape((-1,) + (1,) * w0.ndim)
        taylor = np.where(near, ser * signs, taylor)  # d/dw = -d/dx
    if not np.all(near):
        wf = np.where(near, 0.0, w0)
        s2 = 1.0 - wf * wf
        ac = np.arccos(wf)
        d = [ac * ac]
        if order >= 1:
            d.append(-2.0 * ac / np.sqrt(s2))
        if order >= 2:
            d.append((2.0 + wf * d[1]) / s2)
        for n in range(1, order - 1):
            d.append(((2 * n + 1) * wf * d[n + 1] + n * n * d[n]) / s2)
        far = np.stack([d[j] / factorial(j) for j in range(order + 1)])
        taylor = np.where(near, taylor, far)
    return compose(taylor, w)


def slerp_jet(p: Jet, q: Jet, u: Jet) -> Jet:
    """``p (p* q)^u`` for quaternion jets ``p, q`` ``(K+1, ..., 4)`` and a scalar jet ``u``.

    With ``r = p* q = (cos a, sin a n)``: ``r^u = (cos(u a), r_v sin(u a)/sin(a))``, and
    ``sin(u a)/sin(a) = u sinc(u a)/sinc(a)``; both only need ``a^2 = arccos(r_w)^2``.
    """
    r = quat_mul(qt.conjugate(p), q)
    a2 = acos_squared(r[..., 0])
    u = u.reshape(u.shape + (1,) * (a2.ndim - u.ndim))
    y = mul(mul(u, u), a2)
    scale = mul(mul(u, sinc_sqrt(y)), _reciprocal(sinc_sqrt(a2)))
    ru = np.concatenate([cos_sqrt(y)[..., None], mul(r[..., 1:], scale[..., None])], axis=-1)
    return quat_mul(p, ru)


def _reciprocal(a: Jet) -> Jet:
    """``1/a`` of a jet with ``a[0] != 0``."""
    out = np.zeros_like(a)
    out[0] = 1.0 / a[0]
    for k in range(1, len(a)):
        acc = np.zeros_like(a[0])
        for i in range(1, k + 1):
            acc += a[i] * out[k - i]
        out[k] = -acc * out[0]
    return out
