"""Fly-through shaping: the steps between a fitted path and a renderer's camera file.

* :func:`override_intrinsics`: the render camera, from a chosen vertical field of view
  (degrees) and/or resolution, else the source camera's.
* :class:`Flythrough`: a :class:`camsmooth.PosePath` whose samples come out levelled (roll
  removed about the viewing direction relative to an up vector, estimated from the source
  cameras when not given; see :mod:`camsmooth.flythrough.horizon`) and with the render camera.

Levelling is applied to the sampled poses (:func:`camsmooth.flythrough.horizon.level_horizon`), so
every output frame farther than 15 degrees from straight up or down has an exactly level
horizon; it is a smooth map of orientations there, so the samples of a smooth path stay
smooth. Through views nearer to vertical, where the horizon is undefined, the roll is kept
continuous instead (no half-turn flips), with one warning naming the frames. The up vector
is fixed once, from the source cameras, so all frames share it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from camsmooth.errors import CamsmoothError
from camsmooth.flythrough.horizon import estimate_up, level_horizon
from camsmooth.trajectory import Camera, Trajectory

__all__ = ["override_intrinsics", "render_camera", "Flythrough"]


def render_camera(
    base: Camera | None,
    *,
    fov: float | None = None,
    resolution: tuple[int, int] | None = None,
) -> Camera | None:
    """The render camera: a centred, square-pixel pinhole.

    * ``fov`` (vertical, degrees) and ``resolution`` ``(width, height)``: exactly those;
    * ``resolution`` only: ``base``'s vertical field of view at that size;
    * ``fov`` only: ``base``'s size with that field of view;
    * neither: ``base`` unchanged (``None`` stays ``None``).
    """
    if fov is None and resolution is None:
        return base
    if resolution is None:
        if base is None:
            raise CamsmoothError("`fov` needs a resolution: the input has no camera (give "
                                 "`resolution` WxH)")
        resolution = (base.width, base.height)
    w, h = (int(v) for v in resolution)
    if w <= 0 or h <= 0:
        raise CamsmoothError(f"resolution must be positive, got {w}x{h}")
    if fov is None:
        if base is None:
            raise CamsmoothError("`resolution` needs a field of view: the input has no camera "
                                 "(give `fov` DEG)")
        fov = base.vertical_fov_deg
    return Camera.from_fov(w, h, float(fov))


def override_intrinsics(
    traj: Trajectory,
    *,
    fov: float | None = None,
    resolution: tuple[int, int] | None = None,
    base: Camera | None = None,
) -> Trajectory:
    """``traj`` with every pose given the render camera of :func:`render_camera`.

    ``base`` is the camera to start from (default: ``traj``'s first camera).
    """
    if fov is None and resolution is None:
        return traj
    cam = render_camera(base if base is not None else traj.camera, fov=fov,
                        resolution=resolution)
    return traj.replace(cameras=cam)


class Flythrough:
    """A fitted path with fly-through shaping applied to whatever it samples.

    Behaves like the wrapped path (attributes are passed through); :meth:`sample` takes the
    same arguments and returns the levelled, re-calibrated trajectory.

    ``source``: the input trajectory (its cameras give the up estimate and the base camera).
    ``level``: remove roll; ``up``: the world up vector (default: estimated from ``source``,
    else from the samples). ``fov`` / ``resolution``: see :func:`render_camera`.
    """

    def __init__(
        self,
        path: Any,
        *,
        source: Trajectory | None = None,
        level: bool = False,
        up: ArrayLike | None = None,
        fov: float | None = None,
        resolution: tuple[int, int] | None = None,
    ) -> None:
        self.path = path
        self.level = bool(level)
        self.up = None if up is None else np.asarray(up, dtype=np.float64).reshape(3)
        if self.level and self.up is None and source is not None and len(source):
            self.up = estimate_up(source.quaternions)
        base = None
        if source is not None and source.cameras:
            base = source.cameras[0]
        elif getattr(path, "camera", None) is not None:
            base = path.camera
        self.camera = render_camera(base, fov=fov, resolution=resolution)
        self.override = fov is not None or resolution is not None

    def __getattr__(self, name: str) -> Any:
        return getattr(self.path, name)

    def shape(self, traj: Trajectory) -> Trajectory:
        """Apply the shaping steps to already sampled poses."""
        if self.level:
            traj = level_horizon(traj, self.up)
        if self.camera is not None and (self.override or traj.cameras is None):
            traj = traj.replace(cameras=self.camera)
        return traj

    def sample(self, *args: Any, **kwargs: Any) -> Trajectory:
        return self.shape(self.path.sample(*args, **kwargs))
