"""Writing a trajectory as a COLMAP model folder, through pycolmap.

pycolmap 4 needs a rig and a frame for every image: writing uses one trivial rig per camera
and one trivial frame per image (``frame_id = image_id``). The folder is written whole or not
at all, and read back before it replaces anything (pycolmap does not report a full disk).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from camsmooth.errors import CamsmoothError
from camsmooth.geometry.rotations import xyzw_from_quat
from camsmooth.io.atomic import atomic_dir
from camsmooth.io.colmap.cameras import _pycolmap, colmap_camera
from camsmooth.trajectory import Camera, Trajectory
from camsmooth.wording import count

__all__ = ["build_reconstruction", "write_colmap"]


def _observations_arrays(
    observations: Sequence[tuple[ArrayLike, ArrayLike]] | None, n_poses: int, n_points: int
) -> list[tuple[np.ndarray, np.ndarray]] | None:
    if observations is None:
        return None
    if len(observations) != n_poses:
        raise CamsmoothError(f"observations: {len(observations)} given for {count(n_poses, 'pose')}")
    out = []
    for i, (idx, xy) in enumerate(observations):
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2) if np.size(xy) else np.zeros((0, 2))
        if len(idx) != len(xy):
            raise CamsmoothError(
                f"observations of frame {i}: {len(idx)} point indices but {len(xy)} pixels"
            )
        if len(idx) and (idx.min() < 0 or idx.max() >= n_points):
            raise CamsmoothError(
                f"observations of frame {i}: point index out of range [0, {n_points})"
            )
        if len(np.unique(idx)) != len(idx):
            raise CamsmoothError(f"observations of frame {i}: a point is observed twice")
        if not np.isfinite(xy).all():
            raise CamsmoothError(f"observations of frame {i}: NaN or infinite pixel")
        out.append((idx, xy))
    return out


def build_reconstruction(
    traj: Trajectory,
    *,
    points: ArrayLike | None = None,
    colors: ArrayLike | None = None,
    observations: Sequence[tuple[ArrayLike, ArrayLike]] | None = None,
    camera: Camera | None = None,
) -> object:
    """A ``pycolmap.Reconstruction`` holding ``traj``'s poses as registered images.

    * One COLMAP camera (ids 1, 2, ...) per distinct :class:`Camera` of ``traj.cameras`` (or
      ``camera`` for every pose when the trajectory has none), each with its trivial rig.
    * Image ``i`` (id ``i + 1``) is named ``traj.names[i]`` or ``frame_{i:06d}.png``, and
      has the pose ``cam_from_world`` of ``traj`` pose ``i`` in a trivial frame.
    * ``points`` ``(M, 3)`` world points (ids ``1..M`` in order), ``colors`` ``(M, 3)``
      uint8 (default grey 128).
    * ``observations``: ``None`` or one ``(point_indices (K,), xy (K, 2))`` per pose: pixel
      observations (COLMAP pixel convention: the centre of the top-left pixel is
      ``(0.5, 0.5)``) of the 0-based ``points`` indices. They become the images' 2D points
      and the points' tracks.
    """
    pycolmap = _pycolmap()
    n = len(traj)
    if n == 0:
        raise CamsmoothError("cannot build a COLMAP model from an empty trajectory")
    if traj.cameras is not None:
        cams = traj.cameras
    elif camera is not None:
        cams = (camera,) * n
    else:
        raise CamsmoothError(
            "a COLMAP model needs camera intrinsics: the trajectory has none "
            "(give a camera, e.g. `fov` and `resolution`)"
        )
    names = traj.names if traj.names is not None else [f"frame_{i:06d}.png" for i in range(n)]
    if len(set(names)) != n:
        seen: set[str] = set()
        dup = next(s for s in names if s in seen or seen.add(s))
        raise CamsmoothError(f"image names must be unique for COLMAP; {dup!r} repeats")

    xyz = np.zeros((0, 3)) if points is None else np.asarray(points, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise CamsmoothError(f"points must have shape (M, 3), got {xyz.shape}")
    if not np.isfinite(xyz).all():
        raise CamsmoothError("points: NaN or infinite coordinate")
    m = len(xyz)
    if colors is None:
        rgb = np.full((m, 3), 128, dtype=np.uint8)
    else:
        rgb = np.asarray(colors)
        if rgb.shape != (m, 3):
            raise CamsmoothError(f"colors must have shape ({m}, 3), got {rgb.shape}")
        rgb = np.clip(np.rint(rgb), 0, 255).astype(np.uint8) if rgb.dtype != np.uint8 else rgb
    obs = _observations_arrays(observations, n, m)

    rec = pycolmap.Reconstruction()
    cam_ids: dict[Camera, int] = {}
    for cam in cams:
        if cam not in cam_ids:
            cam_ids[cam] = len(cam_ids) + 1
            rec.add_camera_with_trivial_rig(colmap_camera(cam, cam_ids[cam]))

    q_cw, t_cw = traj.cam_from_world()
    xyzw = xyzw_from_quat(q_cw)
    for i in range(n):
        image_id = i + 1
        if obs is not None and len(obs[i][0]):
            image = pycolmap.Image(name=names[i], keypoints=obs[i][1],
                                   camera_id=cam_ids[cams[i]], image_id=image_id)
        else:
            image = pycolmap.Image(name=names[i], camera_id=cam_ids[cams[i]], image_id=image_id)
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(xyzw[i]), t_cw[i])
        rec.add_image_with_trivial_frame(image, pose)

    # Tracks: group every (image, 2D index) by its 3D point, with one sort.
    if obs is not None and m:
        pt = np.concatenate([o[0] for o in obs])
        img = np.concatenate([np.full(len(o[0]), i + 1, dtype=np.int64) for i, o in enumerate(obs)])
        p2d = np.concatenate([np.arange(len(o[0]), dtype=np.int64) for o in obs])
        order = np.argsort(pt, kind="stable")
        pt, img, p2d = pt[order], img[order], p2d[order]
        bounds = np.searchsorted(pt, np.arange(m + 1))
        img_l, p2d_l = img.tolist(), p2d.tolist()
        for j in range(m):
            a, b = bounds[j], bounds[j + 1]
            track = pycolmap.Track(
                [pycolmap.TrackElement(img_l[k], p2d_l[k]) for k in range(a, b)]
            )
            rec.add_point3D(xyz[j], track, rgb[j])
        rec.update_point_3d_errors()  # per-point mean reprojection error, as COLMAP keeps it
    else:
        empty = pycolmap.Track()
        for j in range(m):
            rec.add_point3D(xyz[j], empty, rgb[j])
    return rec


def write_colmap(
    traj: Trajectory,
    path: str | os.PathLike[str],
    *,
    points: ArrayLike | None = None,
    colors: ArrayLike | None = None,
    observations: Sequence[tuple[ArrayLike, ArrayLike]] | None = None,
    camera: Camera | None = None,
    text: bool = False,
    force: bool = False,
) -> None:
    """Write ``traj`` as a COLMAP model folder ``path`` (binary, or text with ``text=True``).

    An existing folder is replaced only when camsmooth wrote it, or with ``force``
    (:func:`camsmooth.io.atomic.check_dir_target`); the model is read back before it
    replaces anything, so a full disk leaves the old one intact.

    The folder is written whole or not at all (it replaces an existing one); its parent
    must exist. See :func:`build_reconstruction` for ids, names and ``observations``.
    ``points``/``colors`` default to the trajectory's own scene points (``traj.points``, a
    :class:`~camsmooth.trajectory.PointCloud`) when it has some and no observations are given.
    """
    if points is None and observations is None and traj.points is not None and len(traj.points):
        points, colors = traj.points.xyz, traj.points.rgb
    for i, name in enumerate(traj.names or ()):
        if not name or "\0" in name or (text and any(c.isspace() for c in name)):
            why = ("is empty" if not name else "has a NUL" if "\0" in name
                   else "has white space (images.txt splits on it)")
            raise CamsmoothError(f"frame {i}: image name {name!r} {why}: the COLMAP model is not written")
    rec = build_reconstruction(traj, points=points, colors=colors, observations=observations,
                               camera=camera)
    path = Path(path)
    with atomic_dir(path, force=force) as tmp:
        try:
            if text:
                rec.write_text(str(tmp))
            else:
                rec.write(str(tmp))
        except Exception as exc:  # pycolmap reports I/O failures as RuntimeError/ValueError
            raise CamsmoothError(f"{path}: could not write the COLMAP model ({exc})") from None
        _verify_written(rec, tmp, path, text)


def _verify_written(rec: Any, folder: Path, path: Path, text: bool) -> None:
    """Read the written model back: pycolmap does not report a full disk (it leaves empty or
    short files), so the image and point counts must come back before anything is replaced.
    A binary model is walked first (numpy, fast): pycolmap reads a truncated file slowly."""
    from camsmooth.lazy import import_pycolmap

    pycolmap = import_pycolmap()

    from camsmooth.io.colmap.binary import check_binary_model
    from camsmooth.io.colmap.points3d import read_points3d

    try:
        if not text:
            lengths = check_binary_model(folder)
            read_points3d(folder, ".bin", lengths)
        back = pycolmap.Reconstruction(str(folder))
        ok = back.num_reg_images() == rec.num_reg_images() and back.num_points3D() == rec.num_points3D()
    except Exception:  # a short file: our walk's InputError, or pycolmap's bare RuntimeError
        ok = False
    if not ok:
        raise CamsmoothError(f"{path}: the COLMAP model did not write whole (is the disk full?); "
                             "nothing was replaced")
