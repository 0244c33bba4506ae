"""Frames -> tag detections -> pose candidates (in workers) -> one pose per frame -> Trajectory.

The per-frame work (decode, detect, undistort, IPPE / layout PnP) runs in
:func:`process_frame`, in worker processes or on a dask cluster
(:mod:`camsmooth.parallel`); the choice between the two IPPE candidates of
single-tag frames runs afterwards over the whole sequence (:mod:`.ambiguity`).

The resulting :class:`~camsmooth.Trajectory` is world_from_cam in the layout's world frame
(single-tag mode: the tag's frame, :mod:`.layouts`), one pose per frame that saw a known tag.
Frames without a pose are gaps: listed in the diagnostics and counted in the summary.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Iterable
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from camsmooth.apriltag.ambiguity import choose_path, choose_per_frame
from camsmooth.apriltag.detect import TagDetector
from camsmooth.apriltag.layouts import Layout
from camsmooth.apriltag.pose import Candidates, layout_candidates
from camsmooth.apriltag.selfcalib import REFINE_INTRINSICS, IntrinsicsRefinement
from camsmooth.apriltag.selfcalib import refine_intrinsics as refine_intrinsics_from_views
from camsmooth.apriltag.sources import Frame
from camsmooth.errors import CamsmoothError
from camsmooth.geometry import rotations as rt
from camsmooth.lazy import optional_import
from camsmooth.trajectory import Camera, Trajectory
from camsmooth.wording import count

cv2 = optional_import("cv2", "AprilTag detection")

__all__ = ["FrameResult", "DetectionResult", "process_frame", "detect_trajectory"]


@dataclass
class FrameResult:
    """What one frame gave: the tags seen and the pose candidates (world_from_cam)."""

    index: int
    name: str
    time: float
    readable: bool
    ids: np.ndarray
    candidates: Candidates
    image_size: tuple[int, int] | None = None
    corners: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 2)))  # detected, px


def _posed_again(results: list[FrameResult], layout: Layout, camera: Camera,
                 reject_px: float) -> list[FrameResult]:
    """The frames' pose candidates solved again from their detected corners, for another
    layout or camera (no image is detected twice)."""
    return [replace(r, candidates=layout_candidates(r.ids, r.corners, layout, camera, reject_px=reject_px))
            if len(r.ids) else r for r in results]


def _frames_per_tag(results: list[FrameResult]) -> list[tuple[int, int]]:
    """``[(tag id, frames it was seen in)]``, most seen first (lower id first on a tie)."""
    ids, counts = np.unique(np.concatenate([np.unique(r.ids) for r in results] or [np.zeros(0)]),
                            return_counts=True)
    order = np.lexsort((ids, -counts))
    return [(int(ids[i]), int(counts[i])) for i in order]


def _other_families(family: str) -> str:
    """What to try when ``family`` found nothing: the other families, by name."""
    from camsmooth.apriltag.detect import FAMILIES

    others = [f for f in FAMILIES if f != family]
    return f"tried family {family}; the others are {', '.join(others)} (`family`)"


def _seen_counts(results: list[FrameResult], family: str) -> str:
    seen = _frames_per_tag(results)
    if not seen:
        return f"no tag was detected in any frame: {_other_families(family)}"
    listed = ", ".join(f"{i} in {count(c, 'frame')}" for i, c in seen[:8])
    return f"tags seen: {listed}{', ...' if len(seen) > 8 else ''}"


def _most_seen_tag(results: list[FrameResult], placeholder: Layout, n: int,
                   family: str) -> tuple[Layout, int]:
    """The single-tag layout of the tag seen in the most frames, and its id."""
    seen = _frames_per_tag(results)
    if not seen:
        frames = "the 1 frame" if n == 1 else f"any of the {n} frames"
        raise CamsmoothError(f"no tag was detected in {frames}: {_other_families(family)}")
    best = seen[0][0]
    return Layout.single(best, float(placeholder.sizes[0]), placeholder.family), best


def png_size(data: bytes | bytearray) -> tuple[int, int] | None:
    """``(width, height)`` from a PNG's IHDR chunk without decoding it; ``None`` otherwise."""
    if len(data) >= 24 and bytes(data[:8]) == b"\x89PNG\r\n\x1a\n" and bytes(data[12:16]) == b"IHDR":
        return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    return None


def process_frame(frame: Frame, *, detector: TagDetector, camera: Camera, layout: Layout,
                  reject_px: float = 4.0) -> FrameResult:
    """Decode, detect and solve one frame (runs in a worker; everything here pickles)."""
    data = frame.data
    img = None
    if isinstance(data, bytes | bytearray):
        # An empty or corrupt file is an unreadable frame, as a truncated one is; a header that
        # declares far more pixels than the camera has is not decoded at all (a small file
        # can declare 30000x30000 and cost gigabytes).
        size = png_size(data)
        too_big = size is not None and size[0] * size[1] > 4 * camera.width * camera.height
        if len(data) and not too_big:
            try:
                img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE)
            except cv2.error:
                img = None
    elif data is not None:
        img = np.asarray(data)
    if img is None or img.size == 0:
        return FrameResult(frame.index, frame.name, frame.time, False, np.zeros(0, np.int64),
                           Candidates.empty())
    ids, corners = detector.detect(img)
    cands = layout_candidates(ids, corners, layout, camera, reject_px=reject_px)
    return FrameResult(frame.index, frame.name, frame.time, True, ids, cands,
                       (int(img.shape[1]), int(img.shape[0])), corners)


@dataclass
class DetectionResult:
    """The trajectory, one diagnostics record per input frame, and a summary."""

    trajectory: Trajectory
    frames: list[dict[str, Any]]
    summary: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:  # the counts, not every frame's record
        s = self.summary
        counts = (f"{s['posed']} of {s['frames']} frames posed, {s['gaps']} gaps"
                  if {"posed", "frames", "gaps"} <= set(s) else f"{len(self.trajectory)} poses")
        return f"<DetectionResult: {counts}>"


def detect_trajectory(frames: Iterable[Frame], camera: Camera, layout: Layout, *,
                      detector: TagDetector | None = None, executor: Executor | None = None,
                      workers: int | None = None, progress: bool = True,
                      total: int | None = None, disambiguation: str = "path",
                      rotation_rate: float = 1.0, speed: float = 1.0,
                      sigma_px: float | None = None, reject_px: float = 4.0,
                      refine_intrinsics: str = "none", single_tag: bool = False) -> DetectionResult:
    """Camera trajectory from tag images.

    ``single_tag``: ``layout`` is one tag whose id is only a placeholder: the tag seen in the
    most frames (the lowest id on a tie) becomes the world, with ``layout``'s size, and the
    summary's ``tag_id`` says which.

    ``disambiguation``: ``path`` (shortest path over time, :func:`.ambiguity.choose_path`,
    with ``rotation_rate`` rad/s and ``speed`` m/s as the expected motion per second) or
    ``frame`` (each frame's lower reprojection error). ``refine_intrinsics``: ``none``
    (default) or the parameters to refine from the sequence before the poses are settled
    (``focal``, ``pinhole``, ``radial``: :mod:`.selfcalib`); the refined camera goes into the
    trajectory and the summary's ``intrinsics``, the given one stays where the views do not
    constrain it. Unreadable frames are warned about and counted; raises
    :class:`CamsmoothError` when no frame has a known tag.

    Parameters
    ----------
    frames : iterable of Frame
        The images in order, each with its index, name, time (seconds) and pixels (encoded
        bytes or a grey or colour array); read lazily (:mod:`.sources` makes them from a
        folder, a glob or a video).
    camera : Camera
        The intrinsics the images were taken with (their size must match).
    layout : Layout
        Where each tag is in the world (metres), and their family.
    detector : TagDetector, optional
        Default: OpenCV's detector for the layout's family.
    executor : concurrent.futures.Executor, optional
        Where the frames are processed; ``None``: ``workers`` processes.
    workers : int, optional
        Processes without an ``executor`` (default: all cores; 1: all in this one).
    progress : bool, default True
        Show a progress bar (on stderr).
    total : int, optional
        The number of frames, for the progress bar.
    disambiguation : {"path", "frame"}, default "path"
        How each frame's two planar solutions are chosen, as above.
    rotation_rate : float, default 1.0
        Radians per second of expected rotation (``path``).
    speed : float, default 1.0
        Metres per second of expected motion (``path``).
    sigma_px : float, optional
        The corner noise (pixels) the path weighs against motion; default from the data.
    reject_px : float, default 4.0
        The per-tag RMS corner error (pixels) above which a tag disagrees with a pose and
        is rejected.
    refine_intrinsics : {"none", "focal", "pinhole", "radial"}, default "none"
        What to refine of ``camera`` from the sequence, as above.
    single_tag : bool, default False
        Take the most seen tag as the world, as above.

    Returns
    -------
    DetectionResult
        The ``trajectory`` (world_from_cam in the layout's world, one pose per frame with a
        known tag), one diagnostics record per input frame (``frames``) and a ``summary``.

    Raises
    ------
    CamsmoothError
        No frames; no known tag in any frame; an image size that is not the intrinsics';
        an unknown ``disambiguation`` or ``refine_intrinsics``.

    Examples
    --------
    Three rendered images of a 10 cm tag36h11 (id 0) 0.5 to 2 m away, from the synthetic
    ``tags`` scene; the camera is found within a few millimetres of where it was:

    >>> import numpy as np
    >>> from camsmooth import Camera
    >>> from camsmooth.apriltag import detect_trajectory
    >>> from camsmooth.apriltag.sources import Frame
    >>> from camsmooth.synth.tag_images import render_sequence
    >>> from camsmooth.synth.tags import tag_trajectory, wall_layout
    >>> camera = Camera(640, 360, 500.0, 500.0, 319.5, 179.5)
    >>> truth = tag_trajectory(3, camera=camera)
    >>> layout = wall_layout()
    >>> images = [image for image, _ in render_sequence(truth, camera, layout)]
    >>> frames = [Frame(i, f"frame_{i}.png", t, image)
    ...           for i, (t, image) in enumerate(zip(truth.times, images))]
    >>> result = detect_trajectory(frames, camera, layout, workers=1, progress=False)
    >>> result.summary["posed"], result.summary["gaps"]
    (3, 0)
    >>> bool(np.abs(result.trajectory.positions - truth.positions).max() < 0.005)
    True
    >>> result.frames[0]["status"], result.frames[0]["tags_used"]
    ('pose', [0])
    """
    from camsmooth.apriltag.detect import single_threaded_opencv
    from camsmooth.parallel import ordered_map

    if disambiguation not in ("path", "frame"):
        raise CamsmoothError(f"disambiguation must be 'path' or 'frame', got {disambiguation!r}")
    if refine_intrinsics not in REFINE_INTRINSICS:
        raise CamsmoothError(f"refine_intrinsics must be one of {', '.join(REFINE_INTRINSICS)}, "
                             f"got {refine_intrinsics!r}")
    detector = detector or TagDetector(family=layout.family or "36h11")
    fn = functools.partial(process_frame, detector=detector, camera=camera, layout=layout,
                           reject_px=reject_px)
    results: list[FrameResult] = []
    for r in ordered_map(fn, frames, executor=executor, workers=workers, total=total,
                         progress=progress, description="detecting tags", unit="frames",
                         initializer=single_threaded_opencv):
        if not r.readable:
            warnings.warn(f"{r.name}: unreadable image, skipped", stacklevel=2)
        elif r.image_size is not None and r.image_size != (camera.width, camera.height):
            raise CamsmoothError(f"{r.name}: image is {r.image_size[0]}x{r.image_size[1]} but the "
                                 f"intrinsics are for {camera.width}x{camera.height}")
        results.append(r)
    n = len(results)
    if n == 0:
        raise CamsmoothError("no frames to process")
    chosen_tag = None
    if single_tag:
        layout, chosen_tag = _most_seen_tag(results, layout, n, detector.family)
        results = _posed_again(results, layout, camera, reject_px)
    calibration = None
    if refine_intrinsics != "none" and any(len(r.candidates.rms) for r in results):
        calibration = _self_calibrate(results, camera, layout, refine_intrinsics)
        if calibration.accepted:
            camera = calibration.camera
            results = _posed_again(results, layout, camera, reject_px)
    posed = [r for r in results if len(r.candidates.rms)]
    if not posed:
        wanted = ", ".join(map(str, layout.ids[:10])) + (", ..." if len(layout) > 10 else "")
        raise CamsmoothError(f"no known tags found in any of the {n} frames (the layout has "
                             f"{'tag' if len(layout) == 1 else 'tags'} {wanted}; "
                             f"{_seen_counts(results, detector.family)})")
    times = np.array([r.time for r in posed])
    Rs = [r.candidates.R_wc for r in posed]
    cs = [r.candidates.c for r in posed]
    es = [r.candidates.rms for r in posed]
    per_frame = choose_per_frame(es)
    if disambiguation == "path":
        choice = choose_path(times, Rs, cs, es, sigma_px=sigma_px, rate=rotation_rate,
                             speed=speed)
        chosen, margin = choice.chosen, choice.margin
    else:
        chosen = per_frame
        margin = np.array([float(np.diff(np.sort(e)[:2])[0]) if len(e) > 1 else 0.0 for e in es])
    R = np.stack([Rs[f][k] for f, k in enumerate(chosen)])
    c = np.stack([cs[f][k] for f, k in enumerate(chosen)])
    traj = Trajectory(times, rt.quat_from_matrix(R), c, names=[r.name for r in posed],
                      cameras=camera,
                      metadata={"source": "apriltag", "layout": layout.name,
                                "disambiguation": disambiguation})
    by_index = {r.index: f for f, r in enumerate(posed)}
    records = []
    for r in results:
        rec: dict[str, Any] = {"index": r.index, "name": r.name, "time": r.time,
                               "tags_seen": [int(i) for i in r.ids]}
        f = by_index.get(r.index)
        if not r.readable:
            rec["status"] = "unreadable"
        elif f is None:
            rec["status"] = "no tags" if len(r.ids) == 0 else "no known tags"
        else:
            cand = r.candidates
            k = int(chosen[f])
            rec.update(status="pose", tags_used=[int(i) for i in cand.used],
                       tags_rejected=[int(i) for i in cand.rejected],
                       reprojection_px=float(cand.rms[k]),
                       candidates=len(cand.rms), candidate_rms_px=[float(e) for e in cand.rms],
                       chosen=k, per_frame_choice=int(per_frame[f]), margin=float(margin[f]))
        records.append(rec)
    gaps = [rec["index"] for rec in records if rec["status"] != "pose"]
    summary = {
        "frames": n,
        "posed": len(posed),
        "gaps": len(gaps),
        "gap_frames": gaps,
        "unreadable": sum(rec["status"] == "unreadable" for rec in records),
        "ambiguous_frames": int(sum(len(e) > 1 for e in es)),
        "changed_by_path": int(np.sum(chosen != per_frame)),
        "rejected_tags": int(sum(len(r.candidates.rejected) for r in posed)),
        "median_reprojection_px": float(np.median([es[f][k] for f, k in enumerate(chosen)])),
        "disambiguation": disambiguation,
    }
    if calibration is not None:
        summary["intrinsics"] = calibration.to_json()
    if chosen_tag is not None:
        summary["tag_id"] = chosen_tag
    return DetectionResult(traj, records, summary)


def _self_calibrate(results: list[FrameResult], camera: Camera, layout: Layout, params: str
                    ) -> IntrinsicsRefinement:
    """Refine ``camera`` from the frames whose pose is not in doubt.

    A frame takes part when its best candidate is clearly better than the second (or it has
    one): a calibration over flipped poses would fit the flip. Object points are the layout
    corners of the tags that entered the frame's pose; image points their detected corners.
    """
    objects, images = [], []
    for r in results:
        rms = r.candidates.rms
        if not len(rms) or (len(rms) > 1 and not rms[1] >= 2.0 * rms[0]):
            continue
        use = np.isin(r.ids, r.candidates.used)
        objects.append(layout.corners(layout.index(r.ids[use])).reshape(-1, 3))
        images.append(r.corners[use].reshape(-1, 2))
    return refine_intrinsics_from_views(objects, images, camera, params=params)
