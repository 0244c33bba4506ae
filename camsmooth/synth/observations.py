"""What each camera of a scene sees: pixel observations of its points (COLMAP's tracks).

Pinhole projection without distortion; pixel coordinates with (0, 0) at the top-left corner
of the image, as COLMAP (OpenCV's pixel centres are 0.5 less); depths in metres.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.geometry import rotations as rt
from camsmooth.synth.scenes import SCENE_CAMERA
from camsmooth.trajectory import Camera, Trajectory

__all__ = ["observations"]

Array = NDArray[np.float64]


def observations(
    traj: Trajectory,
    points: Array,
    *,
    camera: Camera | None = None,
    max_per_image: int = 800,
    max_depth: float = 30.0,
    occlusion_cell_px: int = 24,
    seed: int = 0,
    chunk: int = 64,
    progress: bool = False,
) -> list[tuple[NDArray[np.intp], Array]]:
    """Pixel observations of ``points`` by every pose of ``traj``: ``[(indices, xy), ...]``.

    A point is seen when it is in front of the camera (depth 0.05 m to ``max_depth``), projects
    inside the image (pinhole, no distortion) and is not hidden: an approximate depth test on
    a grid of ``occlusion_cell_px`` pixel cells keeps points within 5 % (+5 cm) of the nearest
    point in their cell (0 turns occlusion off). At most ``max_per_image`` are kept per image
    (a seeded random subset). ``xy`` are pixel coordinates ``K X / z``
    with (0, 0) at the top-left corner of the image, as COLMAP (OpenCV's pixel centres are
    0.5 less); vectorised over chunks of ``chunk`` frames (``progress``: the frames done on
    stderr, :class:`camsmooth.parallel.ProgressReport`).
    """
    camera = camera or traj.camera or SCENE_CAMERA
    pts = np.asarray(points, float)
    rng = np.random.default_rng(seed)
    q_cw, t_cw = traj.cam_from_world()
    R = rt.matrix_from_quat(q_cw)
    out: list[tuple[NDArray[np.intp], Array]] = []
    gw = max(1, -(-camera.width // occlusion_cell_px)) if occlusion_cell_px else 1
    gh = max(1, -(-camera.height // occlusion_cell_px)) if occlusion_cell_px else 1
    from camsmooth.parallel import ProgressReport

    with ProgressReport("observations", len(traj), unit="frames", enabled=progress) as bar:
        for s in range(0, len(traj), chunk):
            Xc = np.einsum("fij,mj->fmi", R[s:s + chunk], pts) + t_cw[s:s + chunk, None, :]
            z = Xc[..., 2]
            zs = np.where(z > 0, z, 1.0)
            u = camera.fx * Xc[..., 0] / zs + camera.cx
            v = camera.fy * Xc[..., 1] / zs + camera.cy
            ok = (z > 0.05) & (z < max_depth) & (u >= 0) & (u < camera.width) & (v >= 0) & (
                v < camera.height)
            if occlusion_cell_px:
                f, m = np.nonzero(ok)
                cell = (f * gh + (v[f, m] // occlusion_cell_px).astype(int)) * gw + (
                    u[f, m] // occlusion_cell_px).astype(int)
                zmin = np.full(len(z) * gh * gw, np.inf)
                np.minimum.at(zmin, cell, z[f, m])
                hidden = z[f, m] > 1.05 * zmin[cell] + 0.05
                ok[f[hidden], m[hidden]] = False
            for k in range(len(z)):  # per image: only list building, the math is above
                idx = np.flatnonzero(ok[k])
                if len(idx) > max_per_image:
                    idx = np.sort(rng.choice(idx, max_per_image, replace=False))
                out.append((idx.astype(np.intp), np.column_stack([u[k, idx], v[k, idx]])))
            bar.advance(min(chunk, len(traj) - s))
    return out
