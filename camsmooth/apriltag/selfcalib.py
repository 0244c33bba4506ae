"""Refine the camera intrinsics from the tag sequence itself (Zhang-style self-calibration).

A planar tag seen from several orientations determines the focal lengths and the principal
point (Zhang 2000): every view's homography gives two constraints on ``K``. When the
intrinsics a user has are slightly off (a rectified image whose principal point moved, a
calibration from another resolution), the poses come out biased in a way no smoothing
removes: on the dt-apriltags rotation series the given ``K`` compresses the 10 degree steps
next to the frontal view to 6-8 degrees, and the RMS reprojection error is 0.6 px where the
corners are good to 0.15 px.

:func:`refine_intrinsics` runs one bundle adjustment (``cv2.calibrateCameraExtended``) over
up to ``max_views`` frames, spread over the sequence, with the given camera as the start and
only the parameters ``params`` names free:

``focal``   fx, fy;
``pinhole`` fx, fy, cx, cy;
``radial``  fx, fy, cx, cy and the radial k1, k2.

The rest of the distortion stays as given. The result is used only when the views constrain
it: every free focal length known to ``max_rel_std`` (1 sigma, relative), the principal point
to ``max_rel_std`` of the image size, no focal length moved by more than a quarter, and a
lower reprojection error than the given camera's under the same adjustment. Otherwise the
given camera is kept and the reason says why. Units: pixels; metres for object points.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.lazy import optional_import
from camsmooth.trajectory import Camera

cv2 = optional_import("cv2", "AprilTag detection")

__all__ = ["REFINE_INTRINSICS", "IntrinsicsRefinement", "refine_intrinsics"]

#: the choices of ``params`` (and of ``camsmooth detect --refine-intrinsics``)
REFINE_INTRINSICS = ("none", "focal", "pinhole", "radial")

_FIX_ALL_DISTORTION = (cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | cv2.CALIB_FIX_K4
                       | cv2.CALIB_FIX_K5 | cv2.CALIB_FIX_K6 | cv2.CALIB_FIX_TANGENT_DIST)
_FLAGS = {
    "fixed": cv2.CALIB_FIX_FOCAL_LENGTH | cv2.CALIB_FIX_PRINCIPAL_POINT | _FIX_ALL_DISTORTION,
    "focal": cv2.CALIB_FIX_PRINCIPAL_POINT | _FIX_ALL_DISTORTION,
    "pinhole": _FIX_ALL_DISTORTION,
    "radial": _FIX_ALL_DISTORTION & ~(cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2),
}
#: the order of OpenCV's stdDeviationsIntrinsics
_STD_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2")


@dataclass(frozen=True)
class IntrinsicsRefinement:
    """What :func:`refine_intrinsics` did.

    ``camera``: the camera to use (the refined one when ``accepted``, else the input);
    ``refined``: the adjustment's camera whether accepted or not; ``rms_before_px`` /
    ``rms_after_px``: RMS corner reprojection error over the views used, with the given and
    the refined intrinsics (each with its own best poses); ``std``: 1-sigma uncertainty of
    each free parameter (pixels; k1, k2 unitless).
    """

    camera: Camera
    refined: Camera
    accepted: bool
    reason: str
    params: str
    views: int
    rms_before_px: float
    rms_after_px: float
    std: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, object]:
        """A JSON-ready record (the diagnostics file's ``intrinsics`` entry)."""
        c, r = self.camera, self.refined
        return {
            "params": self.params, "accepted": self.accepted, "reason": self.reason,
            "views": self.views, "rms_before_px": self.rms_before_px,
            "rms_after_px": self.rms_after_px,
            "used": {"fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy,
                     "distortion": list(c.distortion)},
            "refined": {"fx": r.fx, "fy": r.fy, "cx": r.cx, "cy": r.cy,
                        "distortion": list(r.distortion)},
            "std": self.std,
        }


def _distortion_vector(camera: Camera) -> tuple[NDArray[np.float64], int]:
    d = np.array(camera.distortion, dtype=np.float64)
    if len(d) > 8:
        raise CamsmoothError("intrinsics refinement supports at most 8 distortion coefficients "
                             f"(k1 k2 p1 p2 k3 k4 k5 k6), the camera has {len(d)}")
    n = 8 if len(d) > 5 else 5
    return np.concatenate([d, np.zeros(n - len(d))]), (cv2.CALIB_RATIONAL_MODEL if n == 8 else 0)


def _adjust(objects: list[NDArray], images: list[NDArray], camera: Camera, flags: int
            ) -> tuple[float, Camera, NDArray[np.float64]]:
    dist, model = _distortion_vector(camera)
    try:
        rms, K, d, _, _, std, _, _ = cv2.calibrateCameraExtended(
            objects, images, (camera.width, camera.height), camera.K.copy(), dist.copy(),
            flags=flags | model | cv2.CALIB_USE_INTRINSIC_GUESS,
            criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12))
    except cv2.error as exc:
        raise CamsmoothError(f"intrinsics refinement failed in OpenCV: {exc.err}") from None
    d = d.reshape(-1)
    if camera.distortion:
        distortion = tuple(float(v) for v in d[: max(len(camera.distortion), 4)])
    else:  # a pinhole camera stays pinhole unless k1, k2 were freed and moved
        distortion = () if not np.any(d[:2]) else (float(d[0]), float(d[1]), 0.0, 0.0)
    refined = replace(camera, fx=float(K[0, 0]), fy=float(K[1, 1]), cx=float(K[0, 2]),
                      cy=float(K[1, 2]), distortion=distortion)
    return float(rms), refined, np.asarray(std, dtype=np.float64).reshape(-1)


def refine_intrinsics(object_points: Sequence[NDArray[np.float64]],
                      image_points: Sequence[NDArray[np.float64]], camera: Camera, *,
                      params: str = "pinhole", max_views: int = 80,
                      max_rel_std: float = 0.01) -> IntrinsicsRefinement:
    """Refine ``camera`` from views of known points.

    ``object_points[v] (N_v, 3)`` in metres (a layout's or a tag's frame) and
    ``image_points[v] (N_v, 2)`` the detected (distorted) pixels of view ``v``; at least 4
    points per view. Views beyond ``max_views`` are thinned evenly over the sequence (the
    adjustment's normal equations grow with the square of the views).
    """
    if params not in REFINE_INTRINSICS or params == "none":
        raise CamsmoothError(f"params must be one of {', '.join(REFINE_INTRINSICS[1:])}, "
                             f"got {params!r}")
    if "FISHEYE" in camera.model.upper():
        raise CamsmoothError(f"intrinsics refinement does not support the {camera.model} model")
    keep = [v for v in range(len(object_points)) if len(object_points[v]) >= 4]
    if len(keep) > max_views:
        keep = [keep[i] for i in np.unique(np.linspace(0, len(keep) - 1, max_views).round()
                                           .astype(int))]
    objects = [np.asarray(object_points[v], np.float32).reshape(-1, 1, 3) for v in keep]
    images = [np.asarray(image_points[v], np.float32).reshape(-1, 1, 2) for v in keep]

    def refused(reason: str, rms0: float = float("nan"), rms1: float = float("nan"),
                refined: Camera = camera, std: dict[str, float] | None = None
                ) -> IntrinsicsRefinement:
        return IntrinsicsRefinement(camera, refined, False, reason, params, len(keep), rms0, rms1,
                                    std or {})

    need = 2 if params == "focal" else 3
    if len(keep) < need:
        return refused(f"{len(keep)} usable views; refining '{params}' needs at least {need}")
    rms0, _, _ = _adjust(objects, images, camera, _FLAGS["fixed"])
    rms1, refined, std_all = _adjust(objects, images, camera, _FLAGS[params])
    free = {"focal": ("fx", "fy"), "pinhole": ("fx", "fy", "cx", "cy"),
            "radial": ("fx", "fy", "cx", "cy", "k1", "k2")}[params]
    std = {k: float(std_all[_STD_NAMES.index(k)]) for k in free}
    scale = {"fx": camera.fx, "fy": camera.fy, "cx": camera.width, "cy": camera.height}
    loose = [f"{k} +- {100 * std[k] / scale[k]:.1f} %" for k in free if k in scale
             and not std[k] <= max_rel_std * scale[k]]
    if loose:
        return refused("the views do not constrain them: " + ", ".join(loose), rms0, rms1,
                       refined, std)
    jump = max(abs(refined.fx / camera.fx - 1.0), abs(refined.fy / camera.fy - 1.0))
    if jump > 0.25:
        return refused(f"the focal length would move by {100 * jump:.0f} %: check the "
                       "intrinsics file", rms0, rms1, refined, std)
    if not (0 <= refined.cx < camera.width and 0 <= refined.cy < camera.height):
        return refused("the principal point would leave the image", rms0, rms1, refined, std)
    if not rms1 < rms0:
        return refused(f"no lower reprojection error ({rms0:.3f} px)", rms0, rms1, refined, std)
    return IntrinsicsRefinement(refined, refined, True, "constrained by the views", params,
                                len(keep), rms0, rms1, std)
