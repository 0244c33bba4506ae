"""``preview()``: one call from trajectories to an MP4 or PNG, the library behind
``camsmooth preview``.

Views (poses world_from_cam, OpenCV camera axes):

``orbit``   a third-person camera circling the scene at ``elevation_deg`` while a marker
            frustum travels along the path;
``top``     looking straight down along -up, the marker travelling;
``follow``  through the path's own cameras and intrinsics: the fly-through itself; only the
            scene points are drawn (the paths would surround the camera);
``fixed``   from ``eye`` towards ``target`` (default: the scene centre).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from camsmooth.errors import CamsmoothError
from camsmooth.parallel import ProgressReport
from camsmooth.preview.frames import FramePlan, auto_workers, render_frames
from camsmooth.preview.output import check_output, contact_sheet, write_mp4, write_png
from camsmooth.preview.overlay import Overlay
from camsmooth.preview.renderer import Points
from camsmooth.preview.scene import SceneLayout, build_scene
from camsmooth.preview.sources import as_points, load_points
from camsmooth.preview.views import VIEWS, fit_camera, interpolate_poses, orbit_poses, top_pose, view_matrices
from camsmooth.summaries import summary_repr
from camsmooth.trajectory import PointCloud, Trajectory

__all__ = ["preview", "PreviewResult", "plan_view"]

DEFAULT_SIZE = (1280, 720)
DEFAULT_ORBIT_FRAMES = 120


@dataclass(frozen=True)
class PreviewResult:
    """What was written: ``path``, ``frames`` rendered, ``width x height``, ``seconds`` taken,
    ``workers`` used."""

    path: Path
    frames: int
    width: int
    height: int
    seconds: float
    workers: int

    def summary(self) -> str:
        frames = f"{self.frames} frame{'s' if self.frames != 1 else ''}"
        workers = f"{self.workers} process{'es' if self.workers != 1 else ''}"
        return f"wrote {self.path} ({frames}, {self.width}x{self.height}, {self.seconds:.1f} s, {workers})"

    __repr__ = summary_repr


MAX_SHEET = 400  # frames in one contact sheet (a 20x20 grid)


def _parse_sheet(sheet: str | tuple[int, int] | None) -> tuple[int, int] | None:
    if sheet is None:
        return None
    if isinstance(sheet, str):
        try:
            c, r = (int(v) for v in sheet.lower().split("x"))
        except ValueError:
            raise CamsmoothError(
                f"contact sheet must be COLSxROWS like 3x2, got {sheet!r}"
            ) from None
    else:
        c, r = sheet
    if c < 1 or r < 1:
        raise CamsmoothError(f"contact sheet needs at least 1x1, got {c}x{r}")
    if c * r > MAX_SHEET:
        raise CamsmoothError(f"contact sheet of {c}x{r} = {c * r} frames: at most {MAX_SHEET} frames in "
                             "one image")
    return c, r


def plan_view(
    layout: SceneLayout,
    path: Trajectory,
    view: str,
    n: int | None,
    *,
    width: int | None,
    height: int | None,
    eye: ArrayLike | None = None,
    target: ArrayLike | None = None,
    elevation_deg: float = 30.0,
    single_time: float | None = None,
) -> tuple[FramePlan, np.ndarray]:
    """Cameras for ``view`` and the path time each frame stands for.

    ``n`` frames (None: the view's default; for ``follow`` every pose of ``path``).
    ``single_time`` asks for one still at that time (PNG).
    """
    if view not in VIEWS:
        raise CamsmoothError(f"unknown view {view!r}; use one of {', '.join(VIEWS)}")
    t0, t1 = float(path.times[0]), float(path.times[-1])
    if single_time is not None:
        times = np.array([single_time])
    elif view == "follow" and n is None:
        times = path.times.copy()
    else:
        n = n or DEFAULT_ORBIT_FRAMES
        times = np.linspace(t0, t1, n) if n > 1 else np.array([0.5 * (t0 + t1)])
    n = len(times)
    diam = 2.0 * layout.radius
    if view == "follow":
        cam = fit_camera(path.camera, width, height)
        if single_time is None and len(times) == len(path) and np.array_equal(times, path.times):
            poses = path.matrices()
        else:
            poses = interpolate_poses(path.times, path.quaternions, path.positions, times)
        return FramePlan(poses, cam, None, near=0.002 * diam, far=50.0 * diam), times
    cam = fit_camera(None, width or DEFAULT_SIZE[0], height or DEFAULT_SIZE[1])
    if view == "orbit":
        start = 0.0
        if single_time is not None:  # a still: a three-quarter view
            poses = orbit_poses(layout.centre, layout.radius, layout.up, cam, 1,
                                elevation_deg=elevation_deg, start_deg=start - 45.0,
                                points=layout.extent)
        else:
            poses = orbit_poses(layout.centre, layout.radius, layout.up, cam, n,
                                elevation_deg=elevation_deg, start_deg=start, points=layout.extent)
    elif view == "top":
        poses = np.repeat(top_pose(layout.centre, layout.radius, layout.up, cam,
                                   points=layout.extent)[None], n, axis=0)
    else:  # fixed
        if eye is None:
            raise CamsmoothError("`view` fixed needs `eye` X,Y,Z (and optionally `target`)")
        tgt = layout.centre if target is None else np.asarray(target, dtype=np.float64)
        one = view_matrices(np.asarray(eye, dtype=np.float64), tgt, layout.up)
        poses = np.repeat(one[None], n, axis=0)
    markers = None
    if layout.scene.marker is not None:
        markers = interpolate_poses(path.times, path.quaternions, path.positions, times)
    dist = float(np.linalg.norm(poses[0, :3, 3] - layout.centre))
    return FramePlan(poses, cam, markers, near=0.002 * diam,
                     far=4.0 * (dist + diam)), times


def preview(
    path: Trajectory,
    output: str | os.PathLike[str],
    *,
    reference: Trajectory | None = None,
    raw: Trajectory | None = None,
    keys: Trajectory | None = None,
    points: Points | PointCloud | str | os.PathLike[str] | None = None,
    view: str = "orbit",
    frames: int | None = None,
    fps: float = 30.0,
    width: int | None = None,
    height: int | None = None,
    eye: ArrayLike | None = None,
    target: ArrayLike | None = None,
    up: ArrayLike | None = None,
    elevation_deg: float = 30.0,
    color_by: str | None = None,
    frustum_every: int | None = None,
    sheet: str | tuple[int, int] | None = None,
    at_time: float | None = None,
    workers: int | str = "auto",
    point_size: float = 2.0,
    title: str | None = None,
    labels: dict[str, str] | None = None,
    progress: bool = True,
    frame: str = "scene",
    raw_frustum_every: int = 0,
) -> PreviewResult:
    """Render a path to a video or a still with open3d's offscreen renderer.

    Render ``path`` (with optional reference, raw input, keys and scene points) to
    ``output``: ``.mp4`` (H.264, ``frames`` at ``fps``) or ``.png`` (one still ``at_time``
    seconds after the path's start, default mid-path, or a ``sheet`` "COLSxROWS" contact
    sheet).

    ``points``: a :class:`Points`, a :class:`~camsmooth.trajectory.PointCloud` (such as a COLMAP
    trajectory's ``points``), or a path to a PLY file or COLMAP model folder. ``up``: the
    world up direction (default: guessed from the cameras). ``workers``: render processes, or
    ``"auto"``. Sizes in pixels; ``fps`` frames per second of video. ``title``: the top-right
    text (None: the view's name; "": none). ``frame``: ``"scene"`` or ``"paths"`` (fit the
    paths' and cameras' box, not the cloud); ``raw_frustum_every``: a frustum at every k-th raw
    pose (0: none; see :func:`~camsmooth.preview.scene.build_scene`).
    Raises :class:`CamsmoothError` on bad input, before writing anything.

    Parameters
    ----------
    path : Trajectory
        The poses to show (at least 2), such as ``PosePath.sample(fps=30)``.
    output : str or os.PathLike
        ``.mp4`` or ``.png``, in an existing folder.
    reference, raw, keys : Trajectory, optional
        Ground truth, the raw input and the keys, drawn beside ``path``.
    points : Points, PointCloud, str or os.PathLike, optional
        Scene points, as above.
    view : {"orbit", "top", "follow", "fixed"}, default "orbit"
        The camera: around the scene, from above, through ``path``'s own cameras (needs
        ``points``), or fixed at ``eye`` looking at ``target``.
    frames : int, optional
        Video frames (default 120; ``follow``: one per pose of ``path``).
    fps : float, default 30.0
        Frames per second of the video.
    width, height : int, optional
        Pixels (default 1280x720; ``follow``: the path's camera); even for ``.mp4``.
    eye, target, up : array_like of float, shape (3,), optional
        World points (metres) and the world's up direction, as above.
    elevation_deg : float, default 30.0
        Degrees above the horizon of the ``orbit`` camera.
    color_by : {"speed"}, optional
        Colour the path by its speed instead of one colour.
    frustum_every : int, optional
        A camera frustum every k-th pose of ``path`` (default: a few spread evenly).
    sheet : str or (int, int), optional
        A ``"COLSxROWS"`` contact sheet of the video's frames, as one PNG.
    at_time : float, optional
        Seconds after the path's start of a single still.
    workers : int or "auto", default "auto"
        Render processes.
    point_size : float, default 2.0
        Pixels per scene point.
    title : str, optional
        The top-right text, as above.
    labels : dict of str to str, optional
        The legend's words per layer (keys ``estimate``, ``reference``, ``raw``, ``keys``).
    progress : bool, default True
        Show a progress bar (on stderr).
    frame : {"scene", "paths"}, default "scene"
        What the view is framed on, as above.
    raw_frustum_every : int, default 0
        A frustum at every k-th raw pose (0: none).

    Returns
    -------
    PreviewResult
        The ``path`` written, the ``frames`` rendered, ``width`` and ``height`` (pixels),
        the ``seconds`` taken and the ``workers`` used.

    Raises
    ------
    CamsmoothError
        A path of fewer than 2 poses; an output that is not ``.mp4`` or ``.png`` or whose
        folder is missing or not writable; an odd video size; a contact sheet that is not a
        PNG; ``follow`` without ``points``; ``at_time`` outside the path.

    Examples
    --------
    A still from above the middle of a synthetic orbit, 320x180 pixels (skipped here: the
    offscreen renderer takes seconds to start; it needs open3d and no GPU):

    >>> import os, tempfile
    >>> import camsmooth
    >>> from camsmooth.preview import preview
    >>> from camsmooth.synth import make_scene
    >>> scene = make_scene("orbit", duration=2.0, n_points=500)
    >>> path = camsmooth.fit(scene.trajectory).sample(fps=10)
    >>> folder = tempfile.mkdtemp()
    >>> result = preview(path, os.path.join(folder, "still.png"), view="top",
    ...                  width=320, height=180, progress=False)  # doctest: +SKIP
    >>> result.frames, result.width, result.height  # doctest: +SKIP
    (1, 320, 180)

    Mistakes are found before anything is rendered or written:

    >>> preview(path, os.path.join(folder, "sheet.mp4"), sheet="3x2")
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: a contact sheet is a PNG: give an output ending in .png
    >>> os.listdir(folder)
    []
    """
    started = time.perf_counter()
    out = Path(output)
    if len(path) == 0:
        raise CamsmoothError("the path to preview has no poses")
    if len(path) < 2:
        raise CamsmoothError("the path to preview has only one pose; a path needs at least two")
    if view == "follow" and path.camera is not None and width is None and height is None:
        w_out, h_out = path.camera.width, path.camera.height
    else:
        w_out, h_out = width or DEFAULT_SIZE[0], height or DEFAULT_SIZE[1]
    kind = check_output(out, w_out, h_out)
    if view == "follow" and kind == ".mp4" and (w_out % 2 or h_out % 2):
        raise CamsmoothError(f"{out}: H.264 needs an even size; pass an even `preview(width, height)`")
    if not (math.isfinite(fps) and fps > 0):
        raise CamsmoothError(f"fps must be positive, got {fps}")
    if not math.isfinite(elevation_deg):  # NaN would reach the view's rotation as NaN
        raise CamsmoothError(f"`elevation_deg` must be a finite angle in degrees, got {elevation_deg}")
    if frames is not None and frames < 1:
        raise CamsmoothError(f"frames must be at least 1, got {frames}")
    grid = _parse_sheet(sheet)
    if grid is not None and kind != ".png":
        raise CamsmoothError("a contact sheet is a PNG: give an output ending in .png")
    if isinstance(points, (str, os.PathLike)):
        points = load_points(points)
    elif isinstance(points, PointCloud):
        points = as_points(points.xyz, points.rgb)
    elif points is not None and not isinstance(points, Points):
        raise CamsmoothError(f"points must be Points, a PointCloud or a file path, "
                             f"got {type(points).__name__}")
    follow = view == "follow"
    if follow and points is None:
        raise CamsmoothError("the follow view renders the scene points: give `points` (a PLY "
                             "file or a COLMAP model)")
    layout = build_scene(  # the follow camera flies inside the tubes: draw only the scene
        path, reference=None if follow else reference, raw=None if follow else raw,
        keys=None if follow else keys, points=points, color_by=None if follow else color_by,
        frustum_every=frustum_every, show_path=view != "follow",
        marker=view != "follow" and (kind == ".mp4" or grid is not None),
        up=up, point_size=point_size, labels=labels, frame=frame, raw_frustum_every=raw_frustum_every,
    )
    single = None
    n = frames
    if kind == ".png" and grid is None:
        t0, t1 = float(path.times[0]), float(path.times[-1])
        if at_time is not None and not 0.0 <= at_time <= t1 - t0:
            raise CamsmoothError(f"`at_time` {at_time:g} s is outside the path (0 to {t1 - t0:g} s)")
        single = t0 + at_time if at_time is not None else 0.5 * (t0 + t1)
    elif grid is not None:
        n = grid[0] * grid[1]
    plan, times = plan_view(layout, path, view, n,
                            width=width or (None if follow else w_out),
                            height=height or (None if follow else h_out),
                            eye=eye, target=target, elevation_deg=elevation_deg, single_time=single)
    cam = plan.camera
    # the time, where the frame shows one (a still without the marker shows the whole path)
    timed = follow or plan.markers is not None
    captions = tuple(f"t = {t - path.times[0]:.2f} s" for t in times) if timed else ()
    overlay = Overlay(layout.entries, layout.colorbar,
                      f"camsmooth preview: {view}" if title is None else title, captions)
    nw = auto_workers(len(plan)) if workers == "auto" else max(1, int(workers))
    with ProgressReport(f"rendering {out.name}", len(plan), unit="frames",
                        enabled=progress and len(plan) > 1) as bar:
        try:
            stream = render_frames(layout.scene, plan, overlay, workers=nw,
                                   progress=bar.advance if bar.enabled else None)
            if kind == ".mp4":
                count = write_mp4(stream, out, fps=fps, size=(cam.width, cam.height))
            else:
                images = list(stream)
                count = len(images)
                img = images[0] if grid is None else contact_sheet(images, grid[0])
                write_png(img, out)
        except OSError as exc:  # disk full, folder removed meanwhile: one line, nothing written
            raise CamsmoothError(f"{out}: cannot write: {exc.strerror or exc}") from None
    return PreviewResult(out, count, cam.width, cam.height, time.perf_counter() - started, nw)
