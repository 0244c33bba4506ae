"""Unit-quaternion algebra on NumPy arrays.

Conventions (DESIGN.md, binding):

* quaternions are float64 arrays of shape ``(..., 4)``, scalar first: ``(w, x, y, z)``;
* the product is Hamilton's, ``i**2 = j**2 = k**2 = ijk = -1``;
* a unit quaternion ``q`` rotates a column vector as ``v' = q v q*``;
* ``log`` and ``exp`` use the half-angle convention of the paper: a rotation by ``theta`` about
  the unit axis ``n`` is ``exp([0, theta/2 * n])``. Rotation vectors (full angle) live in
  :mod:`camsmooth.rotations`.

Every function broadcasts over leading axes. Small-angle branches use series so that nearly
equal inputs keep full relative accuracy; the thresholds are where the series' first omitted
term drops below one ulp.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def asquat(q: ArrayLike) -> Array:
    """``q`` as a float64 array whose last axis has length 4."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (4,):
        raise ValueError(f"quaternions need a last axis of length 4, got shape {q.shape}")
    return q


def multiply(p: ArrayLike, q: ArrayLike) -> Array:
    """Hamilton product ``p q`` (apply ``q`` first, then ``p``, when used as rotations)."""
    p, q = asquat(p), asquat(q)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def conjugate(q: ArrayLike) -> Array:
    """``q* = (w, -x, -y, -z)``; the inverse of a unit quaternion."""
    q = asquat(q)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def norm(q: ArrayLike) -> Array:
    """Euclidean norm over the last axis."""
    return np.linalg.norm(asquat(q), axis=-1)


def inverse(q: ArrayLike) -> Array:
    """``q^-1 = q* / |q|^2``, for any non-zero quaternion."""
    q = asquat(q)
    n2 = np.sum(q * q, axis=-1, keepdims=True)
    if np.any(n2 == 0):
        raise ValueError("the zero quaternion has no inverse")
    return conjugate(q) / n2


def normalize(q: ArrayLike) -> Array:
    """``q / |q|``; raises on a zero or non-finite quaternion."""
    q = asquat(q)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if not np.all(np.isfinite(q)):
        raise ValueError("quaternion has NaN or infinite components")
    if np.any(n == 0):
        raise ValueError("the zero quaternion has no direction")
    return q / n


def dot(p: ArrayLike, q: ArrayLike) -> Array:
    """4-D dot product ``p . q`` (``cos`` of the arc between unit quaternions)."""
    return np.sum(asquat(p) * asquat(q), axis=-1)


def rotate(q: ArrayLike, v: ArrayLike) -> Array:
    """Rotate 3-vectors ``v`` by unit quaternions ``q``: ``v' = q v q*``."""
    q = asquat(q)
    v = np.asarray(v, dtype=np.float64)
    w = q[..., :1]
    u = q[..., 1:]
    # v' = v + 2w (u x v) + 2 u x (u x v): two cross products, no matrix.
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def _sinc(x: Array) -> Array:
    """``sin(x)/x`` with the series below 1e-4, exact to one ulp."""
    small = np.abs(x) < 1e-4
    xs = np.where(small, 1.0, x)
    x2 = x * x
    return np.where(small, 1.0 - x2 / 6.0 + x2 * x2 / 120.0, np.sin(xs) / xs)


def exp(v: ArrayLike) -> Array:
    """Exponential of pure quaternions given as 3-vectors ``v`` (half-angle convention).

    ``exp(v) = (cos|v|, sin|v| v/|v|)``: a rotation by ``2|v|`` about ``v``.
    """
    v = np.asarray(v, dtype=np.float64)
    a = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.concatenate([np.cos(a), _sinc(a) * v], axis=-1)


def log(q: ArrayLike) -> Array:
    """Logarithm of unit quaternions as 3-vectors, inverse of :func:`exp`.

    Returns ``theta/2 * n`` with ``theta/2 = atan2(|xyz|, w)`` in ``[0, pi]``; the atan2 form
    keeps full accuracy near the identity, unlike ``arccos(w)``.
    """
    q = asquat(q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    half = np.arctan2(s, q[..., :1])
    return q[..., 1:] / _sinc(half) / np.linalg.norm(q, axis=-1, keepdims=True)


def power(q: ArrayLike, t: ArrayLike) -> Array:
    """``q**t = exp(t log q)`` for unit ``q`` and real ``t`` (broadcast)."""
    t = np.asarray(t, dtype=np.float64)
    return exp(log(q) * t[..., None])


def angle(p: ArrayLike, q: ArrayLike) -> Array:
    """Geodesic distance in SO(3) between the rotations ``p`` and ``q``, in radians.

    Sign-blind (``q`` and ``-q`` are the same rotation); in ``[0, pi]``. Computed as
    ``2 atan2(|p - q|, |p + q|)`` on the nearer sign, which is accurate for tiny angles.
    """
    p, q = asquat(p), asquat(q)
    q = np.where(dot(p, q)[..., None] < 0, -q, q)
    return 2.0 * np.arctan2(norm(p - q), norm(p + q))


def slerp(p: ArrayLike, q: ArrayLike, u: ArrayLike) -> Array:
    """Spherical linear interpolation ``p (p^-1 q)^u`` along the great arc of S^3.

    Follows the arc from ``p`` to ``q`` as given (no sign flip: lift first to take the short
    way, as the paper says). ``u`` broadcasts against the leading axes; ``p`` and ``q`` are
    unit quaternions.

    Accuracy: the arc is written about its midpoint, with ``m = p + q`` and ``d = q - p``
    (orthogonal for unit inputs, ``|d| = 2 sin(theta/2)``, ``|m| = 2 cos(theta/2)``)::

        slerp = cos((u - 1/2) theta) m/|m| + (u - 1/2) sinc((u - 1/2) theta)/sinc(theta/2) d

    Neither term divides by ``sin(theta)``, so nearly equal inputs keep full relative accuracy
    and nearly opposite ones stay as accurate as the great circle through them is defined.
    Exactly opposite inputs (``m = 0``) have no unique arc: a half-turn about an axis
    orthogonal to ``p`` is taken.
    """
    p, q = asquat(p), asquat(q)
    u = np.asarray(u, dtype=np.float64)[..., None]
    m = p + q
    d = q - p
    mn = norm(m)[..., None]
    theta = 2.0 * np.arctan2(norm(d)[..., None], mn)
    c = u - 0.5
    mn_safe = np.where(mn > 0, mn, 1.0)
    out = (np.cos(c * theta) / mn_safe) * m + (c * _sinc(c * theta) / _sinc(0.5 * theta)) * d
    if np.any(mn == 0):
        out = np.where(mn == 0, _slerp_antipodal(p, q, u), out)
    return out


def _slerp_antipodal(p: Array, q: Array, u: Array) -> Array:
    """Half-turn about an axis orthogonal to ``p``: the arc when ``q = -p`` exactly."""
    perp = multiply(p, np.array([0.0, 1.0, 0.0, 0.0]))  # i p is orthogonal to p
    ang = np.pi * u
    return np.cos(ang) * p + np.sin(ang) * perp


def canonical(q: ArrayLike) -> Array:
    """The representative with ``w >= 0`` (ties broken by the first non-zero component)."""
    q = asquat(q)
    lead = np.where(q[..., 0] != 0, q[..., 0],
                    np.where(q[..., 1] != 0, q[..., 1],
                             np.where(q[..., 2] != 0, q[..., 2], q[..., 3])))
    return np.where(lead[..., None] < 0, -q, q)
