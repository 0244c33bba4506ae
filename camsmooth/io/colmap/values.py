"""The values of a COLMAP model that pycolmap lets through or reports obscurely, refused.

:func:`check_values` refuses, naming the file and the image: a NaN, infinite or zero rotation
quaternion and a non-finite translation as the file holds them (pycolmap normalises
quaternions silently), a model without cameras, an image, rig or frame naming a camera, rig
or image the model does not have (pycolmap: ``Rig with ID 1 does not exist``, ``Check
failed``). Image names that are not UTF-8 are refused while the tables are read.

Which poses pycolmap uses: with ``frames`` the frames' ``rig_from_world`` composed with the
rigs' ``sensor_from_rig`` (the poses in images.bin/.txt are then ignored); without it (COLMAP
3 models), the images' own ``cam_from_world``. :func:`check_values` checks those.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from camsmooth.errors import InputError
from camsmooth.io.colmap.tables import _CAMERA, FrameTable, ImageTable, PoseTable, RigTable
from camsmooth.trajectory import MAX_COORDINATE

__all__ = ["MAX_CENTRE_DISTANCE", "check_values"]


# A quaternion normalises to a rotation without under- or overflow only in this norm range;
# outside it (COLMAP writes unit quaternions) the record is corrupt, not a pose.
_QUAT_NORM = (1e-6, 1e6)


# The farthest a camera centre (or a rig's, or a sensor from its rig) may lie from the origin,
# in model units. Beyond it a double resolves less than 2e-4 of a unit (relative precision
# 2.2e-16), too coarse for camera motion, and the fit's squares and cubes of coordinates
# overflow near 1e308: such a centre is a corrupt value (a tvec of 1e308), not a
# reconstruction (ECEF coordinates in metres stay below 1e7). The same bound as every
# trajectory's coordinates (camsmooth.trajectory.MAX_COORDINATE).
MAX_CENTRE_DISTANCE = MAX_COORDINATE


def _fmt(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(x):.6g}" for x in v) + ")"


def _check_poses(poses: PoseTable, describe: Callable[[int], str]) -> None:
    """Refuse the first record whose quaternion is not finite or not near unit length
    (:data:`_QUAT_NORM`; zero included) or whose translation is not finite or longer than
    :data:`MAX_CENTRE_DISTANCE` (a rotation keeps lengths: the centre is as far)."""
    q, t = poses.q, poses.t
    if not len(q):
        return
    with np.errstate(all="ignore"):
        big = np.abs(q).max(axis=1)
        norm = big * np.linalg.norm(q / np.where(big > 0, big, 1.0)[:, None], axis=1)
        finite_q = np.isfinite(q).all(axis=1)
        bad_q = ~finite_q | ~((norm >= _QUAT_NORM[0]) & (norm <= _QUAT_NORM[1]))
        finite_t = np.isfinite(t).all(axis=1)
        big = np.abs(t).max(axis=1)
        length = big * np.linalg.norm(t / np.where(big > 0, big, 1.0)[:, None], axis=1)
        bad_t = ~finite_t | ~(length <= MAX_CENTRE_DISTANCE)
    bad = bad_q | bad_t
    if not bad.any():
        return
    i = int(np.argmax(bad))
    if not finite_q[i]:
        what = f"its rotation quaternion (qw, qx, qy, qz) = {_fmt(q[i])} is not finite"
    elif bad_q[i]:
        zero = "zero" if norm[i] == 0 else f"of norm {norm[i]:.3g}"
        what = (f"its rotation quaternion (qw, qx, qy, qz) = {_fmt(q[i])} is {zero}: "
                "no rotation")
    elif not finite_t[i]:
        what = f"its translation (tx, ty, tz) = {_fmt(t[i])} is not finite"
    else:
        what = (f"its translation (tx, ty, tz) = {_fmt(t[i])} is {length[i]:.3g} long, beyond "
                f"{MAX_CENTRE_DISTANCE:.0e}: a corrupt value, not a pose")
    raise InputError(f"{describe(i)}: {what}", poses.path, poses.line(i))


def _missing(values: np.ndarray, have: np.ndarray) -> int | None:
    """Index of the first of ``values`` not in ``have``, or ``None``."""
    out = ~np.isin(values, have)
    return int(np.argmax(out)) if out.any() else None


def _list(ids: np.ndarray, most: int = 8) -> str:
    u = np.unique(ids)
    more = f", ... ({len(u)} in all)" if len(u) > most else ""
    return ", ".join(str(int(x)) for x in u[:most]) + more


def check_values(cameras_path: Path, cameras: np.ndarray, images: ImageTable,
                 rigs: RigTable | None, frames: FrameTable | None) -> None:
    """Refuse, as one :class:`InputError` naming the file, the record and what is wrong:

    * a model without cameras, and an image whose camera is not in the cameras file;
    * with rigs: a rig sensor camera that is not in the cameras file; with frames: a frame
      of a rig the rigs file does not have, a frame listing an image that images does not
      have, or listing it as another camera's than the image says;
    * a pose pycolmap would use (see the module notes) with a NaN, infinite or zero
      quaternion (or one far from unit length), or a translation that is not finite or
      longer than :data:`MAX_CENTRE_DISTANCE`.

    Names that are not UTF-8 are refused while the tables are read.
    """
    if len(cameras) == 0:
        raise InputError("the model has no cameras", cameras_path)
    name_of = dict(zip(images.ids.tolist(), images.names, strict=True))
    cams = cameras_path.name

    def image(i: int) -> str:
        return f"image {int(images.ids[i])} {images.names[i]!r}"

    i = _missing(images.camera_ids, cameras)
    if i is not None:
        raise InputError(f"{image(i)} refers to camera {int(images.camera_ids[i])}, which "
                         f"{cams} does not have (its cameras: {_list(cameras)})",
                         images.poses.path, images.poses.line(i))
    if rigs is not None:
        cam_rows = np.flatnonzero(rigs.types == _CAMERA)
        j = _missing(rigs.sensor_ids[cam_rows], cameras)
        if j is not None:
            k = int(cam_rows[j])
            raise InputError(f"rig {int(rigs.rig_ids[k])} has camera {int(rigs.sensor_ids[k])} "
                             f"as a sensor, which {cams} does not have", rigs.poses.path,
                             rigs.poses.line(k))
    if frames is None:
        _check_poses(images.poses, image)
        return
    _check_frame_links(frames, images, rigs, name_of)

    def frame(i: int) -> str:
        mine = frames.data_id[(frames.data_frame == i) & (frames.data_type == _CAMERA)]
        shown = ", ".join(f"{int(d)} {name_of.get(int(d), '?')!r}" for d in mine[:3])
        return f"frame {int(frames.ids[i])} (image {shown})" if len(mine) else \
            f"frame {int(frames.ids[i])}"

    _check_poses(frames.poses, frame)
    if rigs is not None:
        def sensor(k: int) -> str:
            sid = int(rigs.sensor_ids[k])
            mine = images.ids[images.camera_ids == sid]
            seen = f", the pose of image {int(mine[0])} {name_of[int(mine[0])]!r} and others" \
                if len(mine) else ""
            return f"rig {int(rigs.rig_ids[k])}, sensor {sid} (sensor_from_rig{seen})"

        _check_poses(rigs.poses, sensor)


def _check_frame_links(frames: FrameTable, images: ImageTable, rigs: RigTable | None,
                       name_of: dict[int, str]) -> None:
    """Frames name rigs and images the model has, each image as its own camera's."""
    path = frames.poses.path
    if rigs is not None:
        i = _missing(frames.rig_ids, rigs.rig_ids)
        if i is not None:
            raise InputError(f"frame {int(frames.ids[i])} is of rig {int(frames.rig_ids[i])}, "
                             f"which {rigs.poses.path.name} does not have", path,
                             frames.poses.line(i))
    cam = np.flatnonzero(frames.data_type == _CAMERA)
    j = _missing(frames.data_id[cam], images.ids)
    if j is not None:
        k = int(cam[j])
        f = int(frames.data_frame[k])
        raise InputError(f"frame {int(frames.ids[f])} lists image {int(frames.data_id[k])}, "
                         f"which {images.poses.path.name} does not have", path,
                         frames.poses.line(f))
    order = np.argsort(images.ids, kind="stable")
    at = order[np.searchsorted(images.ids[order], frames.data_id[cam])]
    wrong = np.flatnonzero(images.camera_ids[at] != frames.data_sensor[cam])
    if len(wrong):
        k, im = int(cam[wrong[0]]), int(at[wrong[0]])
        f = int(frames.data_frame[k])
        raise InputError(
            f"frame {int(frames.ids[f])} lists image {int(images.ids[im])} "
            f"{name_of[int(images.ids[im])]!r} as camera {int(frames.data_sensor[k])}'s, but "
            f"{images.poses.path.name} gives it camera {int(images.camera_ids[im])}", path,
            frames.poses.line(f))
