"""``record()``: a camera path as a rerun recording (``.rrd``) to scrub through in rerun's viewer.

Everything is on one timeline, ``time``: seconds after the path's first pose (the reference
and the raw input are put on the path's clock through their ``time_origin``). Poses are
world_from_cam (rerun's ``Transform3D`` parent-from-child); cameras use OpenCV axes, told to
rerun as ``ViewCoordinates.RDF`` (x right, y down, z forward). Entities::

    world                        the world's view coordinates: the world axis nearest its up
    world/points                 the scene points (static)
    world/path                   the path as a line strip, and world/path/frustums: a frustum
                                 every k-th pose (static)
    world/path/camera            the camera moving along the path (Transform3D over time)
    world/path/camera/image      its Pinhole (intrinsics); the input images, where found
    world/reference, world/raw   line strips (static) and .../current: a marker over time;
                                 world/raw/camera(/image) when the raw input names the images
    world/keys                   the key poses' frustums (static)
    errors/rotation_deg          the path's rotation error against the reference, degrees
    errors/position_m            its position error, metres (no alignment; the reference is
                                 interpolated at the path's times, as
                                 :func:`camsmooth.evaluation.associate` does)

rerun-sdk is the optional ``rerun`` extra and is imported only here, when a recording is made.
"""

from __future__ import annotations

import contextlib
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.io.atomic import write_bytes
from camsmooth.lazy import optional_import
from camsmooth.names import outside_dataset
from camsmooth.preview.geometry import frustum_segments
from camsmooth.preview.renderer import Points
from camsmooth.preview.scene import COLORS
from camsmooth.preview.sources import as_points, load_points
from camsmooth.preview.views import guess_up, scene_bounds
from camsmooth.trajectory import Camera, PointCloud, Trajectory
from camsmooth.wording import count

__all__ = ["RecordResult", "record", "find_images", "TIMELINE"]

TIMELINE = "time"
RRD_MAGIC = b"RRF"  # how every .rrd file starts
ENCODE_TIMEOUT_S = 300.0  # rerun's in-memory encoder finishing; no disk is involved
ENCODED_IMAGES = (".png", ".jpg", ".jpeg")  # logged as their file bytes; others are decoded
FRUSTUM_CAMERA = Camera.from_fov(640, 480, 50.0)  # the frustum shape of a path without intrinsics


@dataclass(frozen=True)
class RecordResult:
    """What was written: the recording ``path``, the path's ``poses`` over ``duration`` seconds,
    the scene ``points`` and input ``images`` logged, the ``entities`` logged, and the
    ``seconds`` it took."""

    path: Path
    poses: int
    duration: float
    points: int
    images: int
    entities: tuple[str, ...]
    seconds: float

    def summary(self) -> str:
        return (f"wrote {self.path} (rerun recording: {count(self.poses, 'pose')} over "
                f"{self.duration:.2f} s, "
                f"{count(self.points, 'point')}, {count(self.images, 'image')}, "
                f"{self.seconds:.1f} s)")


def _rgb8(color: tuple[float, float, float]) -> list[int]:
    return [round(255 * c) for c in color]


def _xyzw(q_wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """camsmooth's scalar-first quaternions in rerun's order (x, y, z, w)."""
    return np.asarray(q_wxyz)[:, [1, 2, 3, 0]]


def _on_path_clock(traj: Trajectory, path: Trajectory) -> NDArray[np.float64]:
    """``traj``'s times in seconds after the path's first pose (both origins taken exactly)."""
    return traj.times + (traj.time_origin.minus(path.time_origin) - float(path.times[0]))


def _image_roots(traj: Trajectory, extra: Path | None) -> list[Path]:
    """Folders an image name of ``traj`` may be relative to: ``extra``, then the folder of its
    source and the two above it (a COLMAP ``project/sparse/0`` beside ``project/images``),
    each also with ``images/`` under it."""
    bases: list[Path] = [extra] if extra is not None else []
    src = traj.metadata.get("source")
    if isinstance(src, str) and src:
        p = Path(src)
        base = p if p.is_dir() else p.parent
        bases += [base, base.parent, base.parent.parent]
    roots: list[Path] = []
    for b in bases:
        for r in (b, b / "images"):
            if r.is_dir() and r.resolve() not in {x.resolve() for x in roots}:
                roots.append(r)
    return roots


def check_image_names(traj: Trajectory) -> None:
    """Refuse (:class:`CamsmoothError`, one line) the first of ``traj``'s image names that
    reaches outside the dataset folder (:func:`camsmooth.names.outside_dataset`)."""
    for name in traj.names or ():
        why = outside_dataset(name)
        if why is not None and why != "empty":  # an empty name finds no file anyway
            src = traj.metadata.get("source") or "the trajectory"
            raise CamsmoothError(f"{src}: image name {name!r} points outside the dataset folder "
                                 f"({why}); no image is read from there unless `allow_outside`")


def find_images(traj: Trajectory, folder: str | os.PathLike[str] | None = None, *,
                allow_outside: bool = False) -> list[Path | None]:
    """The image file of each pose of ``traj`` (by its ``names``), or None where none is found.

    A name is looked up under ``folder`` and the folders beside ``traj``'s source (see
    :func:`_image_roots`). The names come from the file read (transforms.json ``file_path``,
    a COLMAP image name), so one that reaches outside those folders (absolute, or with
    ``..``: :func:`camsmooth.names.outside_dataset`) is refused with a
    :class:`CamsmoothError` before any image is read; ``allow_outside=True`` reads such names
    too, and any name as given (absolute, or relative to the working folder) last."""
    if traj.names is None:
        return [None] * len(traj)
    if not allow_outside:
        check_image_names(traj)
    roots = _image_roots(traj, Path(folder) if folder is not None else None)
    found: list[Path | None] = []
    for name in traj.names:
        hit = None
        p = Path(name)
        inside = [r / p for r in roots] if not p.is_absolute() else []
        for cand in ([*inside, p] if allow_outside else inside):
            if cand.is_file():
                hit = cand
                break
        found.append(hit)
    return found


def _as_points(points: Points | PointCloud | str | os.PathLike[str] | None) -> Points | None:
    if points is None or isinstance(points, Points):
        return points
    if isinstance(points, (str, os.PathLike)):
        return load_points(points)
    if isinstance(points, PointCloud):
        return as_points(points.xyz, points.rgb)
    raise CamsmoothError(f"points must be Points, a PointCloud or a file path, got {type(points).__name__}")


def _view_coordinates(rr: Any, up: NDArray[np.float64]) -> Any:
    """rerun's world coordinates for the world axis nearest ``up`` (within 30 degrees of it;
    a guessed up leans with the cameras' tilt), else None."""
    up = up / np.linalg.norm(up)
    k = int(np.argmax(np.abs(up)))
    if abs(up[k]) < np.cos(np.radians(30.0)):
        return None
    names = {(0, 1): "RIGHT_HAND_X_UP", (0, -1): "RIGHT_HAND_X_DOWN", (1, 1): "RIGHT_HAND_Y_UP",
             (1, -1): "RIGHT_HAND_Y_DOWN", (2, 1): "RIGHT_HAND_Z_UP", (2, -1): "RIGHT_HAND_Z_DOWN"}
    return getattr(rr.ViewCoordinates, names[(k, 1 if up[k] > 0 else -1)])


class _Log:
    """One recording stream and the entities written to it."""

    def __init__(self, rr: Any, rec: Any) -> None:
        self.rr, self.rec, self.entities = rr, rec, []
        self.images = 0  # input images logged

    def static(self, entity: str, *archetypes: Any) -> None:
        for a in archetypes:
            self.rec.log(entity, a, static=True)
        self.entities.append(entity)

    def columns(self, entity: str, times: NDArray[np.float64], columns: Any) -> None:
        rr = self.rr
        self.rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(times))],
                              columns=columns)
        self.entities.append(entity)

    def camera(self, entity: str, traj: Trajectory, times: NDArray[np.float64], camera: Camera,
               size: float, images: list[Path | None]) -> int:
        """A camera moving over ``times`` with its Pinhole, and ``images`` at their times;
        returns how many images were logged."""
        rr = self.rr
        self.columns(entity, times, rr.Transform3D.columns(
            translation=traj.positions, quaternion=_xyzw(traj.quaternions)))
        cams = traj.cameras
        if cams is not None and len(set(cams)) > 1:  # intrinsics that change along the path
            self.columns(f"{entity}/image", times, rr.Pinhole.columns(
                image_from_camera=np.stack([c.K for c in cams]),
                resolution=[[c.width, c.height] for c in cams]))
            self.static(f"{entity}/image", rr.Pinhole.from_fields(
                camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=size))
        else:
            self.static(f"{entity}/image", rr.Pinhole(
                image_from_camera=camera.K, resolution=[camera.width, camera.height],
                camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=size))
        count = 0
        for t, img in zip(times, images):
            if img is None:
                continue
            self.rec.set_time(TIMELINE, duration=float(t))
            self.rec.log(f"{entity}/image", _image(rr, img))
            count += 1
        return count


def _image(rr: Any, path: Path) -> Any:
    if path.suffix.lower() in ENCODED_IMAGES:
        return rr.EncodedImage(path=path)
    iio = optional_import("imageio.v3", "reading the input images", "preview")
    try:
        return rr.Image(np.asarray(iio.imread(path)))
    except Exception as exc:  # noqa: BLE001 - any unreadable image: one line, named
        raise CamsmoothError(f"{path}: cannot read the image ({exc})") from None


def _frustum_strips(traj: Trajectory, size: float, camera: Camera) -> NDArray[np.float64]:
    """The edges of each pose's frustum as 2-point strips, ``(8 N, 2, 3)``."""
    s, e = frustum_segments(traj.matrices(), size, aspect=camera.width / camera.height,
                            vertical_fov_deg=min(camera.vertical_fov_deg, 170.0))
    return np.stack([s, e], axis=1)


def record(
    path: Trajectory,
    output: str | os.PathLike[str],
    *,
    reference: Trajectory | None = None,
    raw: Trajectory | None = None,
    keys: Trajectory | None = None,
    points: Points | PointCloud | str | os.PathLike[str] | None = None,
    images: bool | str | os.PathLike[str] = True,
    allow_outside: bool = False,
    up: ArrayLike | None = None,
    frustum_every: int | None = None,
    point_size: float = 2.0,
) -> RecordResult:
    """Write a path as a rerun recording, to scrub through in the rerun viewer.

    Write ``path`` (with optional reference, raw input, keys and scene points) as a rerun
    recording ``output`` (``.rrd``; see the module docstring for its entities).

    ``points``: as :func:`camsmooth.preview.preview` takes them. ``images``: True looks for
    the input images by the poses' names beside the path's (or the raw input's) source; a
    folder looks there first; False logs none. ``allow_outside``: read images whose names
    point outside the dataset folder (absolute, ``..``; see :func:`find_images`). ``up``: the
    world up direction (default: guessed from the cameras), used for the viewer's world axes.
    ``frustum_every``: a static frustum every k-th pose (default: about 24 in all; 0: none).
    ``point_size``: in the viewer's UI points. The recording is encoded in memory (about the
    size of the file: the images' own bytes, the points, a few hundred bytes per pose), then written beside
    ``output``, checked and renamed (:func:`camsmooth.io.atomic.write_bytes`).
    Raises :class:`CamsmoothError` on bad input, before writing anything, and when rerun-sdk
    is missing.

    Parameters
    ----------
    path : Trajectory
        The poses to log (at least 2), on the recording's ``time`` timeline (seconds).
    output : str or os.PathLike
        The recording, ending in ``.rrd``.
    reference, raw, keys : Trajectory, optional
        Ground truth, the raw input and the keys, logged beside ``path``.
    points : Points, PointCloud, str or os.PathLike, optional
        Scene points, as :func:`camsmooth.preview.preview` takes them.
    images : bool, str or os.PathLike, default True
        Where to find the input images, as above.
    up : array_like of float, shape (3,), optional
        The world's up direction.
    frustum_every : int, optional
        A static frustum every k-th pose (0: none).
    point_size : float, default 2.0
        The scene points' size in the viewer's UI points.

    Returns
    -------
    RecordResult
        The recording's ``path``, the ``poses`` and ``duration`` (seconds) logged, the
        ``points`` and ``images`` counts, the ``entities`` and the ``seconds`` it took;
        :meth:`RecordResult.summary` says it in one line.

    Raises
    ------
    CamsmoothError
        An output not ending in ``.rrd``; a path of fewer than 2 poses; rerun-sdk missing.

    Examples
    --------
    A fitted path beside its raw keys, without images; open the file with ``rerun path.rrd``:

    >>> import os, tempfile
    >>> import numpy as np
    >>> import camsmooth
    >>> from camsmooth.preview import record
    >>> t = np.arange(5) * 0.5
    >>> q = np.stack([np.cos(0.1 * t), 0 * t, 0 * t, np.sin(0.1 * t)], axis=1)
    >>> raw = camsmooth.Trajectory(t, q, np.stack([t, 0 * t, 0 * t + 1.5], axis=1))
    >>> smooth = camsmooth.fit(raw).sample(n=20)
    >>> output = os.path.join(tempfile.mkdtemp(), "path.rrd")
    >>> result = record(smooth, output, raw=raw, images=False)
    >>> result.poses, round(result.duration, 6), result.images
    (20, 2.0, 0)
    >>> open(output, "rb").read(3)  # every .rrd file starts so
    b'RRF'
    >>> record(smooth, output[:-4] + ".mp4", images=False)
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: ...path.mp4: a rerun recording's name ends in .rrd
    """
    started = time.perf_counter()
    out = Path(output)
    if out.suffix.lower() != ".rrd":
        raise CamsmoothError(f"{out}: a rerun recording's name ends in .rrd")
    if len(path) < 2:
        raise CamsmoothError("the path to record needs at least two poses")
    if frustum_every is not None and frustum_every < 0:
        raise CamsmoothError(f"`frustum_every` must be 0 or more, got {frustum_every}")
    rr = optional_import("rerun", "a .rrd recording")
    pts = _as_points(points)
    t_path = _on_path_clock(path, path)
    others = [t for t in (reference, raw, keys) if t is not None and len(t)]
    _, radius = scene_bounds(path.positions, *(t.positions for t in others))
    size = 0.05 * max(2.0 * radius, 1e-3)
    camera = next((t.camera for t in (path, raw, reference, keys) if t is not None and t.camera),
                  FRUSTUM_CAMERA)
    up_dir = guess_up(path.matrices()) if up is None else np.asarray(up, dtype=np.float64)
    image_folder = None if isinstance(images, bool) else Path(images)
    if image_folder is not None and not image_folder.is_dir():
        raise CamsmoothError(f"{image_folder}: `images` is not a folder")
    named = path if path.names is not None else raw  # the trajectory whose images are logged
    if images is not False and not allow_outside and named is not None:
        check_image_names(named)  # before any work
    errors = None
    if reference is not None and len(reference):
        errors = _errors(path, reference)
    rec = rr.RecordingStream("camsmooth")  # a fresh recording id: two files never merge
    log = _Log(rr, rec)
    data = _encoded(rec, lambda: _log_all(log, path, t_path, reference, raw, keys, pts, camera, size,
                                          up_dir, frustum_every, point_size, images, image_folder, errors,
                                          allow_outside))
    n_images = log.images
    if not data.startswith(RRD_MAGIC):
        raise CamsmoothError(f"{out}: rerun encoded no recording; nothing was written")
    write_bytes(out, data, suffix=".rrd")
    return RecordResult(out, len(path), path.duration, 0 if pts is None else len(pts.xyz), n_images,
                        tuple(dict.fromkeys(log.entities)), time.perf_counter() - started)


def _encoded(rec: Any, log_everything: Any) -> bytes:
    """The recording's bytes: ``log_everything()`` run on ``rec`` with rerun's in-memory sink.

    rerun's own file sink reports a failed write (a full disk, a file-size limit) in its log,
    not by raising, leaves a cut file behind and can block its flush for minutes, deaf to
    SIGTERM; so rerun only encodes here, and :func:`camsmooth.io.atomic.write_bytes` writes,
    checks and renames like every other output. One read at the end: each read is a complete
    stream of its own (header and footer), and rerun's reader does not take them end to end."""
    stream = rec.binary_stream()
    try:
        log_everything()
        try:
            data = stream.read(flush=True, flush_timeout_sec=ENCODE_TIMEOUT_S)
        except RuntimeError as exc:  # rerun's flush timeout
            raise CamsmoothError(f"rerun did not finish encoding the recording ({exc})") from None
    finally:
        with contextlib.suppress(Exception):  # what is left unread: dropped without rerun's warning
            stream.read(flush=False)
        rec.disconnect()
    return data or b""


def _errors(path: Trajectory, reference: Trajectory) -> tuple[NDArray, NDArray, NDArray] | None:
    """``(times on the path's clock, rotation error rad, position error m)`` of the path against
    the reference interpolated at its times; None (with a warning) where they do not overlap."""
    from camsmooth.evaluation import ape, associate

    try:
        m = associate(path, reference, method="interpolate")
    except CamsmoothError as exc:
        warnings.warn(f"no error series in the recording: {exc}", stacklevel=3)
        return None
    trans, rot = ape(m.est_quaternions, m.est_positions, m.ref_quaternions, m.ref_positions)
    return m.times - float(path.times[0]), rot, trans


def _log_all(log: _Log, path: Trajectory, t_path: NDArray, reference: Trajectory | None,
             raw: Trajectory | None, keys: Trajectory | None, pts: Points | None, camera: Camera,
             size: float, up: NDArray, frustum_every: int | None, point_size: float,
             images: bool | str | os.PathLike[str], image_folder: Path | None,
             errors: tuple[NDArray, NDArray, NDArray] | None, allow_outside: bool = False) -> None:
    rr = log.rr
    view = _view_coordinates(rr, up)
    if view is not None:
        log.static("world", view)
    if pts is not None:
        log.static("world/points", rr.Points3D(
            pts.xyz, colors=np.round(255 * pts.rgb).astype(np.uint8),
            radii=rr.Radius.ui_points(0.5 * point_size)))
    est = _rgb8(COLORS["estimate"])
    log.static("world/path", rr.LineStrips3D([path.positions], colors=[est],
                                             radii=rr.Radius.ui_points(2.0)))
    k = frustum_every if frustum_every is not None else max(1, len(path) // 24)
    if k > 0:
        log.static("world/path/frustums", rr.LineStrips3D(
            _frustum_strips(path.select(slice(None, None, k)), 0.7 * size, camera), colors=[est],
            radii=rr.Radius.ui_points(1.0)))
    # the images go with the trajectory that names them: the path, else the raw input
    named = path if path.names is not None else raw if raw is not None and raw.names is not None else None
    found = (find_images(named, image_folder, allow_outside=allow_outside)
             if named is not None and images is not False else None)
    path_images = found if named is path and found is not None else [None] * len(path)
    log.images += log.camera("world/path/camera", path, t_path, path.camera or camera, size, path_images)
    for name, traj in (("reference", reference), ("raw", raw)):
        if traj is None or not len(traj):
            continue
        col = _rgb8(COLORS[name])
        t = _on_path_clock(traj, path)
        log.static(f"world/{name}", rr.LineStrips3D([traj.positions], colors=[col],
                                                     radii=rr.Radius.ui_points(1.5)))
        log.columns(f"world/{name}/current", t, rr.Points3D.columns(positions=traj.positions))
        log.static(f"world/{name}/current", rr.Points3D.from_fields(
            colors=[col], radii=rr.Radius.ui_points(5.0)))
        if traj is named and found is not None and any(f is not None for f in found):
            log.images += log.camera(f"world/{name}/camera", traj, t, traj.camera or camera, size, found)
    if keys is not None and len(keys):
        log.static("world/keys", rr.LineStrips3D(_frustum_strips(keys, size, camera),
                                                 colors=[_rgb8(COLORS["keys"])],
                                                 radii=rr.Radius.ui_points(1.5)))
    if errors is not None:
        t, rot, trans = errors
        for entity, values, label in (("errors/rotation_deg", np.degrees(rot), "rotation error (deg)"),
                                      ("errors/position_m", trans, "position error (m)")):
            log.static(entity, rr.SeriesLines(names=label))
            log.columns(entity, t, rr.Scalars.columns(scalars=values))
