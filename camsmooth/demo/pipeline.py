"""The demo's steps, each a call into the library:

1. :func:`synthesise`: a scene with ground truth (:mod:`camsmooth.synth`) and noisy
   observations (:mod:`camsmooth.synth.noise`), written as a scene folder;
2. :func:`fit_and_sample`: the noisy poses fitted and smoothed (``fit(noisy, smooth="auto")``),
   sampled at the ground truth's times and as a fly-through at the video rate;
3. :func:`evaluate_both`: raw and smoothed against the ground truth (:mod:`camsmooth.evaluation`);
4. :func:`plot_all`: motion and errors over time (:mod:`camsmooth.evaluation.plots`);
5. :func:`render_videos` and :func:`render_stills`: an orbit preview, a follow-cam fly-through
   and stills (:mod:`camsmooth.preview`);
6. :func:`camsmooth.demo.stills.real_sample`: the main job on the embedded COLMAP sample;
7. ``index.html`` (:mod:`camsmooth.demo.page`) and ``report.json``.

:func:`run_demo` runs them in order. The output folder is built in a temporary folder beside
it and renamed at the end, so a failed demo leaves nothing half-written; an existing folder is
replaced only when every file in it is one camsmooth wrote and that has not changed since
(:mod:`camsmooth.io.ownership`; its :data:`MARKER_FILE` alone proves nothing).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from camsmooth.errors import CamsmoothError
from camsmooth.parallel import StepClock

if TYPE_CHECKING:
    from camsmooth.curves.path import PosePath
    from camsmooth.evaluation import Report
    from camsmooth.synth.noise import NoiseModel, NoisyTrajectory
    from camsmooth.synth.scenes import Scene
    from camsmooth.trajectory import Trajectory

__all__ = ["DemoResult", "MetricsRow", "run_demo", "MARKER_FILE"]

MARKER_FILE = ".camsmooth-demo"  # identifies a folder the demo wrote (safe to replace)

# The demo's observation errors: a degree and 2 cm of noise, a few 10 deg / 20 cm outliers,
# quaternion sign flips, dropped frames and 2 ms of clock jitter.
NOISE = dict(rotation_deg=1.0, position_m=0.02, outlier_fraction=0.02, outlier_rotation_deg=10.0,
             outlier_position_m=0.2, sign_flip_fraction=0.2, drop_fraction=0.05, time_jitter_s=0.002)


@dataclass(frozen=True)
class MetricsRow:
    """One row of the demo's error table: a trajectory against the ground truth (RMSE of APE
    and RPE, one frame apart; translation in m, rotation in deg) and its own smoothness (RMS of
    divided differences, deg/s² and deg/s³). ``None``: not measured (the truth's own row)."""

    trajectory: str
    matched: int | None
    ape_translation_rmse_m: float | None
    ape_rotation_rmse_deg: float | None
    rpe_translation_rmse_m: float | None
    rpe_rotation_rmse_deg: float | None
    angular_acceleration_rms_deg_s2: float | None
    angular_jerk_rms_deg_s3: float | None


@dataclass(frozen=True)
class DemoResult:
    """Where the demo wrote its results and what it measured (``metrics`` as in report.json)."""

    out_dir: Path
    index_html: Path
    files: dict[str, str]
    rows: tuple[MetricsRow, ...]
    metrics: dict[str, Any]
    timings_s: dict[str, float]
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __repr__(self) -> str:  # the page, not the metrics
        return f"<DemoResult: {self.index_html}, {len(self.rows)} trajectories compared>"


@dataclass(frozen=True)
class Synthesised:
    """The scene, its noisy observations and the noise model that made them."""

    scene: Scene
    observations: NoisyTrajectory
    noise: NoiseModel

    @property
    def truth(self) -> Trajectory:
        return self.scene.trajectory

    @property
    def noisy(self) -> Trajectory:
        return self.observations.trajectory


@dataclass(frozen=True)
class Fitted:
    """The smoothed path, how it was fitted, and its samples: at the truth's times and the
    fly-through at the video rate."""

    path: PosePath
    how: str
    at_truth: Trajectory
    flythrough: Trajectory


def check_target(out: Path) -> None:
    """Refuse an output that is a file, a folder the demo did not write, or has no parent."""
    if out.exists():
        if not out.is_dir():
            raise CamsmoothError(f"{out}: exists and is not a folder")
        from camsmooth.io.ownership import foreign_entry

        # every file camsmooth's and unchanged: its marker alone proves nothing (a user's file
        # added to an earlier demo is the user's)
        if foreign_entry(out) is not None:
            raise CamsmoothError(
                f"{out}: folder exists and was not written by 'camsmooth demo'; "
                "choose another -o or remove it"
            )
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise CamsmoothError(f"{out}: folder {parent} does not exist")


def synthesise(into: Path, scene: str, *, fps: float, duration_s: float, seed: int,
               n_points: int) -> Synthesised:
    """Ground truth and noisy observations (:data:`NOISE`), written as the folder ``into``."""
    from camsmooth.synth.folder import write_scene_dir
    from camsmooth.synth.noise import NoiseModel, apply_noise
    from camsmooth.synth.scenes import make_scene

    sc = make_scene(scene, fps=fps, duration=duration_s, seed=seed, n_points=n_points)
    model = NoiseModel(**NOISE)
    observations = apply_noise(sc.trajectory, model, seed=seed, pivots=sc.targets)
    write_scene_dir(into, sc, observations, colmap=True)
    return Synthesised(sc, observations, model)


def fit_and_sample(out: Path, data: Synthesised, fps: float) -> Fitted:
    """``fit(noisy, smooth="auto")``, sampled at the truth's times inside the path
    (``smoothed.tum``) and at ``fps`` (``flythrough.json``)."""
    from camsmooth import io as cio
    from camsmooth.fitting.interpolate import fit

    path = fit(data.noisy, smooth="auto")
    gt = data.truth
    inside = (gt.times >= path.t_start) & (gt.times <= path.t_end)
    fitted = Fitted(path, 'fit(noisy, smooth="auto")', path.sample(gt.times[inside]), path.sample(fps=fps))
    cio.write(fitted.at_truth, out / "smoothed.tum")
    cio.write(fitted.flythrough, out / "flythrough.json")
    return fitted


def evaluate_both(data: Synthesised, fitted: Fitted) -> dict[str, Report]:
    """The raw input and the smoothed path against the ground truth, by label."""
    from camsmooth.evaluation import evaluate

    return {
        "raw (noisy input)": evaluate(data.noisy, data.truth, association="nearest", max_diff=0.01),
        "camsmooth": evaluate(fitted.at_truth, data.truth, association="nearest", max_diff=1e-6),
    }


def metrics_rows(reports: dict[str, Report]) -> list[MetricsRow]:
    """One row per report, and the ground truth's own smoothness for scale: from the last
    report, whose estimate was sampled at the truth's own times (the raw input's jittered
    times would add jerk to the truth's divided differences)."""
    rows = []
    for label, rep in reports.items():
        d = rep.to_dict()
        sm = d.get("smoothness", {}).get("estimate", {})
        rows.append(MetricsRow(
            label, d["matched"],
            d["ape"]["translation"]["rmse"], d["ape"]["rotation"]["rmse"],
            d["rpe"]["translation"]["rmse"], d["rpe"]["rotation"]["rmse"],
            sm.get("angular_acceleration_rms_deg_s2"), sm.get("angular_jerk_rms_deg_s3"),
        ))
    ref = list(reports.values())[-1].to_dict().get("smoothness", {}).get("reference")
    if ref:
        rows.append(MetricsRow("ground truth", ref.get("samples"), None, None, None, None,
                               ref.get("angular_acceleration_rms_deg_s2"),
                               ref.get("angular_jerk_rms_deg_s3")))
    return rows


def plot_all(out: Path, scene: str, data: Synthesised, fitted: Fitted, reports: dict[str, Report]) -> None:
    """Motion over time (with the C2 curve through the same keys, and with the raw input on a
    log scale) and the errors of both over time."""
    from camsmooth.evaluation.plots import plot_errors, plot_motion
    from camsmooth.fitting.interpolate import fit

    gt, path = data.truth, fitted.path
    # the C2 curve through the same smoothed keys, to show what continuous acceleration looks like
    c2 = fit(path.keys, curve="c2")
    # the C2 curve thin and dotted on top of the thick C1 line: where they agree both show
    c2_style = {"C2 curve, same keys": dict(color="#5b2a86", lw=1.0, ls=(0, (1.5, 1.5)), zorder=4)}
    plot_motion({"reference": gt, "estimate": path, "C2 curve, same keys": c2}, out / "motion.png",
                title=f"{scene}: motion of the camsmooth path (C1 and C2) and the ground truth",
                styles=c2_style)
    plot_motion({"raw": data.noisy, "reference": gt, "estimate": path}, out / "motion_raw.png",
                title=f"{scene}: raw input, ground truth and camsmooth path (log scale)", log_scale=True)
    plot_errors(reports["camsmooth"], out / "errors.png",
                title=f"{scene}: camsmooth path against ground truth")
    plot_errors(reports["raw (noisy input)"], out / "errors_raw.png",
                title=f"{scene}: raw input against ground truth")


@dataclass(frozen=True)
class Render:
    """What every preview of the demo shares: the scene's points, size and workers."""

    points: Any
    width: int
    height: int
    workers: int | str
    progress: bool

    def grey_points(self) -> Any:
        """The points in greys, as every picture with paths draws them: through the
        fly-through's cameras no path is drawn, but the page's legend still holds."""
        from camsmooth.preview.renderer import Points
        from camsmooth.preview.scene import muted_colors

        return Points(self.points.xyz, muted_colors(self.points.rgb))

    def common(self, **changes: Any) -> dict[str, Any]:
        base = dict(points=self.points, width=self.width, height=self.height, workers=self.workers,
                    progress=self.progress)
        return {**base, **changes}


def _against_truth(data: Synthesised) -> dict[str, Any]:
    """The paths drawn with the fly-through: no frustums but the moving one (at scene scale
    they hide the paths)."""
    return dict(reference=data.truth, raw=data.noisy, frustum_every=0, frame="paths",
                labels={"estimate": "camsmooth path", "reference": "ground truth"})


def render_videos(out: Path, data: Synthesised, fitted: Fitted, render: Render, *, fps: float,
                  orbit_frames: int, step: Callable[[str], None]) -> None:
    """``orbit.mp4`` against the truth and the raw input, ``follow.mp4`` through the path's
    cameras. The videos come first, so that their worker processes can be forked (see
    :mod:`camsmooth.preview.frames`), then the stills in this process."""
    from camsmooth.preview import preview

    preview(fitted.flythrough, out / "orbit.mp4", **_against_truth(data), **render.common(),
            frames=orbit_frames, fps=fps, title="orbit: camsmooth vs ground truth")
    step("orbit video")
    preview(fitted.flythrough, out / "follow.mp4", **render.common(points=render.grey_points()),
            view="follow", fps=fps, title="follow: the smoothed fly-through")
    step("follow video")


def render_stills(out: Path, data: Synthesised, fitted: Fitted, render: Render) -> tuple[float, float]:
    """The orbit still, a contact sheet, the follow still and the close-up; returns the
    close-up's stretch (seconds from the start of the path)."""
    from camsmooth.demo.stills import closeup
    from camsmooth.preview import preview

    fly, ren = fitted.flythrough, _against_truth(data)
    preview(fly, out / "orbit.png", **ren, **render.common(), title="camsmooth demo")
    half = render.common(width=render.width // 2, height=render.height // 2)
    preview(fly, out / "sheet.png", **ren, **half, sheet="3x2", title="")
    preview(fly, out / "follow.png", **render.common(points=render.grey_points()), view="follow",
            title="follow")
    return closeup(fitted.path, data.noisy, data.truth, out / "closeup.png", render)


def viewer_layers(data: Synthesised, fitted: Fitted) -> list[Any]:
    """The page's 3D view: the raw input, the camsmooth path at the truth's times (frusta at
    the same frames, about 40), the ground truth and the fly-through."""
    from camsmooth.report.sections import viewer_layers as layers

    return layers(data.noisy, fitted.at_truth, fitted.flythrough, data.truth, None)


FILES = {
    "index": "index.html",
    "orbit_video": "orbit.mp4",
    "follow_video": "follow.mp4",
    "orbit_still": "orbit.png",
    "closeup": "closeup.png",
    "follow_still": "follow.png",
    "contact_sheet": "sheet.png",
    "motion_plot": "motion.png",
    "motion_raw_plot": "motion_raw.png",
    "error_plot": "errors.png",
    "raw_error_plot": "errors_raw.png",
    "smoothed": "smoothed.tum",
    "flythrough": "flythrough.json",
    "scene": "scene/",
    "report": "report.json",
}


def run_demo(
    out_dir: str | os.PathLike[str] = "demo-out",
    *,
    scene: str = "orbit",
    seed: int = 0,
    duration_s: float = 8.0,
    fps: float = 30.0,
    size: tuple[int, int] = (960, 540),
    orbit_frames: int = 150,
    n_points: int = 30000,
    workers: int | str = "auto",
    progress: bool = True,
    say: Callable[[str], None] = print,
) -> DemoResult:
    """Run the demo into ``out_dir`` (see the module docstring); returns what it wrote.

    ``scene``: a :mod:`camsmooth.synth` scene name; ``duration_s`` seconds of motion at
    ``fps``; videos at ``size`` (width, height; even numbers) pixels; ``say`` prints each
    step's time.

    Parameters
    ----------
    out_dir : str or os.PathLike, default "demo-out"
        The demo's folder (new, or an earlier demo's, unchanged).
    scene : str, default "orbit"
        One of :data:`camsmooth.synth.SCENES`.
    seed : int, default 0
        Seed of the scene and its noise.
    duration_s : float, default 8.0
        Seconds of motion.
    fps : float, default 30.0
        Frames per second of the scene and the videos.
    size : (int, int), default (960, 540)
        The videos' width and height in pixels, both even.
    orbit_frames : int, default 150
        Frames of the orbit video.
    n_points : int, default 30000
        Scene points.
    workers : int or "auto", default "auto"
        Render processes.
    progress : bool, default True
        Show progress bars (on stderr).
    say : callable, default print
        Called with one line per step (its time).

    Returns
    -------
    DemoResult
        The ``out_dir``, its ``index_html``, its ``files`` by role, the error table's
        ``rows`` (:class:`MetricsRow`: metres and degrees), the ``metrics`` of
        ``report.json``, each step's ``timings_s`` and ``notes``.

    Raises
    ------
    CamsmoothError
        An ``out_dir`` that is a file or holds files camsmooth did not write; an odd
        ``size``; open3d missing; an unknown ``scene``.

    Examples
    --------
    A short demo (skipped here: it renders videos with open3d's offscreen renderer, no GPU,
    for a minute or more):

    >>> import os, tempfile
    >>> from camsmooth.demo import run_demo
    >>> folder = tempfile.mkdtemp()
    >>> result = run_demo(os.path.join(folder, "demo"), duration_s=2.0, size=(480, 270),
    ...                   say=lambda line: None)  # doctest: +SKIP
    >>> result.index_html.name, [row.trajectory for row in result.rows]  # doctest: +SKIP
    ('index.html', [...])

    Mistakes are found before anything is written:

    >>> run_demo(os.path.join(folder, "demo"), size=(961, 540))
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: demo video size must be even, got 961x540
    >>> os.listdir(folder)
    []
    """
    from camsmooth.demo.page import render_page
    from camsmooth.demo.stills import real_sample
    from camsmooth.io.atomic import atomic_dir
    from camsmooth.preview.renderer import import_open3d
    from camsmooth.preview.sources import as_points

    out = Path(out_dir)
    check_target(out)
    w, h = size
    if w % 2 or h % 2:
        raise CamsmoothError(f"demo video size must be even, got {w}x{h}")
    import_open3d()  # fail early, with the package list, when previews cannot render
    notes: list[str] = []
    clock = StepClock(say)
    timings, step = clock.timings, clock.step

    with atomic_dir(out, force=True) as tmp:  # ownership checked above by its own marker
        (tmp / MARKER_FILE).write_text("written by camsmooth demo; safe to replace\n")
        say(f"camsmooth demo: scene '{scene}', {duration_s:g} s at {fps:g} fps, seed {seed}")
        data = synthesise(tmp / "scene", scene, fps=fps, duration_s=duration_s, seed=seed, n_points=n_points)
        step("synthesise")
        fitted = fit_and_sample(tmp, data, fps)
        step("fit")
        reports = evaluate_both(data, fitted)
        rows = metrics_rows(reports)
        step("evaluate")
        plot_all(tmp, scene, data, fitted, reports)
        step("plots")
        render = Render(as_points(data.scene.points, data.scene.colors), w, h, workers, progress)
        render_videos(tmp, data, fitted, render, fps=fps, orbit_frames=orbit_frames, step=step)
        closeup_s = render_stills(tmp, data, fitted, render)
        step("stills")
        real = real_sample(tmp / "splatam", render, notes)
        if real is not None:
            step("real sample")
        files = {**FILES, **(real.files if real is not None else {})}
        clock.finish()
        metrics = {
            "scene": scene,
            "seed": seed,
            "duration_s": duration_s,
            "fps": fps,
            "fit": fitted.how,
            "keys": len(fitted.path.keys),
            "noisy_poses": len(data.noisy),
            "noise": data.noise.to_dict(),
            "counts": data.observations.summary(),
            "rows": [asdict(r) for r in rows],
            "closeup_s": closeup_s,
        }
        report = {"metrics": metrics, "timings_s": timings, "files": files, "notes": notes,
                  "reports": {k: r.to_dict() for k, r in reports.items()}}
        (tmp / "report.json").write_text(json.dumps(report, indent=2, default=float) + "\n")
        page = render_page(metrics, rows, timings, notes, real, viewer_layers(data, fitted))
        (tmp / "index.html").write_text(page, encoding="utf-8")
    return DemoResult(out, out / "index.html", files, tuple(rows), metrics, timings, tuple(notes))
