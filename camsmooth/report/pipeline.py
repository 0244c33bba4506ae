"""``build_report``: the report page for the user's own trajectory, behind ``camsmooth report``.

Steps, each a call into the library: read the input (and a reference, when given);
``fit(input, smooth="auto")``; sample the path at the input's times (``smoothed.tum``) and at
the video rate (``flythrough.json``); evaluate both against the reference (APE and RPE
tables); plot poses and motion over time, the rejected frames marked; render an orbit still
and video (and a follow video through the fly-through when there are scene points); then
``index.html`` (an interactive 3D view, the smoothing in words, the pictures) and
``report.json``.

Everything is shown in one frame: the reference's, when it is aligned (``alignment`` se3 or
sim3, as ``camsmooth eval --align``), else the input's. Times on the page are seconds from the
input's first pose. The folder is written beside and renamed at the end
(:func:`camsmooth.io.atomic.atomic_dir`): a failed report leaves nothing half-written, and a
folder camsmooth did not write is replaced only with ``force``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from camsmooth.errors import CamsmoothError
from camsmooth.parallel import StepClock
from camsmooth.wording import count

__all__ = ["ReportResult", "build_report", "ALIGNMENTS"]

ALIGNMENTS = ("none", "se3", "sim3", "scale")
MAX_REFERENCE_SHOWN = 4000  # reference poses drawn in plots and videos (a 200 Hz one is thinned)


@dataclass(frozen=True)
class ReportResult:
    """Where the report was written, its files (by role), and each step's time (s)."""

    out_dir: Path
    index_html: Path
    files: dict[str, str]
    timings_s: dict[str, float]
    summary: tuple[str, ...]

    def __repr__(self) -> str:  # the page and what it says, not every file
        return f"<ReportResult: {self.index_html}; {'; '.join(self.summary)}>"


@dataclass(frozen=True)
class _Inputs:
    raw: Any  # Trajectory, in the shown frame
    reference: Any | None  # Trajectory on the input's clock, cropped to it, or None
    points: Any | None  # Points, in the shown frame


def _read(input_path: Path, reference: Path | None, points: Path | None, alignment: str,
          read_options: dict[str, Any], reference_options: dict[str, Any]):
    from camsmooth import io as cio

    raw = cio.read(input_path, **read_options)
    ref = cio.read(reference, **reference_options) if reference is not None else None
    pts = None
    if points is not None:
        from camsmooth.preview.sources import load_points

        pts = load_points(points)
    elif raw.points is not None and len(raw.points.xyz):
        from camsmooth.preview.sources import as_points

        pts = as_points(np.array(raw.points.xyz), np.array(raw.points.rgb))
    return raw, ref, pts


def _on_input_clock(ref: Any, raw: Any) -> Any:
    """The reference with times on the input's clock, cropped to its span (and thinned)."""
    shift = ref.time_origin.minus(raw.time_origin)
    t = ref.times + shift
    inside = np.flatnonzero((t >= raw.times[0]) & (t <= raw.times[-1]))
    if len(inside) < 2:
        raise CamsmoothError("the reference does not overlap the input in time")
    step = -(-len(inside) // MAX_REFERENCE_SHOWN)
    sel = ref.select(inside[::step])
    return sel.replace(times=sel.times + shift, time_origin=raw.time_origin)


def build_report(
    input_path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str] = "report-out",
    *,
    reference: str | os.PathLike[str] | None = None,
    points: str | os.PathLike[str] | None = None,
    alignment: str = "none",
    max_diff: float = 0.01,
    fps: float = 30.0,
    size: tuple[int, int] = (960, 540),
    frustum_every: int | None = None,
    video: bool = True,
    workers: int | str = "auto",
    progress: bool = True,
    force: bool = False,
    say: Callable[[str], None] = print,
    read_options: dict[str, Any] | None = None,
    reference_options: dict[str, Any] | None = None,
) -> ReportResult:
    """Write the report page of a trajectory file: its smoothing, errors and previews.

    Write the report of ``input_path`` (any format :func:`camsmooth.read` reads) into
    ``out_dir``; see the module docstring. ``reference``: ground truth to evaluate against
    (``alignment`` one of :data:`ALIGNMENTS`, nearest association within ``max_diff`` s);
    ``points``: a PLY file or COLMAP model to draw (default: the input's own points, a COLMAP
    model's); ``frustum_every``: a camera frustum every k-th input frame in the 3D view
    (default about 40 in all); ``video``: render the orbit (and follow) videos at ``fps`` and
    ``size`` (width, height; even). Raises :class:`CamsmoothError` on a user mistake, before
    writing anything.

    Parameters
    ----------
    input_path : str or os.PathLike
        The trajectory to report on.
    out_dir : str or os.PathLike, default "report-out"
        The report's folder (new, or one camsmooth wrote; else ``force``).
    reference : str or os.PathLike, optional
        A ground-truth trajectory file to evaluate against.
    points : str or os.PathLike, optional
        A PLY file or COLMAP model to draw.
    alignment : {"none", "se3", "sim3", "scale"}, default "none"
        How the input is aligned onto the reference before it is scored and shown.
    max_diff : float, default 0.01
        Seconds; the largest time difference of an associated pair.
    fps : float, default 30.0
        Frames per second of the fly-through and the videos.
    size : (int, int), default (960, 540)
        The videos' and stills' width and height in pixels, both even.
    frustum_every : int, optional
        A frustum every k-th input frame in the 3D view.
    video : bool, default True
        Render the videos (stills and plots are always made).
    workers : int or "auto", default "auto"
        Render processes.
    progress : bool, default True
        Show progress bars (on stderr).
    force : bool, default False
        Replace an ``out_dir`` that camsmooth did not write.
    say : callable, default print
        Called with one line per step (its time).
    read_options, reference_options : dict, optional
        Keyword options of :func:`camsmooth.read` for the input and the reference (a ROS
        bag's ``topic``, ``parent_frame`` and ``child_frame``, say).

    Returns
    -------
    ReportResult
        The ``out_dir``, its ``index_html``, its ``files`` by role (relative names), each
        step's ``timings_s`` and the page's ``summary`` lines.

    Raises
    ------
    CamsmoothError
        A missing input, reference or points file; an unknown ``alignment``; an odd
        ``size``; an ``out_dir`` that is not camsmooth's or whose parent is missing; open3d
        missing; what :func:`camsmooth.read` and :func:`camsmooth.evaluation.evaluate` refuse.

    Examples
    --------
    A report on a synthetic handheld path (skipped here: the stills and videos need
    open3d's offscreen renderer, no GPU, and take seconds to minutes):

    >>> import os, tempfile
    >>> import camsmooth
    >>> from camsmooth.report import build_report
    >>> from camsmooth.synth import make_scene
    >>> folder = tempfile.mkdtemp()
    >>> source = os.path.join(folder, "handheld.tum")
    >>> camsmooth.write(make_scene("handheld", duration=2.0, n_points=10).trajectory, source)
    >>> result = build_report(source, os.path.join(folder, "report"), video=False,
    ...                       say=lambda line: None)  # doctest: +SKIP
    >>> result.index_html.name, result.files["smoothed"]  # doctest: +SKIP
    ('index.html', 'smoothed.tum')

    Mistakes are found before anything is written:

    >>> build_report(source, os.path.join(folder, "report"), size=(961, 540))
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: `size` must be even for H.264, got 961x540
    >>> sorted(os.listdir(folder))
    ['handheld.tum']
    """
    from camsmooth.io.atomic import atomic_dir, check_dir_target

    out = Path(out_dir)
    src, ref_path = Path(input_path), Path(reference) if reference is not None else None
    for p in (src, ref_path, Path(points) if points is not None else None):
        if p is not None and not p.exists():
            raise CamsmoothError(f"{p}: no such file or folder")
    if alignment not in ALIGNMENTS:
        raise CamsmoothError(f"unknown `alignment` {alignment!r}; one of {', '.join(ALIGNMENTS)}")
    w, h = size
    if w % 2 or h % 2:
        raise CamsmoothError(f"`size` must be even for H.264, got {w}x{h}")
    if frustum_every is not None and frustum_every < 1:
        raise CamsmoothError(f"`frustum_every` must be at least 1, got {frustum_every}")
    check_dir_target(str(out), force)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise CamsmoothError(f"{out}: folder {parent} does not exist")
    from camsmooth.preview.renderer import import_open3d

    import_open3d()  # fail early, with the package list, when previews cannot render
    clock = StepClock(say)
    timings, step = clock.timings, clock.step

    raw, ref_full, pts = _read(src, ref_path, Path(points) if points is not None else None, alignment,
                               read_options or {}, reference_options or {})
    say(f"camsmooth report: {src} ({count(len(raw), 'pose')})" + (f" against {ref_path}" if ref_path else ""))
    step("read")
    from camsmooth import fit

    path = fit(raw, smooth="auto")
    inside = (raw.times >= path.t_start) & (raw.times <= path.t_end)
    smoothed = path.sample(raw.times[inside])
    fly = path.sample(fps=fps)
    step("fit")
    reports: dict[str, Any] = {}
    al = None
    if ref_full is not None:
        from camsmooth.evaluation import evaluate

        kw = dict(association="nearest", max_diff=max_diff, alignment=alignment)
        reports["raw input"] = evaluate(raw, ref_full, **kw)
        reports["camsmooth"] = evaluate(smoothed, ref_full, **kw)
        al = reports["raw input"].alignment  # one frame for every picture: the raw input's fit
        step("evaluate")
    shown_raw, shown_smoothed, shown_fly = (
        (al.apply_to(t) for t in (raw, smoothed, fly)) if al is not None else (raw, smoothed, fly))
    shown_ref = _on_input_clock(ref_full, raw) if ref_full is not None else None
    if pts is not None and al is not None:
        from camsmooth.preview.renderer import Points

        q = al.scale * pts.xyz @ al.rotation.T + al.translation
        pts = Points(q, pts.rgb)
    data = _Inputs(shown_raw, shown_ref, pts)
    smoothing = path.report.smoothing if path.report is not None else None
    rejected_idx = np.asarray(smoothing.rejected_frames if smoothing is not None else [], dtype=int)
    rejected_idx = rejected_idx[(rejected_idx >= 0) & (rejected_idx < len(raw))]

    with atomic_dir(out, force=force) as tmp:
        from camsmooth import io as cio
        from camsmooth.report.sections import write_page, write_pictures

        cio.write(smoothed, tmp / "smoothed.tum")
        cio.write(fly, tmp / "flythrough.json")
        files = {"index": "index.html", "smoothed": "smoothed.tum", "flythrough": "flythrough.json",
                 "report": "report.json"}
        shown_path = path if al is None else None  # plots sample a path in the input's frame only
        rejected = data.raw.select(rejected_idx) if len(rejected_idx) else None
        files.update(write_pictures(tmp, data, shown_smoothed, shown_fly, shown_path, reports, rejected,
                                    size=size, fps=fps, video=video, workers=workers,
                                    progress=progress, step=step))
        summary = write_page(tmp, src.name, data, shown_smoothed, shown_fly, path, reports, files,
                             frustum_every=frustum_every, timings=timings)
        clock.finish()
        doc = {"input": str(src), "reference": str(ref_path) if ref_path else None,
               "alignment": alignment, "poses": len(raw), "keys": len(path.keys),
               "fit": path.report.to_dict() if path.report is not None else None,
               "reports": {k: r.to_dict() for k, r in reports.items()},
               "files": files, "timings_s": timings}
        (tmp / "report.json").write_text(json.dumps(doc, indent=2, default=float) + "\n")
    return ReportResult(out, out / "index.html", files, timings, tuple(summary))
