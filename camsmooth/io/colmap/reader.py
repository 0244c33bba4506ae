"""Reading a COLMAP model (or a ``pycolmap.Reconstruction``) into a trajectory.

COLMAP stores **cam_from_world** ``(R_cw, t)``; camsmooth stores world_from_cam, so
``q_wc = conj(q_cw)`` and the camera centre is ``c = -R_cw^T t``. pycolmap 4's
``Rotation3d.quat`` is ``(x, y, z, w)``; camsmooth is ``(w, x, y, z)``. Camera axes are the
same in both (x right, y down, z forward); nothing is flipped.
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import PurePosixPath
from typing import Any

import numpy as np

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.rotations import quat_from_xyzw
from camsmooth.io.colmap.cameras import camera_from_colmap
from camsmooth.io.colmap.model import load_reconstruction, locate_model
from camsmooth.io.colmap.points3d import read_points3d
from camsmooth.io.colmap.values import MAX_CENTRE_DISTANCE
from camsmooth.io.reports import ImportReport
from camsmooth.names import natural_key
from camsmooth.trajectory import PointCloud, Trajectory
from camsmooth.wording import count, plural

__all__ = ["read_colmap", "import_report", "read_points", "from_reconstruction", "time_from_image_name"]


_EXTENSION = re.compile(r"\.[A-Za-z][A-Za-z0-9]*$")


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def time_from_image_name(name: str) -> float | None:
    """The last number in the file name without its folder and extension, in seconds.

    ``"rgb/5.106.png"`` -> 5.106; ``"frame_000120.jpg"`` -> 120.0; ``None`` without a number.
    """
    stem = _EXTENSION.sub("", PurePosixPath(name.replace("\\", "/")).name)
    found = _NUMBER.findall(stem)
    if not found:
        return None
    return float(found[-1])


def read_points(path: str | os.PathLike[str]) -> PointCloud:
    """The 3D points (world xyz, rgb, point ids) of the COLMAP model at ``path``."""
    folder, ext = locate_model(path)
    return read_points3d(folder, ext)


def read_colmap(
    path: str | os.PathLike[str],
    *,
    order: str = "name",
    time_from_name: bool = False,
    fps: float = 30.0,
    camera: int | None = None,
    points: bool = True,
    tour_angle_weight: float = 1.0,
) -> Trajectory:
    """Read a COLMAP model (binary or text, with or without rigs.bin/frames.bin).

    * Registered images only; unregistered ones are skipped and counted (the
      ``import_report``'s ``skipped_unregistered_names``).
    * Rigs: by default the images of each rig's reference (first) sensor; ``camera`` picks
      the images of one camera id instead. Images of other sensors are counted in the
      ``import_report``'s ``skipped_other_sensors``.
    * ``order="name"``: natural sort of the image names (``img2`` before ``img10``); times
      are ``index / fps`` seconds. ``time_from_name=True``: times are the last number in each
      name (seconds), images ordered by them. ``order="tour"``: a short tour over the views
      (:func:`camsmooth.geometry.ordering.tour`, ``tour_angle_weight`` is its ``angle_weight``),
      beginning near the first image by name; times ``index / fps``.
    * Poses world_from_cam (see the module notes), names, one :class:`Camera` per pose,
      the images' ids (``image_ids``), ``metadata`` (JSON values: ``format``, ``source``,
      ``layout``, ``camera_ids``); with ``points=True`` the model's 3D points are the
      trajectory's ``points`` (a :class:`~camsmooth.trajectory.PointCloud`).
    * What was imported and skipped, typed: the trajectory's ``import_report`` (an
      :class:`ImportReport`, also :func:`import_report` of the result; with ``points=True``
      it counts the 3D points). It travels with the trajectory and into camsmooth JSON files.
    """
    folder, ext = locate_model(path)
    _check_read_options(order, time_from_name, fps)  # before the model is loaded
    rec, hint = load_reconstruction(folder, ext)
    traj = from_reconstruction(
        rec, order=order, time_from_name=time_from_name, fps=fps, camera=camera,
        tour_angle_weight=tour_angle_weight, cameras_file=folder / f"cameras{ext}",
        images_file=folder / f"images{ext}",
    )
    cloud = read_points3d(folder, ext, hint) if points else None
    report = dataclasses.replace(
        import_report(traj), source=str(folder), layout="binary" if ext == ".bin" else "text",
        num_points3D=None if cloud is None else len(cloud),
    )
    meta = {**traj.metadata, "source": report.source, "layout": report.layout}
    return traj.replace(metadata=meta, points=cloud, import_report=report)


def import_report(traj: Trajectory) -> ImportReport | None:
    """What the COLMAP read of ``traj`` imported and skipped (:func:`read_colmap`,
    :func:`from_reconstruction`): its ``import_report``; ``None`` for a trajectory that did
    not come from one. The counts are those of the model as read, whatever was selected since."""
    return traj.import_report


def _check_read_options(order: str, time_from_name: bool, fps: float) -> None:
    if order not in ("name", "tour"):
        raise CamsmoothError(f"order must be 'name' or 'tour', got {order!r}")
    if time_from_name and order == "tour":
        raise CamsmoothError("time from names and a tour order exclude each other")
    if not (np.isfinite(fps) and fps > 0):
        raise CamsmoothError(f"fps must be positive, got {fps}")


def _check_composed_poses(q_cw: np.ndarray, t_cw: np.ndarray, image_ids: list[int],
                          names: list[str], images_file: object) -> None:
    """Refuse the first pose (cam_from_world, as pycolmap composed it) that is no usable pose:
    a NaN, infinite or zero quaternion, or a camera centre ``c = -R^T t`` that is not finite
    or lies farther than :data:`MAX_CENTRE_DISTANCE` from the origin. A rotation keeps
    lengths, so ``|c| = |t|``: measured on ``t`` (scaled first: no overflow, no warning)."""
    with np.errstate(all="ignore"):
        qn = np.linalg.norm(q_cw, axis=1)
        bad_q = ~np.isfinite(q_cw).all(axis=1) | ~(qn > 0) | ~np.isfinite(qn)
        big = np.abs(t_cw).max(axis=1)
        dist = big * np.linalg.norm(t_cw / np.where(big > 0, big, 1.0)[:, None], axis=1)
        bad_c = ~np.isfinite(t_cw).all(axis=1) | ~(dist <= MAX_CENTRE_DISTANCE)
    bad = bad_q | bad_c
    if not bad.any():
        return
    i = int(np.argmax(bad))
    where = f"image {image_ids[i]} {names[i]!r}"
    if bad_q[i]:
        what = (f"its rotation quaternion (qw, qx, qy, qz) = {tuple(q_cw[i].tolist())} is not "
                "finite or zero")
    elif not np.isfinite(t_cw[i]).all():
        what = f"its camera centre is not finite (translation {tuple(t_cw[i].tolist())})"
    else:
        what = (f"its camera centre lies {dist[i]:.3g} from the origin, beyond "
                f"{MAX_CENTRE_DISTANCE:.0e}: a corrupt value, not a camera pose")
    raise InputError(f"{where}: {what}", images_file)


def from_reconstruction(
    rec: Any,
    *,
    order: str = "name",
    time_from_name: bool = False,
    fps: float = 30.0,
    camera: int | None = None,
    tour_angle_weight: float = 1.0,
    cameras_file: object = "cameras",
    images_file: object = "images",
) -> Trajectory:
    """The trajectory of a ``pycolmap.Reconstruction`` in memory (see :func:`read_colmap`;
    no points; :func:`import_report` gives its counts). ``cameras_file``/``images_file``
    only name the source in error messages."""
    _check_read_options(order, time_from_name, fps)
    rig_refs = {int(r.ref_sensor_id.id) for r in rec.rigs.values() if r.num_sensors() > 0}
    if camera is not None:
        if not rec.exists_camera(int(camera)):
            have = ", ".join(str(c) for c in sorted(rec.cameras.keys()))
            raise InputError(f"no camera with id {camera} (cameras: {have})", cameras_file)
        wanted = {int(camera)}
    else:
        wanted = rig_refs if rig_refs else set(int(c) for c in rec.cameras.keys())

    total = rec.num_images()
    names: list[str] = []
    image_ids: list[int] = []
    camera_ids: list[int] = []
    quats: list[Any] = []
    trans: list[Any] = []
    unregistered: list[str] = []
    other_sensor = 0
    for image_id, im in rec.images.items():
        if im.camera_id not in wanted:
            other_sensor += 1
            continue
        if not im.has_pose:
            unregistered.append(im.name)
            continue
        pose = im.cam_from_world()
        names.append(im.name)
        image_ids.append(int(image_id))
        camera_ids.append(int(im.camera_id))
        quats.append(pose.rotation.quat)
        trans.append(pose.translation)
    if not names:
        why = f"{count(total, 'image')}, none registered" if total else "no images"
        if other_sensor and total:
            why = (f"{count(total, 'image')}, none registered for {plural('camera', len(wanted))} "
                   f"{', '.join(map(str, sorted(wanted)))}")
        raise InputError(f"no registered images to import ({why})", images_file)
    if len(set(names)) != len(names):
        seen: set[str] = set()
        dup = next(s for s in names if s in seen or seen.add(s))
        raise InputError(f"image name {dup!r} appears twice", images_file)

    q_cw = quat_from_xyzw(np.asarray(quats, dtype=np.float64))
    t_cw = np.asarray(trans, dtype=np.float64)
    _check_composed_poses(q_cw, t_cw, image_ids, names, images_file)
    cam_cache = {}
    for cid in set(camera_ids):
        try:
            cam_cache[cid] = camera_from_colmap(rec.cameras[cid])
        except (CamsmoothError, IndexError) as exc:
            raise InputError(f"camera {cid}: {exc}", cameras_file) from None

    n = len(names)
    if time_from_name:
        times = np.empty(n)
        for i, nm in enumerate(names):
            t = time_from_image_name(nm)
            if t is None:
                raise InputError(f"image {nm!r} has no number in its name to use as time",
                                 images_file)
            times[i] = t
        idx = np.argsort(times, kind="stable")
        ts = times[idx]
        same = np.flatnonzero(np.diff(ts) <= 0)
        if len(same):
            a, b = names[idx[same[0]]], names[idx[same[0] + 1]]
            raise InputError(f"images {a!r} and {b!r} have the same time {float(ts[same[0]])!r} "
                             "from their names", images_file)
        how = "time_from_name"
    else:
        idx = np.array(sorted(range(n), key=lambda i: natural_key(names[i])), dtype=np.int64)
        how = "name"
        if order == "tour" and n > 2:
            from camsmooth.geometry.ordering import tour

            q_wc = qt.conjugate(q_cw)
            c = -qt.rotate(q_wc, t_cw)
            sub = tour(c[idx], q_wc[idx], angle_weight=tour_angle_weight, start=0)
            idx = idx[sub]
            how = "tour"
        ts = np.arange(n) / fps

    report = ImportReport(
        order=how,
        num_images=int(total),
        num_imported=int(n),
        skipped_unregistered_names=tuple(sorted(unregistered, key=natural_key)),
        skipped_other_sensors=int(other_sensor),
        num_cameras=len(cam_cache),
        fps=None if time_from_name else float(fps),
    )
    return Trajectory.from_cam_from_world(
        ts, q_cw[idx], t_cw[idx],
        names=[names[i] for i in idx],
        cameras=[cam_cache[camera_ids[i]] for i in idx],
        metadata={"format": "colmap", "camera_ids": [camera_ids[i] for i in idx]},
        image_ids=[image_ids[i] for i in idx],
        import_report=report,
    )
