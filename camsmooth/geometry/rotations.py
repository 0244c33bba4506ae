"""Conversions between unit quaternions and other rotation representations.

All quaternions are ``(w, x, y, z)``; matrices are the usual column-vector rotation matrices
(``v' = R v``, ``R[0, 1] = 2(xy - wz)``). Shoemake multiplies row vectors, so the matrices
printed in his section 2.3 and Appendix I are the *transpose* of ``R`` here; every function
below is tested against ``scipy.spatial.transform.Rotation`` instead of the printed page.

Rotation vectors are full-angle (``angle * axis``, radians); Euler angles are radians.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.quaternion import Array

__all__ = [
    "matrix_from_quat",
    "quat_from_matrix",
    "orthonormalize",
    "rotvec_from_quat",
    "quat_from_rotvec",
    "axis_angle_from_quat",
    "quat_from_axis_angle",
    "quat_from_euler",
    "euler_from_quat",
    "quat_from_xyzw",
    "xyzw_from_quat",
]


def quat_from_xyzw(q: ArrayLike) -> Array:
    """Reorder scipy/TUM/pycolmap ``(x, y, z, w)`` to camsmooth's ``(w, x, y, z)``."""
    q = qt.asquat(q)
    return q[..., [3, 0, 1, 2]]


def xyzw_from_quat(q: ArrayLike) -> Array:
    """Reorder camsmooth's ``(w, x, y, z)`` to ``(x, y, z, w)``."""
    q = qt.asquat(q)
    return q[..., [1, 2, 3, 0]]


def matrix_from_quat(q: ArrayLike) -> Array:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions (normalised first)."""
    q = qt.normalize(q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    rows = [
        [1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)],
        [2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)],
        [2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def orthonormalize(m: ArrayLike) -> Array:
    """The nearest rotation matrix (Frobenius norm) to each ``(..., 3, 3)`` matrix, by SVD."""
    m = np.asarray(m, dtype=np.float64)
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    d = np.where(d == 0, 1.0, d)
    u = u.copy()
    u[..., :, 2] *= d[..., None]  # flip the weakest direction if det would be -1
    return u @ vt


ROTATION_TOL = 1e-3  # a "rotation" matrix further than this from orthonormal is warned about


def check_rotation_matrices(m: ArrayLike, what: str = "pose") -> None:
    """Refuse matrices that are no rotation at all (determinant <= 0: a reflection or
    singular), and warn once (first index, count, deviation) for those further than
    :data:`ROTATION_TOL` from orthonormal (scaled or sheared), which the conversions replace
    by the nearest rotation."""
    import warnings

    from camsmooth.errors import CamsmoothError

    m = np.asarray(m, dtype=np.float64).reshape(-1, 3, 3)
    if len(m) == 0:
        return
    det = np.linalg.det(m)
    bad = ~(det > 0)
    if bad.any():
        i = int(np.argmax(bad))
        raise CamsmoothError(f"{what} {i}: its rotation part has determinant {float(det[i]):.3g} "
                             "(a reflection or a singular matrix), not a rotation")
    dev = np.abs(np.einsum("nji,njk->nik", m, m) - np.eye(3)).max(axis=(1, 2))
    off = dev > ROTATION_TOL
    if off.any():
        i = int(np.argmax(off))
        more = f" ({int(off.sum())} in all)" if off.sum() > 1 else ""
        warnings.warn(f"{what} {i}: its rotation part is off a rotation by {float(dev[i]):.3g} "
                      f"(max |R^T R - I|; scaled or sheared), replaced by the nearest rotation{more}",
                      stacklevel=3)


def quat_from_matrix(m: ArrayLike, *, tol: float = 1e-9) -> Array:
    """Unit quaternions ``(..., 4)`` of rotation matrices ``(..., 3, 3)``.

    Matrices that are not orthonormal within ``tol`` (max abs entry of ``R^T R - I``) or have
    a negative determinant are first replaced by the nearest rotation (:func:`orthonormalize`).
    Then Shepperd's method: of ``4w^2, 4x^2, 4y^2, 4z^2`` (linear in the diagonal) take the
    largest, a square root for that component and divisions by it for the rest. Unlike
    Appendix I.2's test ``w^2 > eps``, the divisor is never smaller than 1/2, so every
    component is accurate to a few ulps. The result has ``w >= 0``.
    """
    m = np.asarray(m, dtype=np.float64)
    if m.shape[-2:] != (3, 3):
        raise ValueError(f"rotation matrices need shape (..., 3, 3), got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError("rotation matrix has NaN or infinite entries")
    err = np.abs(np.swapaxes(m, -1, -2) @ m - np.eye(3)).max(axis=(-2, -1))
    bad = (err > tol) | (np.linalg.det(m) < 0)
    if np.any(bad):
        m = np.where(bad[..., None, None], orthonormalize(m), m)

    r00, r01, r02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    r10, r11, r12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    r20, r21, r22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    # Four times the squares of w, x, y, z.
    sq = np.stack(
        [1 + r00 + r11 + r22, 1 + r00 - r11 - r22, 1 - r00 + r11 - r22, 1 - r00 - r11 + r22],
        axis=-1,
    )
    # For each branch: the 4 components times 4*(chosen component).
    cand = np.stack(
        [
            np.stack([sq[..., 0], r21 - r12, r02 - r20, r10 - r01], axis=-1),
            np.stack([r21 - r12, sq[..., 1], r01 + r10, r02 + r20], axis=-1),
            np.stack([r02 - r20, r01 + r10, sq[..., 2], r12 + r21], axis=-1),
            np.stack([r10 - r01, r02 + r20, r12 + r21, sq[..., 3]], axis=-1),
        ],
        axis=-2,
    )
    k = np.argmax(sq, axis=-1)
    q = np.take_along_axis(cand, k[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return qt.canonical(q)


def rotvec_from_quat(q: ArrayLike) -> Array:
    """Rotation vectors ``angle * axis`` (radians, angle in ``[0, pi]``)."""
    q = qt.canonical(qt.normalize(q))
    return 2.0 * qt.log(q)


def quat_from_rotvec(v: ArrayLike) -> Array:
    """Unit quaternions of rotation vectors ``angle * axis`` (radians)."""
    return qt.exp(0.5 * np.asarray(v, dtype=np.float64))


def axis_angle_from_quat(q: ArrayLike) -> tuple[Array, Array]:
    """``(axis (..., 3), angle (...))``, angle in ``[0, pi]``; axis x for the identity."""
    v = rotvec_from_quat(q)
    a = np.linalg.norm(v, axis=-1)
    safe = np.where(a > 0, a, 1.0)[..., None]
    axis = np.where(a[..., None] > 0, v / safe, np.array([1.0, 0.0, 0.0]))
    return axis, a


def quat_from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> Array:
    """Unit quaternion of a rotation by ``angle`` (radians) about ``axis`` (normalised)."""
    axis = np.asarray(axis, dtype=np.float64)
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("rotation axis must be non-zero")
    return quat_from_rotvec(axis / n * np.asarray(angle, dtype=np.float64)[..., None])


_AXES = {"x": 0, "y": 1, "z": 2}


def _parse_sequence(seq: str) -> tuple[list[int], bool]:
    if len(seq) != 3 or not (seq.isupper() or seq.islower()):
        raise ValueError(
            f"Euler sequence {seq!r}: three axes, all lower case (extrinsic) or all upper case (intrinsic)"
        )
    axes = [_AXES.get(c.lower(), -1) for c in seq]
    if -1 in axes or axes[0] == axes[1] or axes[1] == axes[2]:
        raise ValueError(f"Euler sequence {seq!r}: axes from x, y, z, no two consecutive equal")
    return axes, seq.isupper()


def quat_from_euler(seq: str, angles: ArrayLike) -> Array:
    """Quaternions of Euler angles (radians), in any of the 12 axis sequences.

    Same convention as scipy: lower case ``'xyz'`` is extrinsic (about the fixed axes, first
    angle applied first), upper case ``'XYZ'`` intrinsic (about the moving axes). The paper's
    roll-pitch-yaw (Appendix I.3, ``q = q_yaw q_pitch q_roll``) is ``('ZYX', (yaw, pitch, roll))``.
    """
    axes, intrinsic = _parse_sequence(seq)
    angles = np.asarray(angles, dtype=np.float64)
    if angles.shape[-1:] != (3,):
        raise ValueError(f"Euler angles need a last axis of length 3, got {angles.shape}")
    elementary = []
    for i, ax in enumerate(axes):
        half = 0.5 * angles[..., i]
        e = np.zeros(angles.shape[:-1] + (4,))
        e[..., 0] = np.cos(half)
        e[..., 1 + ax] = np.sin(half)
        elementary.append(e)
    a, b, c = elementary
    # Intrinsic: R = R1 R2 R3. Extrinsic: R = R3 R2 R1.
    q = qt.multiply(qt.multiply(a, b), c) if intrinsic else qt.multiply(qt.multiply(c, b), a)
    return q


def euler_from_quat(seq: str, q: ArrayLike) -> Array:
    """Euler angles (radians) of unit quaternions, in any of the 12 sequences.

    The direct method of Bernardes and Viollet (2022), which scipy also uses, so results
    match ``Rotation.as_euler`` including its choice at gimbal lock (third angle set to 0).
    The middle angle is in ``[0, pi]`` for proper Euler sequences and ``[-pi/2, pi/2]`` for
    Tait-Bryan ones; the others are in ``[-pi, pi]``.
    """
    axes, intrinsic = _parse_sequence(seq)
    q = qt.normalize(q)
    if intrinsic:
        axes = axes[::-1]  # an intrinsic sequence is the reversed extrinsic one
    i, j, k = axes
    proper = i == k
    if proper:
        k = 3 - i - j
    sign = (i - j) * (j - k) * (k - i) // 2  # +1 for an even permutation of (x, y, z)
    w, v = q[..., 0], q[..., 1:]
    if proper:
        a, b, c, d = w, v[..., i], v[..., j], v[..., k] * sign
    else:
        a = w - v[..., j]
        b = v[..., i] + v[..., k] * sign
        c = v[..., j] + w
        d = v[..., k] * sign - v[..., i]
    mid = 2.0 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
    half_sum = np.arctan2(b, a)
    half_diff = np.arctan2(d, c)
    eps = 1e-7
    at_zero = np.abs(mid) <= eps
    at_pi = np.abs(mid - np.pi) <= eps
    lock = at_zero | at_pi
    # Slots of the outer angles: an intrinsic sequence was reversed above.
    slot_first, slot_third = (2, 0) if intrinsic else (0, 2)
    out = np.empty(q.shape[:-1] + (3,))
    out[..., slot_first] = half_sum - half_diff
    out[..., slot_third] = half_sum + half_diff
    # At gimbal lock only the sum (or difference) is defined: all of it goes to angle 0.
    locked = np.where(at_zero, 2.0 * half_sum, 2.0 * half_diff * (1.0 if intrinsic else -1.0))
    out[..., 0] = np.where(lock, locked, out[..., 0])
    out[..., 2] = np.where(lock, 0.0, out[..., 2])
    out[..., 1] = mid
    if not proper:
        out[..., slot_third] *= sign
        out[..., 1] -= np.pi / 2
    # Wrap to [-pi, pi] without moving angles already inside.
    out = np.where(out < -np.pi, out + 2 * np.pi, out)
    out = np.where(out > np.pi, out - 2 * np.pi, out)
    return out
