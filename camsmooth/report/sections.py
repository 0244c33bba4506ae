"""The report's pictures and page: what :func:`camsmooth.report.build_report` writes.

:func:`write_pictures` renders the plots (poses and motion over time, errors when there is a
reference) and the previews (an orbit still and video, a follow video when there are scene
points); :func:`write_page` puts them on ``index.html`` with the 3D view, the smoothing in
words and the error tables. File names are relative to the report folder; units are metres,
degrees and seconds (from the input's first pose).
"""

from __future__ import annotations

import html
from collections.abc import Callable
from pathlib import Path
from typing import Any

from camsmooth.report import page as pg

__all__ = ["write_pictures", "write_page", "viewer_layers", "error_rows", "ERROR_COLUMNS"]

FRUSTA_SHOWN = 40  # camera frusta per layer in the 3D view by default

#: (heading, Report.to_dict() path) of the error table's columns
ERROR_COLUMNS = (
    ("trajectory", None),
    ("poses", ("matched",)),
    ("APE transl. RMSE (m)", ("ape", "translation", "rmse")),
    ("APE rot. RMSE (deg)", ("ape", "rotation", "rmse")),
    ("RPE transl. RMSE (m)", ("rpe", "translation", "rmse")),
    ("RPE rot. RMSE (deg)", ("rpe", "rotation", "rmse")),
)


def error_rows(reports: dict[str, Any]) -> list[list[Any]]:
    """One row per report (label first) with the :data:`ERROR_COLUMNS`."""
    rows = []
    for label, rep in reports.items():
        d = rep.to_dict()
        row: list[Any] = [label]
        for _, keys in ERROR_COLUMNS[1:]:
            v: Any = d
            for k in keys:
                v = v.get(k) if isinstance(v, dict) else None
            row.append(v)
        rows.append(row)
    return rows


def write_pictures(out: Path, data: Any, smoothed: Any, fly: Any, path: Any, reports: dict[str, Any],
                   rejected: Any, *, size: tuple[int, int], fps: float, video: bool,
                   workers: int | str, progress: bool, step: Callable[[str], None]) -> dict[str, str]:
    """The plots and previews; returns the files written by role. ``path``: the fitted path
    when the pictures are in its own frame (its analytic motion is plotted), else None (the
    smoothed samples are)."""
    from camsmooth.evaluation.plots import plot_errors, plot_motion, plot_poses
    from camsmooth.preview import preview

    est = path if path is not None else smoothed
    # the legend's words are the page's and the previews' (same colours: plots.STYLES)
    motions = {"raw input": data.raw, **({"reference": data.reference} if data.reference is not None else {}),
               "camsmooth path": est}
    plot_poses(motions, out / "poses.png", rejected=rejected,
               title="position and orientation over time")
    files = {"poses_plot": "poses.png"}
    if len(data.raw) >= 4:
        plot_motion(motions, out / "motion.png", log_scale=True,
                    title="angular speed, angular acceleration and speed (log scale)")
        files["motion_plot"] = "motion.png"
    for label, name in (("camsmooth", "errors.png"), ("raw input", "errors_raw.png")):
        if label in reports:
            plot_errors(reports[label], out / name, title=f"{label} against the reference")
            files[f"{'raw_' if 'raw' in label else ''}error_plot"] = name
    step("plots")
    w, h = size
    common = dict(reference=data.reference, raw=data.raw, frame="paths", width=w, height=h,
                  workers=workers, progress=progress, points=data.points,
                  labels={"estimate": "camsmooth path", "reference": "reference", "raw": "raw input"})
    preview(smoothed, out / "orbit.png", **common, frustum_every=0, title="")
    files["orbit_still"] = "orbit.png"
    if video:
        preview(fly, out / "orbit.mp4", **common, frustum_every=0, fps=fps, frames=120, title="")
        files["orbit_video"] = "orbit.mp4"
        if data.points is not None:
            from camsmooth.preview.renderer import Points
            from camsmooth.preview.scene import muted_colors

            grey = Points(data.points.xyz, muted_colors(data.points.rgb))
            preview(fly, out / "follow.mp4", points=grey, view="follow", width=w, height=h, fps=fps,
                    workers=workers, progress=progress, title="")
            files["follow_video"] = "follow.mp4"
    step("previews")
    return files


def viewer_layers(raw: Any, smoothed: Any, fly: Any, reference: Any | None,
                  frustum_every: int | None) -> list[Any]:
    """The 3D view's layers: raw (dots and frusta at every k-th frame), the camsmooth path
    (frusta at the same frames), the reference (dashed) and the fly-through."""
    from camsmooth.report.viewer import ViewLayer

    k = frustum_every or max(1, len(raw) // FRUSTA_SHOWN)
    layers = [ViewLayer("raw input", "raw", raw.times, raw.positions, raw.matrices()[::k], dots=True),
              ViewLayer("camsmooth path", "estimate", smoothed.times, smoothed.positions,
                        smoothed.matrices()[::k])]
    if reference is not None:
        layers.append(ViewLayer("reference", "reference", reference.times, reference.positions, dash=True))
    layers.append(ViewLayer("fly-through", "flythrough", fly.times, fly.positions))
    return layers


def write_page(out: Path, name: str, data: Any, smoothed: Any, fly: Any, path: Any,
               reports: dict[str, Any], files: dict[str, str], *, frustum_every: int | None,
               timings: dict[str, float]) -> list[str]:
    """``index.html`` of the report; returns the smoothing sentences (for the command's output)."""
    from camsmooth.preview.views import guess_up
    from camsmooth.report.viewer import viewer_html
    from camsmooth.report.words import fit_sentences

    sentences = fit_sentences(path.report)
    roles = ["raw", "estimate", "reference", "flythrough", "marker"]
    if data.reference is None:
        roles.remove("reference")
    span = f"{smoothed.times[-1] - smoothed.times[0]:.1f} s"
    parts = [
        f"<h1>camsmooth report: {html.escape(name)}</h1>",
        f"<p>{len(data.raw)} poses over {span}, smoothed by <code>fit(input, smooth=\"auto\")</code>"
        + (" and compared with a reference" if data.reference is not None else "") + ".</p>",
        pg.legend(roles),
        "<h2>In 3D</h2>",
        '<p class="caption">Drag to turn, scroll to zoom; click a name in the plot\'s legend to hide '
        "or show it; the slider moves a marker along every path to the same time.</p>",
        viewer_html(viewer_layers(data.raw, smoothed, fly, data.reference, frustum_every),
                    up=guess_up(data.raw.matrices())),
        "<h2>What the smoothing did</h2>",
        '<ul class="words">' + "".join(f"<li>{html.escape(s)}</li>" for s in sentences) + "</ul>",
    ]
    if reports:
        parts += ["<h2>Errors against the reference</h2>",
                  pg.table([h for h, _ in ERROR_COLUMNS], error_rows(reports)),
                  '<p class="caption">APE after the alignment asked for; RPE one frame apart. Full '
                  'numbers in <a href="report.json">report.json</a>.</p>']
    parts += ["<h2>Position and orientation over time</h2>",
              pg.figure("poses.png", "position and orientation over time",
                        "The raw input (blue dots), the camsmooth path (orange) and the reference "
                        "(green dashes, when given); red crosses mark the frames the fit rejected as "
                        "outliers.")]
    if "motion_plot" in files:
        parts.append(pg.figure("motion.png", "angular speed, angular acceleration and speed",
                               "Divided differences of the raw frames against the path's own "
                               "derivatives: the noise the smoothing took out, on a log scale."))
    for key, alt in (("error_plot", "camsmooth APE over time"), ("raw_error_plot", "raw APE over time")):
        if key in files:
            parts.append(pg.figure(files[key], alt))
    parts += ["<h2>Previews</h2>", pg.figure("orbit.png", "the paths from above and beside")]
    if "orbit_video" in files:
        parts.append(pg.video("orbit.mp4", "orbit.png"))
    if "follow_video" in files:
        parts += ["<p>Through the fly-through's own cameras (scene points in grey):</p>",
                  pg.video("follow.mp4")]
    parts += ["<h2>Files</h2><ul>",
              '<li><a href="smoothed.tum">smoothed.tum</a>: the camsmooth path at the input\'s times</li>',
              '<li><a href="flythrough.json">flythrough.json</a>: the fly-through at the video rate</li>',
              '<li><a href="report.json">report.json</a>: every number on this page</li></ul>',
              '<p style="color:#888">Timings: '
              + html.escape(", ".join(f"{k} {v:.1f} s" for k, v in timings.items())) + ".</p>"]
    (out / "index.html").write_text(pg.shell(f"camsmooth report: {name}", "\n".join(parts), with_3d=True),
                                    encoding="utf-8")
    return sentences
