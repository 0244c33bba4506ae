"""Alignment of the estimate onto the reference: Umeyama (1991) on the matched positions.

As evo's ``core/geometry.py`` (``umeyama_alignment``) and ``core/trajectory.py``
(``PosePath3D.align``): ``none``, ``se3`` (rotation and translation) or ``sim3`` (with scale);
the estimate is mapped as ``p' = s R p + t``, ``R' = R R_est``. ``scale`` corrects the scale
only, as evo's ``correct_scale`` without ``align``: ``s`` is the Sim(3) Umeyama scale, applied
as ``p' = s p`` (no rotation, no translation).

Positions and translations in metres, rotations as 3x3 matrices acting on column vectors,
quaternions ``(w, x, y, z)``; reports (``to_dict``) give the rotation's angle in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.evaluation.association import Matched
from camsmooth.evaluation.errors import rotation_angle
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.summaries import summary_repr, summary_str
from camsmooth.trajectory import Trajectory

__all__ = ["Alignment", "umeyama", "align", "AlignKind"]

Array = NDArray[np.float64]
AlignKind = Literal["none", "se3", "sim3", "scale"]


@dataclass(frozen=True)
class Alignment:
    """``p' = scale * rotation @ p + translation``; orientations ``R' = rotation @ R``.

    ``kind`` ``scale`` (scale correction only) has the identity rotation, zero translation
    and the Sim(3) Umeyama scale."""

    kind: str
    rotation: Array
    translation: Array
    scale: float

    @classmethod
    def identity(cls) -> Alignment:
        return cls("none", np.eye(3), np.zeros(3), 1.0)

    def apply(self, quaternions: ArrayLike, positions: ArrayLike) -> tuple[Array, Array]:
        qa = rt.quat_from_matrix(self.rotation)
        q = qt.multiply(qa, np.asarray(quaternions, float))
        p = self.scale * np.asarray(positions, float) @ self.rotation.T + self.translation
        return q, p

    def apply_to(self, traj: Trajectory) -> Trajectory:
        """Every pose of ``traj`` mapped, matched or not (to write or draw the whole aligned
        estimate, as evo's ``--save_as_tum`` after ``-a``); times, origin and metadata kept."""
        q, p = self.apply(traj.quaternions, traj.positions)
        return traj.replace(quaternions=q, positions=p)

    def summary(self) -> str:
        """The transform in one line: its kind, rotation angle (deg), translation (m), scale."""
        if self.kind == "none":
            return "none"
        if self.kind == "scale":
            return f"scale only, {self.scale:.6g}"
        d = self.to_dict()
        moved = ", ".join(f"{v:.4g}" for v in d["translation_m"])
        return (f"{self.kind}, rotation {d['rotation_angle_deg']:.4g} deg, translation "
                f"[{moved}] m, scale {self.scale:.6g}")

    __repr__ = summary_repr
    __str__ = summary_str

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "rotation": self.rotation.tolist(),
            "rotation_angle_deg": float(np.degrees(rotation_angle(rt.quat_from_matrix(self.rotation),
                                                                  qt.IDENTITY))),
            "translation_m": self.translation.tolist(),
            "scale": float(self.scale),
        }


def umeyama(x: ArrayLike, y: ArrayLike, *, with_scale: bool = False) -> tuple[Array, Array, float]:
    """Least-squares ``(R, t, s)`` minimising ``sum |y_i - (s R x_i + t)|^2`` (Umeyama 1991).

    ``x``, ``y``: ``(N, 3)`` corresponding points. ``s = 1`` unless ``with_scale``. Raises
    when the points are degenerate (all on one line or one point), as evo does.
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.shape != y.shape or x.ndim != 2:
        raise CamsmoothError(f"umeyama: point sets of shapes {x.shape} and {y.shape}")
    n, m = x.shape
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mx, y - my
    sigma_x = float(np.einsum("ij,ij->", xc, xc)) / n
    cov = yc.T @ xc / n
    u, d, vt = np.linalg.svd(cov)
    if np.count_nonzero(d > np.finfo(d.dtype).eps) < m - 1:
        raise CamsmoothError(
            "cannot align: the matched positions are degenerate (one point or on a line); "
            "use `alignment` none"
        )
    s = np.ones(m)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[-1] = -1.0
    r = (u * s) @ vt
    c = float((d * s).sum() / sigma_x) if with_scale else 1.0
    t = my - c * r @ mx
    return r, t, c


def align(matched: Matched, kind: AlignKind = "none") -> Alignment:
    """The transform that maps the matched estimate onto the reference (``kind``)."""
    if kind == "none":
        return Alignment.identity()
    if kind not in ("se3", "sim3", "scale"):
        raise CamsmoothError(f"unknown alignment {kind!r} (none, se3, sim3, scale)")
    r, t, s = umeyama(matched.est_positions, matched.ref_positions, with_scale=kind != "se3")
    if not s > 0:
        raise CamsmoothError("cannot align: the Sim(3) scale came out as zero")
    if kind == "scale":  # as evo's correct_scale without align: p' = s p, nothing else
        return Alignment(kind, np.eye(3), np.zeros(3), s)
    return Alignment(kind, r, t, s)
