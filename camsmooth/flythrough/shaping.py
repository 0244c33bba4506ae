"""Fly-through shaping: the steps between a fitted path and a renderer's camera file.

* :func:`override_intrinsics`: the render camera, from a chosen vertical field of view
  (degrees) and/or resolution, else the source camera's.
* :class:`Flythrough`: the step between a :class:`camsmooth.PosePath`'s samples and the
  frames a renderer gets: levelled (roll removed about the viewing direction relative to an
  up vector, estimated from the source cameras when not given; see
  :mod:`camsmooth.flythrough.horizon`) and with the render camera. It is applied to sampled
  trajectories, ``flythrough.shape(path.sample(...))``; the path stays a plain path.

Levelling is applied to the sampled poses (:func:`camsmooth.flythrough.horizon.level_horizon`), so
every output frame farther than 15 degrees from straight up or down has an exactly level
horizon; it is a smooth map of orientations there, so the samples of a smooth path stay
smooth. Through views nearer to vertical, where the horizon is undefined, the roll is kept
continuous instead (no half-turn flips), with one warning naming the frames. The up vector
is fixed once, from the source cameras, so all frames share it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.curves.path import PosePath
from camsmooth.curves.retiming import Retiming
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


@dataclass(frozen=True, eq=False)
class Flythrough:
    """The fly-through shaping of sampled poses, one explicit step after sampling.

    ``level``: remove roll about the viewing direction relative to ``up`` (the world up
    vector, unit 3-vector; ``None``: estimated from each sampled trajectory); ``camera``: the
    render camera; ``override``: every frame gets it (else only frames without a camera do).
    :meth:`for_path` makes one from the fly-through's choices.
    """

    level: bool = False
    up: NDArray[np.float64] | None = None
    camera: Camera | None = None
    override: bool = False

    @classmethod
    def for_path(
        cls,
        path: PosePath,
        *,
        source: Trajectory | None = None,
        level: bool = False,
        up: ArrayLike | None = None,
        fov: float | None = None,
        resolution: tuple[int, int] | None = None,
    ) -> Flythrough:
        """The shaping of ``path``'s samples. ``source``: the input trajectory (its cameras
        give the up estimate and the base camera, else ``path``'s camera). ``level``: remove
        roll; ``up``: the world up vector (default: estimated from ``source``, else from the
        samples). ``fov`` / ``resolution``: see :func:`render_camera`."""
        up_vector = None if up is None else np.asarray(up, dtype=np.float64).reshape(3)
        if level and up_vector is None and source is not None and len(source):
            up_vector = estimate_up(source.quaternions)
        base = source.cameras[0] if source is not None and source.cameras else path.camera
        return cls(bool(level), up_vector, render_camera(base, fov=fov, resolution=resolution),
                   fov is not None or resolution is not None)

    def shape(self, traj: Trajectory) -> Trajectory:
        """Apply the shaping steps to already sampled poses."""
        if self.level:
            traj = level_horizon(traj, self.up)
        if self.camera is not None and (self.override or traj.cameras is None):
            traj = traj.replace(cameras=self.camera)
        return traj

    def sample(self, path: PosePath, *args: Any, **kwargs: Any) -> Trajectory:
        """``path.sample(*args, **kwargs)``, shaped."""
        return self.shape(path.sample(*args, **kwargs))

    def keys(self, path: PosePath, timing: Retiming) -> Trajectory:
        """``path``'s keys, shaped, at the output times where the samples re-timed by
        ``timing`` pass them (see :meth:`PosePath.retimed_keys
        <camsmooth.curves.path.PosePath.retimed_keys>`): a viewer's keyframes. The keys are
        shaped as they are sampled, one per knot, before the re-timing drops any."""
        return path.retimed_keys(timing, self.sample(path, np.asarray(path.knots, dtype=np.float64)))
