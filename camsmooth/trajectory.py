"""Camera intrinsics and trajectories: the plain data every camsmooth stage passes on.

Conventions (binding; docs/conventions.md):

* poses are **world_from_cam**: ``quaternions`` (wxyz) rotate camera-frame vectors into the
  world, ``positions`` are the camera centres in world coordinates (metres, or the model's
  units);
* camera axes are OpenCV/COLMAP: x right, y down, z forward;
* ``times`` are seconds, float64, strictly increasing, counted from ``time_origin`` (the
  absolute time of ``t = 0``, kept exactly; see :mod:`camsmooth.timebase`). Readers of
  files with absolute stamps start the times at zero and keep the stamp of the first pose
  as the origin, so every stage computes on small times;
* ``points`` (a :class:`PointCloud`, optional) are scene points in the same world as the
  poses, such as a COLMAP model's; they belong to the scene, not to any pose.

What a reader knows beside the poses travels typed, never as ``metadata`` keys that code
reads back: ``image_ids`` (the source's id of each pose's image), ``repeated_rows`` (rows
dropped for a repeated stamp) and ``import_report`` (what a COLMAP import read and skipped).
``metadata`` is free-form source information (``source``, ``format``, ...) for people and
files.

One module of about 500 lines, on purpose: the data model (:class:`Camera`,
:class:`PointCloud`, :class:`Trajectory`, :class:`RepeatedRows`) is read together, each class
is small, and most of the length is the validation every constructor does.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.timebase import TimeOrigin
from camsmooth.wording import count

if TYPE_CHECKING:  # the io layer builds these reports on this module: no import at run time
    from camsmooth.io.reports import ImportReport

__all__ = ["Camera", "PointCloud", "RepeatedRows", "Trajectory"]


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics in pixels, with optional OpenCV-style distortion.

    ``model`` names the COLMAP camera model the parameters came from (``PINHOLE`` when
    there is no distortion); ``distortion`` holds OpenCV's ``(k1, k2, p1, p2[, k3 ...])``.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    model: str = "PINHOLE"
    distortion: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        vals = (self.width, self.height, self.fx, self.fy, self.cx, self.cy)
        try:
            finite = all(math.isfinite(v) for v in vals) and all(math.isfinite(v) for v in self.distortion)
        except TypeError:
            raise CamsmoothError(f"camera intrinsics must be numbers, got {vals} {self.distortion}") from None
        if not finite:
            raise CamsmoothError(f"camera intrinsics must be finite, got {vals}, "
                                 f"distortion {self.distortion}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or float(v) != int(v):
                raise CamsmoothError(f"camera {name} must be a whole number of pixels, got {v}")
            object.__setattr__(self, name, int(v))
        if self.width <= 0 or self.height <= 0 or self.fx <= 0 or self.fy <= 0:
            raise CamsmoothError(
                f"camera needs positive size and focal lengths, got {self.width}x{self.height}, "
                f"fx={self.fx}, fy={self.fy}"
            )

    @property
    def K(self) -> NDArray[np.float64]:
        """The 3x3 calibration matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def vertical_fov_deg(self) -> float:
        """Vertical field of view in degrees (from ``fy`` and ``height``)."""
        return math.degrees(2.0 * math.atan2(0.5 * self.height, self.fy))

    @property
    def horizontal_fov_deg(self) -> float:
        """Horizontal field of view in degrees (from ``fx`` and ``width``)."""
        return math.degrees(2.0 * math.atan2(0.5 * self.width, self.fx))

    @classmethod
    def from_fov(cls, width: int, height: int, vertical_fov_deg: float) -> Camera:
        """A centred pinhole camera with square pixels and the given vertical FOV."""
        if not 0.0 < vertical_fov_deg < 180.0:
            raise CamsmoothError(f"field of view must be in (0, 180) degrees, got {vertical_fov_deg}")
        f = 0.5 * height / math.tan(math.radians(vertical_fov_deg) / 2.0)
        return cls(int(width), int(height), f, f, width / 2.0, height / 2.0)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["distortion"] = list(self.distortion)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Camera:
        d = dict(d)
        d["distortion"] = tuple(d.get("distortion", ()))
        return cls(**d)


@dataclass(frozen=True, eq=False)
class RepeatedRows:
    """Rows of a file dropped because their stamp repeats an earlier row's exactly.

    ``twins[k]`` is the index, in the trajectory read, of the kept row with the same stamp
    (its time is ``times[k]``, so a trajectory that was since cut or re-timed is recognised);
    ``quaternions`` (wxyz, unit) and ``positions`` are the dropped rows' poses, in file order.
    """

    twins: NDArray[np.intp]
    times: NDArray[np.float64]
    quaternions: NDArray[np.float64]
    positions: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.twins)

    def fits(self, times: NDArray[np.float64]) -> bool:
        """Whether these rows still belong to a trajectory with these ``times``."""
        return bool(len(self.twins) and self.twins.max() < len(times)
                    and np.array_equal(times[self.twins], self.times))

    def to_dict(self) -> dict[str, object]:
        return {"twins": self.twins.tolist(), "count": len(self)}


@dataclass(frozen=True, eq=False)
class PointCloud:
    """``xyz`` ``(M, 3)`` float64 world points and ``rgb`` ``(M, 3)`` uint8 colours.

    Both arrays are read-only (open3d's ``Vector3dVector`` refuses read-only arrays: pass
    ``np.array(cloud.xyz)``). ``ids`` optionally keeps the source's point ids (COLMAP
    ``point3D_id``), ``(M,)`` int64. ``rgb=None`` means white. Readers and writers (PLY,
    COLMAP) live in :mod:`camsmooth.io`; this is only the data.
    """

    xyz: NDArray[np.float64]
    rgb: NDArray[np.uint8]
    ids: NDArray[np.int64] | None = None

    def __init__(self, xyz: ArrayLike, rgb: ArrayLike | None = None,
                 ids: ArrayLike | None = None) -> None:
        p = np.array(xyz, dtype=np.float64).reshape(-1, 3) if np.size(xyz) else np.zeros((0, 3))
        if rgb is None:
            c = np.full((len(p), 3), 255, dtype=np.uint8)
        else:
            c = np.asarray(rgb)
            if c.size == 0:
                c = np.zeros((0, 3), dtype=np.uint8)
            if c.ndim != 2 or c.shape[1] != 3 or len(c) != len(p):
                raise CamsmoothError(f"point colours must have shape ({len(p)}, 3), got {c.shape}")
            if c.dtype != np.uint8:
                c = np.clip(np.rint(c), 0, 255).astype(np.uint8)
            else:
                c = c.copy()
        if not np.isfinite(p).all():
            raise CamsmoothError("point cloud has NaN or infinite coordinates")
        i = None
        if ids is not None:
            i = np.array(ids, dtype=np.int64).reshape(-1)
            if len(i) != len(p):
                raise CamsmoothError(f"point ids: {len(i)} given for {count(len(p), 'point')}")
            i.setflags(write=False)
        p.setflags(write=False)
        c.setflags(write=False)
        object.__setattr__(self, "xyz", p)
        object.__setattr__(self, "rgb", c)
        object.__setattr__(self, "ids", i)

    def __len__(self) -> int:
        return len(self.xyz)

    def __repr__(self) -> str:  # short: a cloud can hold millions of points
        return f"PointCloud({len(self)} points)"

    def select(self, index: ArrayLike) -> PointCloud:
        """The points at ``index`` (indices or boolean mask)."""
        return PointCloud(self.xyz[index], self.rgb[index],
                          None if self.ids is None else self.ids[index])

    def transformed(self, matrix: ArrayLike) -> PointCloud:
        """The points mapped by a 4x4 (or 3x4) similarity/rigid transform ``x' = A x + b``."""
        m = np.asarray(matrix, dtype=np.float64)
        return PointCloud(self.xyz @ m[:3, :3].T + m[:3, 3], self.rgb, self.ids)

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(min (3,), max (3,))``; raises on an empty cloud."""
        if not len(self):
            raise CamsmoothError("empty point cloud has no bounds")
        return self.xyz.min(axis=0), self.xyz.max(axis=0)


def _as_array(name: str, value: ArrayLike, shape_tail: tuple[int, ...]) -> NDArray[np.float64]:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CamsmoothError(f"{name}: not numeric ({exc})") from None
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail:
        want = "(N" + "".join(f", {s}" for s in shape_tail) + ")"
        raise CamsmoothError(f"{name} must have shape {want}, got {a.shape}")
    return a


# The farthest a position coordinate may lie from the origin (metres, or the source's unit).
# Beyond it a float64 resolves less than 2e-4 of a unit, too coarse for camera motion, and the
# squares of the fits, alignments and SVDs overflow (1e200 squared is inf, and LAPACK's SVD of
# an inf matrix does not return): such a number is a corrupt value, not a reconstruction (ECEF
# coordinates in metres stay below 1e7). The COLMAP reader refuses its centres by the same bound.
MAX_COORDINATE = 1e12


def check_times(times: NDArray[np.float64]) -> None:
    """Raise :class:`CamsmoothError` unless ``times (N,)`` are finite and strictly increasing,
    with the constructor's messages. One comparison pass when they are (the usual case)."""
    n = len(times)
    if n and bool(np.all(times[1:] > times[:-1])) and math.isfinite(times[0]) and math.isfinite(times[-1]):
        return
    bad = ~np.isfinite(times)
    if bad.any():
        raise CamsmoothError(f"times: NaN or infinite value at frame {int(np.argmax(bad))}")
    _require_increasing(times)


def _require_increasing(t: NDArray[np.float64]) -> None:
    if len(t) > 1:
        steps = np.diff(t)
        if not (steps > 0).all():
            i = int(np.argmax(steps <= 0)) + 1
            raise CamsmoothError(
                f"times must increase strictly: frame {i} has t={float(t[i])!r} "
                f"after t={float(t[i - 1])!r}"
            )


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A timed sequence of camera poses (world_from_cam), optionally named and calibrated.

    Construction checks and normalises: ``times`` strictly increasing and finite,
    ``quaternions`` non-zero and finite (normalised to unit length; the sign is kept),
    ``positions`` finite. ``cameras`` is ``None`` or one :class:`Camera` per pose (the same
    object may repeat); ``names`` is ``None`` or one string per pose. ``metadata`` carries
    free-form facts about where the poses came from (JSON-serialisable values: typed data
    such as the scene points has its own attribute).
    ``time_origin`` is the absolute time of ``t = 0`` (zero by default): writers add it back
    to the stamps, and :func:`camsmooth.evaluation.associate` matches two trajectories on it.
    ``points``: the scene's :class:`PointCloud` in the poses' world, or ``None``; it is not
    per pose, so :meth:`select` keeps it whole.

    What the reader knew, typed: ``image_ids`` (``None`` or one int per pose: the source's
    image id, COLMAP's ``image_id``; :meth:`select` picks them with the poses);
    ``repeated_rows`` (:class:`RepeatedRows`, the rows dropped for a repeated stamp) and
    ``import_report`` (a :class:`camsmooth.io.reports.ImportReport`): both describe the file
    as read, so :meth:`select` and :meth:`replace` keep them as they are.

    Parameters
    ----------
    times : array_like of float, shape (N,)
        Seconds after ``time_origin``, strictly increasing.
    quaternions : array_like of float, shape (N, 4)
        World_from_cam rotations ``(w, x, y, z)``, Hamilton product; normalised here.
    positions : array_like of float, shape (N, 3)
        Camera centres in the world (metres, or the source's unit).
    names : sequence of str, optional
        One name per pose (an image file name, for instance).
    cameras : Camera or sequence of Camera, optional
        The intrinsics: one for every pose, or one per pose.
    metadata : dict, optional
        Free-form, JSON-serialisable facts (``source``, ``format``, ...).
    time_origin : TimeOrigin, optional
        The absolute time of ``t = 0``; default zero (``times`` are absolute).
    points : PointCloud, optional
        The scene's points in the poses' world.
    image_ids : sequence of int, optional
        The source's image id per pose.
    repeated_rows : RepeatedRows, optional
        The rows a reader dropped for a repeated stamp.
    import_report : ImportReport, optional
        What an import found in the file.

    Raises
    ------
    CamsmoothError
        Lengths that disagree; a NaN or infinite value; times that do not increase
        strictly; a zero quaternion; ``names``, ``cameras`` or ``image_ids`` not one per pose.

    Examples
    --------
    Three poses 0.1 s apart: the camera turns a quarter turn about z by the last one (the
    first quaternion is given unnormalised):

    >>> import numpy as np
    >>> from camsmooth import Camera, Trajectory
    >>> s = np.sqrt(0.5)
    >>> traj = Trajectory([0.0, 0.1, 0.2],
    ...                   [[2.0, 0, 0, 0], [np.cos(np.pi / 8), 0, 0, np.sin(np.pi / 8)], [s, 0, 0, s]],
    ...                   [[0.0, 0, 0], [0.5, 0, 0], [1.0, 0, 0]],
    ...                   cameras=Camera(640, 480, 500.0, 500.0, 319.5, 239.5))
    >>> traj
    Trajectory(3 poses, t=[0, 0.2] s, cameras=yes)
    >>> traj.quaternions[0].tolist()
    [1.0, 0.0, 0.0, 0.0]
    >>> (traj.rotation_matrices()[2].round(6) + 0.0).tolist()  # R_wc: camera x is world y
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    >>> traj.select([0, 2]).times.tolist()
    [0.0, 0.2]

    Times on an absolute clock stay small beside an exact origin:

    >>> from camsmooth import TimeOrigin
    >>> stamped = traj.replace(time_origin=TimeOrigin(nanoseconds=1403636579763555584))
    >>> stamped.time_origin.absolute_nanoseconds(stamped.times).tolist()
    [1403636579763555584, 1403636579863555584, 1403636579963555584]
    >>> Trajectory([0.0, 0.1, 0.1], np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros((3, 3)))
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: times must increase strictly: frame 2 has t=0.1 after t=0.1
    """

    times: NDArray[np.float64]
    quaternions: NDArray[np.float64]
    positions: NDArray[np.float64]
    names: tuple[str, ...] | None = None
    cameras: tuple[Camera, ...] | None = None
    metadata: dict[str, Any] = field(default_factory=dict)
    time_origin: TimeOrigin = field(default_factory=TimeOrigin)
    points: PointCloud | None = None
    image_ids: tuple[int, ...] | None = None
    repeated_rows: RepeatedRows | None = None
    import_report: ImportReport | None = None

    def __init__(
        self,
        times: ArrayLike,
        quaternions: ArrayLike,
        positions: ArrayLike,
        names: Sequence[str] | None = None,
        cameras: Sequence[Camera] | Camera | None = None,
        metadata: dict[str, Any] | None = None,
        time_origin: TimeOrigin | None = None,
        points: PointCloud | None = None,
        image_ids: Sequence[int] | None = None,
        repeated_rows: RepeatedRows | None = None,
        import_report: ImportReport | None = None,
    ) -> None:
        t = _as_array("times", times, ())
        q = _as_array("quaternions", quaternions, (4,))
        p = _as_array("positions", positions, (3,))
        n = len(t)
        if len(q) != n or len(p) != n:
            raise CamsmoothError(
                f"times, quaternions and positions disagree in length: {n}, {len(q)}, {len(p)}"
            )
        for name, a in (("times", t), ("quaternions", q), ("positions", p)):
            bad = ~np.isfinite(a.reshape(n, -1)).all(axis=1)
            if bad.any():
                raise CamsmoothError(f"{name}: NaN or infinite value at frame {int(np.argmax(bad))}")
        _require_increasing(t)
        far = np.abs(p).max(axis=1) > MAX_COORDINATE if n else np.zeros(0, bool)
        if far.any():
            i = int(np.argmax(far))
            raise CamsmoothError(f"positions: frame {i} lies {float(np.abs(p[i]).max()):.3g} from the "
                                 f"origin, beyond {MAX_COORDINATE:g}: a corrupt value, not a camera centre")
        zero = (q == 0).all(axis=1)
        if zero.any():
            raise CamsmoothError(f"quaternions: zero quaternion at frame {int(np.argmax(zero))}")
        q = qt.normalize(q) if n else q  # scaled first: components of 1e160 normalise too
        if names is not None:
            names = tuple(str(s) for s in names)
            if len(names) != n:
                raise CamsmoothError(f"names: {len(names)} given for {count(n, 'pose')}")
        if image_ids is not None:
            try:
                image_ids = tuple(int(i) for i in image_ids)
            except (TypeError, ValueError):
                raise CamsmoothError(f"image_ids must be whole numbers, got {image_ids!r}") from None
            if len(image_ids) != n:
                raise CamsmoothError(f"image_ids: {len(image_ids)} given for {count(n, 'pose')}")
        if repeated_rows is not None and not isinstance(repeated_rows, RepeatedRows):
            raise CamsmoothError(f"repeated_rows must be RepeatedRows, got {type(repeated_rows).__name__}")
        if isinstance(cameras, Camera):
            cameras = (cameras,) * n
        elif cameras is not None:
            cameras = tuple(cameras)
            if len(cameras) != n:
                raise CamsmoothError(f"cameras: {len(cameras)} given for {count(n, 'pose')}")
        for a in (t, q, p):
            a.setflags(write=False)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "quaternions", q)
        object.__setattr__(self, "positions", p)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "cameras", cameras)
        object.__setattr__(self, "metadata", dict(metadata or {}))
        if time_origin is not None and not isinstance(time_origin, TimeOrigin):
            raise CamsmoothError(f"time_origin must be a TimeOrigin, got {type(time_origin).__name__}")
        object.__setattr__(self, "time_origin", time_origin or TimeOrigin())
        if points is not None and not isinstance(points, PointCloud):
            raise CamsmoothError(f"points must be a PointCloud, got {type(points).__name__}")
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "image_ids", image_ids)
        object.__setattr__(self, "repeated_rows", repeated_rows)
        object.__setattr__(self, "import_report", import_report)

    @classmethod
    def _trusted(
        cls,
        times: NDArray[np.float64],
        quaternions: NDArray[np.float64],
        positions: NDArray[np.float64],
        *,
        camera: Camera | None = None,
        metadata: dict[str, Any] | None = None,
        time_origin: TimeOrigin | None = None,
        points: PointCloud | None = None,
    ) -> Trajectory:
        """A trajectory around arrays the library has just produced, taken as they are.

        Internal: only for arrays that already keep the constructor's promises (float64 and
        C-contiguous, shapes ``(N,)``, ``(N, 4)``, ``(N, 3)``; times finite and strictly
        increasing; unit quaternions; finite positions) and that nobody else holds, since
        they are made read-only, not copied. A sampled path is such a case: re-checking its
        output costs more than computing it. Only the O(1) facts are checked here; user data
        goes through the constructor. ``camera``: one camera for every pose, or ``None``;
        ``points``: the scene points to carry (shared, not copied: a cloud is immutable).
        """
        n = times.shape[0]
        arrays = (times, quaternions, positions)
        if (times.ndim != 1 or quaternions.shape != (n, 4) or positions.shape != (n, 3)
                or any(a.dtype != np.float64 or not a.flags.c_contiguous for a in arrays)):
            raise ValueError(f"_trusted needs contiguous float64 (N,), (N, 4), (N, 3) arrays, got "
                             f"{[(a.shape, a.dtype) for a in arrays]}")
        for a in arrays:
            a.setflags(write=False)
        traj = object.__new__(cls)
        object.__setattr__(traj, "times", times)
        object.__setattr__(traj, "quaternions", quaternions)
        object.__setattr__(traj, "positions", positions)
        object.__setattr__(traj, "names", None)
        object.__setattr__(traj, "cameras", None if camera is None else (camera,) * n)
        object.__setattr__(traj, "metadata", dict(metadata or {}))
        object.__setattr__(traj, "time_origin", time_origin or TimeOrigin())
        if points is not None and not isinstance(points, PointCloud):
            raise ValueError(f"_trusted needs a PointCloud or None for points, got {type(points).__name__}")
        object.__setattr__(traj, "points", points)
        object.__setattr__(traj, "image_ids", None)
        object.__setattr__(traj, "repeated_rows", None)
        object.__setattr__(traj, "import_report", None)
        return traj

    # -- construction -------------------------------------------------------------------

    @classmethod
    def from_cam_from_world(
        cls,
        times: ArrayLike,
        quaternions_cw: ArrayLike,
        translations_cw: ArrayLike,
        **kwargs: Any,
    ) -> Trajectory:
        """From COLMAP-style cam_from_world poses ``(R_cw, t)``: ``c = -R_cw^T t``."""
        q_cw = qt.normalize(_as_array("quaternions", quaternions_cw, (4,)))
        t_cw = _as_array("translations", translations_cw, (3,))
        q_wc = qt.conjugate(q_cw)
        return cls(times, q_wc, -qt.rotate(q_wc, t_cw), **kwargs)

    @classmethod
    def from_matrices(cls, times: ArrayLike, world_from_cam: ArrayLike, *, check_rotations: bool = True,
                      **kwargs: Any) -> Trajectory:
        """From 4x4 (or 3x4) world_from_cam matrices; rotations are re-orthonormalised.

        ``check_rotations``: refuse reflections and singular matrices, warn for rotation
        parts far from orthonormal (:func:`camsmooth.geometry.rotations.check_rotation_matrices`).
        """
        m = np.asarray(world_from_cam, dtype=np.float64)
        if m.ndim != 3 or m.shape[1:] not in ((4, 4), (3, 4)):
            raise CamsmoothError(f"pose matrices must have shape (N, 4, 4) or (N, 3, 4), got {m.shape}")
        if check_rotations:
            rt.check_rotation_matrices(m[:, :3, :3])
        return cls(times, rt.quat_from_matrix(m[:, :3, :3]), m[:, :3, 3], **kwargs)

    # -- views --------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.times)

    def __repr__(self) -> str:
        if len(self) == 0:
            return "Trajectory(0 poses)"
        origin = "" if self.time_origin.is_zero else f" from {self.time_origin}"
        return (
            f"Trajectory({len(self)} poses, t=[{self.times[0]:.6g}, {self.times[-1]:.6g}] s{origin}, "
            f"cameras={'yes' if self.cameras else 'no'})"
        )

    def absolute_times(self) -> NDArray[np.float64]:
        """``time_origin + times`` in float64 seconds (0.24 us resolution at Unix times; use
        ``time_origin.absolute_nanoseconds(times)`` for exact nanoseconds)."""
        return self.time_origin.absolute_seconds(self.times)

    def rebased(self) -> Trajectory:
        """The same poses with times starting at 0, the first time moved into the origin."""
        if len(self) == 0 or self.times[0] == 0.0:
            return self
        t0 = float(self.times[0])
        return self.replace(times=self.times - t0, time_origin=self.time_origin.shifted(t0))

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0]) if len(self) else 0.0

    @property
    def camera(self) -> Camera | None:
        """The first pose's camera (``None`` when uncalibrated)."""
        return self.cameras[0] if self.cameras else None

    def rotation_matrices(self) -> NDArray[np.float64]:
        """``R_wc`` as ``(N, 3, 3)``."""
        return rt.matrix_from_quat(self.quaternions)

    def matrices(self) -> NDArray[np.float64]:
        """world_from_cam as ``(N, 4, 4)`` homogeneous matrices."""
        m = np.zeros((len(self), 4, 4))
        m[:, :3, :3] = self.rotation_matrices()
        m[:, :3, 3] = self.positions
        m[:, 3, 3] = 1.0
        return m

    def cam_from_world(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """COLMAP-style ``(q_cw (N, 4) wxyz, t_cw (N, 3))`` with ``t = -R_cw c``."""
        q_cw = qt.conjugate(self.quaternions)
        return q_cw, -qt.rotate(q_cw, self.positions)

    def select(self, index: ArrayLike) -> Trajectory:
        """The poses at ``index`` (indices, slice or boolean mask) with their names, cameras
        and image ids; metadata, the scene ``points`` and what describes the file as read
        (``repeated_rows``, ``import_report``) are kept."""
        idx = np.arange(len(self))[index]
        return Trajectory(
            self.times[idx],
            self.quaternions[idx],
            self.positions[idx],
            names=None if self.names is None else [self.names[i] for i in idx],
            cameras=None if self.cameras is None else [self.cameras[i] for i in idx],
            metadata=self.metadata,
            time_origin=self.time_origin,
            points=self.points,
            image_ids=None if self.image_ids is None else [self.image_ids[i] for i in idx],
            repeated_rows=self.repeated_rows,
            import_report=self.import_report,
        )

    def replace(self, **changes: Any) -> Trajectory:
        """A copy with some fields replaced (validated again)."""
        fields = dict(
            times=self.times,
            quaternions=self.quaternions,
            positions=self.positions,
            names=self.names,
            cameras=self.cameras,
            metadata=self.metadata,
            time_origin=self.time_origin,
            points=self.points,
            image_ids=self.image_ids,
            repeated_rows=self.repeated_rows,
            import_report=self.import_report,
        )
        fields.update(changes)
        return Trajectory(**fields)
