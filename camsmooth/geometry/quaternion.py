"""Unit-quaternion algebra on arrays.

Conventions (binding; docs/conventions.md):

* quaternions are float64 arrays of shape ``(..., 4)``, scalar first: ``(w, x, y, z)``;
* the product is Hamilton's, ``i**2 = j**2 = k**2 = ijk = -1``;
* a unit quaternion ``q`` rotates a column vector as ``v' = q v q*``;
* ``log`` and ``exp`` use the paper's half-angle convention: a rotation by ``theta`` about
  the unit axis ``n`` is ``exp([0, theta/2 * n])``. Rotation vectors (full angle) live in
  :mod:`camsmooth.geometry.rotations`.

Every function broadcasts over leading axes. The core operations are written against the
array API, through :func:`namespace` (NumPy for NumPy input, ``array_api_compat``'s namespace
for torch tensors), so the same code runs on NumPy arrays and on torch tensors,
differentiably; that is how the torch backend avoids a second copy of the math. The curves
use the same :func:`namespace`, :func:`is_tensor` and :func:`asarray`.
Small-angle branches use series so that nearly equal inputs keep full relative accuracy.
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    import torch

Array = NDArray[np.float64]
#: What the functions here return: a float64 NumPy array, or a torch tensor for tensor input.
QuatArray: TypeAlias = "NDArray[np.float64] | torch.Tensor"
#: What they accept: anything NumPy reads as an array, or a torch tensor (kept as one).
QuatLike: TypeAlias = "ArrayLike | torch.Tensor"

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])

# Below this |x|, sin(x)/x = 1 - x^2/6 + x^4/120 to within one ulp.
_SINC_SERIES = 1e-3


def is_tensor(x: object) -> bool:
    """Whether ``x`` is a torch tensor (checked by its type's module: torch is not imported)."""
    return type(x).__module__.startswith("torch")


def namespace(*arrays: object) -> ModuleType:
    """The array namespace of ``arrays``, the one backend switch of the array-API code.

    NumPy itself for NumPy arrays and Python scalars (NumPy 2 implements the array API in its
    main namespace, and array_api_compat's NumPy wrapper costs 0.17 s to import); otherwise
    array_api_compat's namespace (torch), imported only then.
    """
    if all(isinstance(a, (np.ndarray, np.generic, float, int)) for a in arrays):
        return np
    from array_api_compat import array_namespace

    return array_namespace(*arrays)


def asarray(x: QuatLike) -> QuatArray:
    """``x`` itself if it is already an array-API array or a tensor, else a float64 NumPy array."""
    if hasattr(x, "__array_namespace__") or is_tensor(x):
        return x
    return np.asarray(x, dtype=np.float64)


def asquat(q: QuatLike) -> QuatArray:
    """``q`` as a float64 array (NumPy unless already a tensor) with a last axis of 4."""
    q = asarray(q)
    if tuple(q.shape[-1:]) != (4,):
        raise ValueError(f"quaternions need a last axis of length 4, got shape {tuple(q.shape)}")
    return q


def _norm(xp: ModuleType, a: QuatArray, keepdims: bool = False) -> QuatArray:
    return xp.sqrt(xp.sum(a * a, axis=-1, keepdims=keepdims))


def multiply(p: QuatLike, q: QuatLike) -> QuatArray:
    """Hamilton product ``p q`` (as rotations: apply ``q`` first, then ``p``)."""
    p, q = asquat(p), asquat(q)
    xp = namespace(p, q)
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return xp.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def conjugate(q: QuatLike) -> QuatArray:
    """``q* = (w, -x, -y, -z)``: the inverse of a unit quaternion."""
    q = asquat(q)
    xp = namespace(q)
    return xp.concat([q[..., :1], -q[..., 1:]], axis=-1)


def _scaled(xp: ModuleType, a: QuatArray) -> tuple[QuatArray, QuatArray]:
    """``(a / m, m)`` with ``m`` the largest ``|component|`` over the last axis (1 where all are
    0): the squares of ``a / m`` neither overflow nor underflow (1e155 squared is past float64's
    1.8e308, 1e-170 squared is zero), so ``m * |a / m|`` is the norm of any finite ``a``."""
    big = xp.max(xp.abs(a), axis=-1, keepdims=True)
    big = xp.where(big > 0, big, xp.ones_like(big))
    return a / big, big


def norm(q: QuatLike) -> QuatArray:
    """Euclidean norm over the last axis, without overflow for huge components."""
    q = asquat(q)
    xp = namespace(q)
    s, big = _scaled(xp, q)
    return _norm(xp, s) * big[..., 0]


def inverse(q: QuatLike) -> QuatArray:
    """``q^-1 = q* / |q|^2`` for any non-zero quaternion."""
    q = asquat(q)
    xp = namespace(q)
    n2 = xp.sum(q * q, axis=-1, keepdims=True)
    if bool(xp.any(n2 == 0)):
        raise ValueError("the zero quaternion has no inverse")
    return conjugate(q) / n2


def normalize(q: QuatLike) -> QuatArray:
    """``q / |q|``; raises on a zero or non-finite quaternion. Any finite components work
    (``(0, 0, 1e160, 1e160)`` too): the largest is divided out before the squares."""
    q = asquat(q)
    xp = namespace(q)
    if not bool(xp.all(xp.isfinite(q))):
        raise ValueError("quaternion has NaN or infinite components")
    if bool(xp.any(xp.all(q == 0, axis=-1))):
        raise ValueError("the zero quaternion has no direction")
    s, _ = _scaled(xp, q)
    return s / _norm(xp, s, keepdims=True)


def dot(p: QuatLike, q: QuatLike) -> QuatArray:
    """4-D dot product ``p . q`` (the cosine of the arc between unit quaternions)."""
    p, q = asquat(p), asquat(q)
    return namespace(p, q).sum(p * q, axis=-1)


def _cross(xp: ModuleType, a: QuatArray, b: QuatArray) -> QuatArray:
    return xp.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def rotate(q: QuatLike, v: QuatLike) -> QuatArray:
    """Rotate 3-vectors ``v`` by unit quaternions ``q``: ``v' = q v q*``."""
    q, v = asquat(q), asarray(v)
    xp = namespace(q, v)
    w, u = q[..., :1], q[..., 1:]
    # v' = v + 2w (u x v) + 2 u x (u x v): two cross products, no matrix.
    t = 2.0 * _cross(xp, u, v)
    return v + w * t + _cross(xp, u, t)


def sinc(x: QuatArray) -> QuatArray:
    """``sin(x)/x`` (unnormalised); works on arrays and tensors.

    On NumPy arrays the quotient itself, 1 at 0 (``sin`` is correctly rounded to within an
    ulp, and ``sin(x) = x`` for tiny ``x``: no digits are lost); elsewhere the series near 0,
    so that automatic differentiation never meets ``0/0``."""
    if isinstance(x, np.ndarray):
        out = np.sin(x)
        np.divide(out, x, out=out, where=x != 0)
        out[x == 0] = 1.0
        return out
    xp = namespace(x)
    small = xp.abs(x) < _SINC_SERIES
    xs = xp.where(small, xp.ones_like(x), x)
    x2 = x * x
    return xp.where(small, 1.0 - x2 / 6.0 + x2 * x2 / 120.0, xp.sin(xs) / xs)


def exp(v: QuatLike) -> QuatArray:
    """Exponential of pure quaternions given as 3-vectors ``v`` (half-angle convention).

    ``exp(v) = (cos|v|, sin|v| v/|v|)``: a rotation by ``2|v|`` about ``v``.
    """
    v = asarray(v)
    xp = namespace(v)
    a = _norm(xp, v, keepdims=True)
    return xp.concat([xp.cos(a), sinc(a) * v], axis=-1)


def log(q: QuatLike) -> QuatArray:
    """Logarithm of unit quaternions as 3-vectors: the inverse of :func:`exp`.

    Returns ``theta/2 * n`` with ``theta/2 = atan2(|xyz|, w)`` in ``[0, pi]``; the atan2 form
    keeps full accuracy near the identity, unlike ``arccos(w)``.
    """
    q = asquat(q)
    xp = namespace(q)
    s = _norm(xp, q[..., 1:], keepdims=True)
    half = xp.atan2(s, q[..., :1])
    return q[..., 1:] / (sinc(half) * _norm(xp, q, keepdims=True))


def power(q: QuatLike, t: QuatLike) -> QuatArray:
    """``q**t = exp(t log q)`` for unit ``q`` and real ``t`` (broadcast)."""
    lq = log(q)
    t = asarray(t)
    return exp(lq * t[..., None])


def angle(p: QuatLike, q: QuatLike) -> QuatArray:
    """Geodesic distance in SO(3) between the rotations ``p`` and ``q``, in radians.

    Sign-blind (``q`` and ``-q`` are the same rotation); in ``[0, pi]``. The arc between
    ``p`` and ``q`` on S^3 is ``2 atan2(|p - q|, |p + q|)`` and the rotation angle twice that;
    the chord form is accurate for tiny angles (``arccos`` of the dot product loses half the
    digits there).
    """
    p, q = asquat(p), asquat(q)
    xp = namespace(p, q)
    q = xp.where(dot(p, q)[..., None] < 0, -q, q)
    return 4.0 * xp.atan2(_norm(xp, p - q), _norm(xp, p + q))


def slerp(p: QuatLike, q: QuatLike, u: QuatLike) -> QuatArray:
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
    orthogonal to ``p`` is taken (``p i``).
    """
    p, q = asquat(p), asquat(q)
    u = asarray(u)
    xp = namespace(p, q, u)
    u = u[..., None]
    m = p + q
    d = q - p
    mn = _norm(xp, m, keepdims=True)
    theta = 2.0 * xp.atan2(_norm(xp, d, keepdims=True), mn)
    c = u - 0.5
    antipodal = mn == 0
    mn_safe = xp.where(antipodal, xp.ones_like(mn), mn)
    out = (xp.cos(c * theta) / mn_safe) * m + (c * sinc(c * theta) / sinc(0.5 * theta)) * d
    if bool(xp.any(antipodal)):
        perp = xp.stack([-p[..., 1], p[..., 0], p[..., 3], -p[..., 2]], axis=-1)  # p i
        half_turn = xp.cos(np.pi * u) * p + xp.sin(np.pi * u) * perp
        out = xp.where(antipodal, half_turn, out)
    return out


def dot_rows(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``p . q`` for NumPy quaternions given component first, ``p``, ``q (4, ...)``: ``w``,
    ``x``, ``y``, ``z`` summed in that order, as :func:`dot` and the norms sum them."""
    out = p[0] * q[0]
    out += p[1] * q[1]
    out += p[2] * q[2]
    out += p[3] * q[3]
    return out


def angle_rows(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """:func:`angle` for NumPy quaternions given component first, ``p``, ``q (4, m)``: the
    same operations in the same order, so the same values, on contiguous rows."""
    q = np.where(dot_rows(p, q) < 0, -q, q)
    a, b = p - q, p + q
    return 4.0 * np.arctan2(np.sqrt(dot_rows(a, a)), np.sqrt(dot_rows(b, b)))


def slerp_rows(p: np.ndarray, q: np.ndarray, u: np.ndarray) -> np.ndarray | None:
    """:func:`slerp` for NumPy quaternions given component first, ``p``, ``q (4, m)`` (each
    component a contiguous row) and ``u (m,)``: the same operations in the same order, so
    the same values, without the broadcasting of ``(m, 1)`` factors over ``(m, 4)`` rows
    (about 1.5 times faster). ``None`` where some pair is exactly opposite (then call
    :func:`slerp`, which takes a half-turn there)."""
    m = p + q
    d = q - p
    mn = np.sqrt(dot_rows(m, m))
    if not mn.all():
        return None
    dn = np.sqrt(dot_rows(d, d))
    theta = 2.0 * np.arctan2(dn, mn)
    c = u - 0.5
    ct = c * theta
    m *= np.cos(ct) / mn
    d *= c * sinc(ct) / sinc(0.5 * theta)
    m += d
    return m


def canonical(q: QuatLike) -> QuatArray:
    """The representative with ``w >= 0`` (ties broken by the first non-zero component)."""
    q = asquat(q)
    xp = namespace(q)
    lead = q[..., 0]
    for k in (1, 2, 3):
        lead = xp.where(lead != 0, lead, q[..., k])
    return xp.where(lead[..., None] < 0, -q, q)
