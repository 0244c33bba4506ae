"""COLMAP models in and out, through pycolmap (binary ``.bin`` or text ``.txt`` layouts).

Conventions at this boundary (docs/conventions.md):

* COLMAP stores **cam_from_world** ``(R_cw, t)``; camsmooth stores world_from_cam, so
  ``q_wc = conj(q_cw)`` and the camera centre is ``c = -R_cw^T t``.
* pycolmap 4's ``Rotation3d.quat`` is ``(x, y, z, w)``; camsmooth is ``(w, x, y, z)``.
* Camera axes are the same in both (x right, y down, z forward); nothing is flipped.
* Intrinsics become :class:`camsmooth.Camera`: ``fx, fy, cx, cy`` from the model's focal and
  principal-point parameters (``fy = fx`` for the single-focal models), ``model`` is the
  COLMAP model name and ``distortion`` its extra parameters in COLMAP's order, which for
  ``OPENCV`` and ``FULL_OPENCV`` is OpenCV's ``(k1, k2, p1, p2[, k3, k4, k5, k6])``.
  ``SIMPLE_RADIAL`` ``(k)`` and ``RADIAL`` ``(k1, k2)`` are padded with zeros to OpenCV's
  four ``(k1, k2, p1, p2)`` so that ``cv2.projectPoints`` can use them directly; writing
  takes back only the parameters the model has.
* pycolmap 4 needs a rig and a frame for every image: writing uses one trivial rig per
  camera and one trivial frame per image (``frame_id = image_id``).
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Sequence
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.rotations import quat_from_xyzw, xyzw_from_quat
from camsmooth.io.atomic import atomic_dir
from camsmooth.io.colmap_files import MAX_CENTRE_DISTANCE, load_reconstruction, locate_model, read_points3d
from camsmooth.io.reports import ImportReport
from camsmooth.names import natural_key
from camsmooth.trajectory import Camera, PointCloud, Trajectory

__all__ = [
    "read_colmap",
    "import_report",
    "ImportReport",
    "read_points",
    "from_reconstruction",
    "time_from_image_name",
    "build_reconstruction",
    "write_colmap",
    "colmap_camera",
    "camera_from_colmap",
]

# Models whose extra parameters are padded to OpenCV's (k1, k2, p1, p2) on import.
_PADDED = {"SIMPLE_RADIAL": 1, "RADIAL": 2}
# Single-focal models and the two-focal model to use when fx != fy.
_TWO_FOCAL = {"SIMPLE_PINHOLE": "PINHOLE", "SIMPLE_RADIAL": "OPENCV", "RADIAL": "OPENCV"}


def _pycolmap():
    import pycolmap

    return pycolmap


def camera_from_colmap(cam: object) -> Camera:
    """A :class:`Camera` from a ``pycolmap.Camera`` (see the module notes for the mapping)."""
    params = np.asarray(cam.params, dtype=np.float64)
    fi = list(cam.focal_length_idxs())
    pi = list(cam.principal_point_idxs())
    ei = list(cam.extra_params_idxs())
    fx = float(params[fi[0]])
    fy = float(params[fi[1]]) if len(fi) > 1 else fx
    model = cam.model.name
    extra = [float(v) for v in params[ei]]
    if model in _PADDED:
        extra = extra + [0.0] * (4 - len(extra))
    return Camera(int(cam.width), int(cam.height), fx, fy, float(params[pi[0]]),
                  float(params[pi[1]]), model=model, distortion=tuple(extra))


def colmap_camera(camera: Camera, camera_id: int) -> object:
    """A ``pycolmap.Camera`` for ``camera``; the inverse of :func:`camera_from_colmap`.

    A single-focal model with ``fx != fy`` is written as its two-focal relative
    (``SIMPLE_PINHOLE`` -> ``PINHOLE``, ``(SIMPLE_)RADIAL`` -> ``OPENCV``); a ``PINHOLE``
    camera that carries non-zero distortion is written as ``OPENCV`` (4 coefficients) or
    ``FULL_OPENCV`` (up to 8). Coefficients the model cannot hold must be zero.
    """
    pycolmap = _pycolmap()
    model = camera.model or "PINHOLE"
    dist = [float(v) for v in camera.distortion]
    if model not in pycolmap.CameraModelId.__members__ or model == "INVALID":
        raise CamsmoothError(f"camera model {model!r} is not a COLMAP camera model")
    if model == "PINHOLE" and any(dist):
        model = "OPENCV" if len(dist) <= 4 else "FULL_OPENCV"
    if model in _TWO_FOCAL and camera.fx != camera.fy:
        model = _TWO_FOCAL[model]
    cam = pycolmap.Camera.create_from_model_name(camera_id, model, camera.fx, camera.width,
                                                 camera.height)
    params = np.array(cam.params, dtype=np.float64)
    fi = list(cam.focal_length_idxs())
    pi = list(cam.principal_point_idxs())
    ei = list(cam.extra_params_idxs())
    params[fi[0]] = camera.fx
    if len(fi) > 1:
        params[fi[1]] = camera.fy
    params[pi[0]], params[pi[1]] = camera.cx, camera.cy
    n = len(ei)
    if any(dist[n:]):
        raise CamsmoothError(
            f"camera model {model} holds {n} distortion coefficients; "
            f"{len(dist)} non-zero ones given ({dist})"
        )
    params[ei] = (dist + [0.0] * n)[:n]
    cam.params = params
    return cam


def _observations_arrays(
    observations: Sequence[tuple[ArrayLike, ArrayLike]] | None, n_poses: int, n_points: int
) -> list[tuple[np.ndarray, np.ndarray]] | None:
    if observations is None:
        return None
    if len(observations) != n_poses:
        raise CamsmoothError(f"observations: {len(observations)} given for {n_poses} poses")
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
    import pycolmap

    from camsmooth.io.colmap_files import check_binary_model, read_points3d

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


# -- reading ---------------------------------------------------------------------------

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

    * Registered images only; unregistered ones are skipped and counted
      (``metadata["skipped_unregistered"]``, names in ``..._names``).
    * Rigs: by default the images of each rig's reference (first) sensor; ``camera`` picks
      the images of one camera id instead. Images of other sensors are counted in
      ``metadata["skipped_other_sensors"]``.
    * ``order="name"``: natural sort of the image names (``img2`` before ``img10``); times
      are ``index / fps`` seconds. ``time_from_name=True``: times are the last number in each
      name (seconds), images ordered by them. ``order="tour"``: a short tour over the views
      (:func:`camsmooth.geometry.ordering.tour`, ``tour_angle_weight`` is its ``angle_weight``),
      beginning near the first image by name; times ``index / fps``.
    * Poses world_from_cam (see the module notes), names, one :class:`Camera` per pose,
      ``metadata`` (JSON values): source, layout, counts, ``image_ids``, ``camera_ids``
      and, with ``points=True``, ``num_points3D``; with ``points=True`` the model's 3D
      points are the trajectory's ``points`` (a :class:`~camsmooth.trajectory.PointCloud`).
    * What was imported and skipped, typed: :func:`import_report` of the result. The
      metadata stays the record (JSON, it travels with the trajectory and into camsmooth
      JSON files, and readers of its keys keep working); the report is written into it and
      read back from it, so the two cannot disagree.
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
    return traj.replace(metadata={**traj.metadata, **report.to_dict()}, points=cloud)


def import_report(traj: Trajectory) -> ImportReport | None:
    """What the COLMAP read of ``traj`` imported and skipped (:func:`read_colmap`,
    :func:`from_reconstruction`), from its metadata; ``None`` for a trajectory that did not
    come from one. The counts are those of the model as read, whatever was selected since."""
    return ImportReport.from_metadata(traj.metadata)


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
        why = f"{total} images, none registered" if total else "no images"
        if other_sensor and total:
            why = f"{total} images, none registered for camera(s) {sorted(wanted)}"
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
    meta = _metadata(report, [image_ids[i] for i in idx], [camera_ids[i] for i in idx])
    return Trajectory.from_cam_from_world(
        ts, q_cw[idx], t_cw[idx],
        names=[names[i] for i in idx],
        cameras=[cam_cache[camera_ids[i]] for i in idx],
        metadata=meta,
    )


def _metadata(report: ImportReport, image_ids: list[int], camera_ids: list[int]) -> dict[str, Any]:
    """The report's keys with the per-pose ids after the counts (the order the metadata has
    always had, so camsmooth JSON files come out the same)."""
    items = list(report.to_dict().items())
    cut = next(i for i, (k, _) in enumerate(items) if k == "skipped_other_sensors") + 1
    return {**dict(items[:cut]), "image_ids": image_ids, "camera_ids": camera_ids, **dict(items[cut:])}
