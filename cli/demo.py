"""The demo pipeline behind ``camsmooth demo``: the whole product on one synthetic scene.

Steps, each a call into the library:

1. synthesise a scene with ground truth (:mod:`camsmooth.synth`) and noisy observations
   (:mod:`camsmooth.synth.noise`), written as a scene folder (:mod:`camsmooth.synth.folder`);
2. fit and smooth the noisy poses (:func:`camsmooth.fit` with ``smooth="auto"``; where the
   smoothing module is not available, a plain fit through every k-th pose, said so);
3. sample the path at the ground truth's times and as a fly-through at the video rate;
4. evaluate raw and smoothed against the ground truth (:mod:`camsmooth.evaluation`);
5. plot motion and errors over time (:mod:`camsmooth.evaluation.plots`);
6. render an orbit preview and a follow-cam fly-through (:mod:`camsmooth.preview`);
7. write ``index.html`` that shows it all, and ``report.json``.

The output folder is built in a temporary folder beside it and renamed at the end, so a
failed demo leaves nothing half-written; an existing folder is replaced only when it holds
an earlier demo.
"""

from __future__ import annotations

import html
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from camsmooth.errors import CamsmoothError

__all__ = ["DemoResult", "run_demo", "MARKER_FILE"]

MARKER_FILE = ".camsmooth-demo"  # identifies a folder this function wrote (safe to replace)


@dataclass(frozen=True)
class DemoResult:
    """Where the demo wrote its results and what it measured."""

    out_dir: Path
    index_html: Path
    files: dict[str, str]
    metrics: dict[str, Any]
    timings_s: dict[str, float]
    notes: tuple[str, ...] = field(default_factory=tuple)


def _check_target(out: Path) -> None:
    if out.exists():
        if not out.is_dir():
            raise CamsmoothError(f"{out}: exists and is not a folder")
        if any(out.iterdir()) and not (out / MARKER_FILE).exists():
            raise CamsmoothError(
                f"{out}: folder exists and was not written by 'camsmooth demo'; "
                "choose another -o or remove it"
            )
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise CamsmoothError(f"{out}: folder {parent} does not exist")


def _metrics_rows(reports: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for label, rep in reports.items():
        d = rep.to_dict()
        sm = d.get("smoothness", {}).get("estimate", {})
        rows.append(
            {
                "trajectory": label,
                "matched": d["matched"],
                "ape_translation_rmse_m": d["ape"]["translation"]["rmse"],
                "ape_rotation_rmse_deg": d["ape"]["rotation"]["rmse"],
                "rpe_translation_rmse_m": d["rpe"]["translation"]["rmse"],
                "rpe_rotation_rmse_deg": d["rpe"]["rotation"]["rmse"],
                "angular_acceleration_rms_deg_s2": sm.get("angular_acceleration_rms_deg_s2"),
                "angular_jerk_rms_deg_s3": sm.get("angular_jerk_rms_deg_s3"),
            }
        )
    # the ground truth's own smoothness, for scale: from the last report, whose estimate was
    # sampled at the ground truth's own times (the raw input's jittered times would add
    # jerk to the truth's divided differences)
    ref = list(reports.values())[-1].to_dict().get("smoothness", {}).get("reference")
    if ref:
        rows.append(
            {
                "trajectory": "ground truth",
                "matched": ref.get("samples"),
                "ape_translation_rmse_m": None,
                "ape_rotation_rmse_deg": None,
                "rpe_translation_rmse_m": None,
                "rpe_rotation_rmse_deg": None,
                "angular_acceleration_rms_deg_s2": ref.get("angular_acceleration_rms_deg_s2"),
                "angular_jerk_rms_deg_s3": ref.get("angular_jerk_rms_deg_s3"),
            }
        )
    return rows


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
    ``fps``; videos at ``size`` (width, height; even numbers) pixels.
    """
    from camsmooth import io as cio
    from camsmooth.evaluation.metrics import evaluate
    from camsmooth.evaluation.plots import plot_errors, plot_motion
    from camsmooth.fitting.interpolate import fit
    from camsmooth.io.atomic import atomic_dir
    from camsmooth.preview import preview
    from camsmooth.preview.renderer import import_open3d
    from camsmooth.preview.sources import as_points
    from camsmooth.synth.folder import write_scene_dir
    from camsmooth.synth.noise import NoiseModel, apply_noise
    from camsmooth.synth.scenes import make_scene

    out = Path(out_dir)
    _check_target(out)
    w, h = size
    if w % 2 or h % 2:
        raise CamsmoothError(f"demo video size must be even, got {w}x{h}")
    import_open3d()  # fail early, with the package list, when previews cannot render
    timings: dict[str, float] = {}
    notes: list[str] = []
    started = time.perf_counter()

    def step(name: str, t0: float) -> None:
        timings[name] = round(time.perf_counter() - t0, 3)
        say(f"  {name:<12} {timings[name]:6.1f} s")

    with atomic_dir(out, force=True) as tmp:  # ownership checked above by its own marker
        (tmp / MARKER_FILE).write_text("written by camsmooth demo; safe to replace\n")
        say(f"camsmooth demo: scene '{scene}', {duration_s:g} s at {fps:g} fps, seed {seed}")
        # 1. ground truth and noisy observations
        t0 = time.perf_counter()
        sc = make_scene(scene, fps=fps, duration=duration_s, seed=seed, n_points=n_points)
        gt = sc.trajectory
        model = NoiseModel(
            rotation_deg=1.0,
            position_m=0.02,
            outlier_fraction=0.02,
            outlier_rotation_deg=10.0,
            outlier_position_m=0.2,
            sign_flip_fraction=0.2,
            drop_fraction=0.05,
            time_jitter_s=0.002,
        )
        noisy_obs = apply_noise(gt, model, seed=seed, pivots=sc.targets)
        noisy = noisy_obs.trajectory
        write_scene_dir(tmp / "scene", sc, noisy_obs, colmap=True)
        step("synthesise", t0)
        # 2-3. fit, smooth, sample
        t0 = time.perf_counter()
        path, how = fit(noisy, smooth="auto"), 'fit(noisy, smooth="auto")'
        inside = (gt.times >= path.t_start) & (gt.times <= path.t_end)
        at_gt = path.sample(gt.times[inside])
        fly = path.sample(fps=fps)
        cio.write(at_gt, tmp / "smoothed.tum")
        cio.write(fly, tmp / "flythrough.json")
        step("fit", t0)
        # 4. evaluate
        t0 = time.perf_counter()
        reports = {
            "raw (noisy input)": evaluate(noisy, gt, association="nearest", max_diff=0.01),
            "camsmooth": evaluate(at_gt, gt, association="nearest", max_diff=1e-6),
        }
        rows = _metrics_rows(reports)
        step("evaluate", t0)
        # 5. plots
        t0 = time.perf_counter()
        # the C2 curve through the same smoothed keys, to show what continuous acceleration looks like
        c2 = fit(path.keys, curve="c2")
        plot_motion(
            {"reference": gt, "estimate": path, "C2 curve, same keys": c2},
            tmp / "motion.png",
            title=f"{scene}: motion of the camsmooth path (C1 and C2) and the ground truth",
        )
        plot_motion(
            {"raw": noisy, "reference": gt, "estimate": path},
            tmp / "motion_raw.png",
            title=f"{scene}: raw input, ground truth and camsmooth path (log scale)",
            log_scale=True,
        )
        plot_errors(
            reports["camsmooth"], tmp / "errors.png", title=f"{scene}: camsmooth path against ground truth"
        )
        plot_errors(
            reports["raw (noisy input)"],
            tmp / "errors_raw.png",
            title=f"{scene}: raw input against ground truth",
        )
        step("plots", t0)
        # 6. previews: the videos first, so that their worker processes can be forked (see
        # camsmooth.preview.frames), then the stills in this process
        t0 = time.perf_counter()
        pts = as_points(sc.points, sc.colors)
        common = dict(points=pts, width=w, height=h, workers=workers, progress=progress)
        ren = dict(  # no frustums but the moving one: at scene scale they hide the paths
            reference=gt,
            raw=noisy,
            frustum_every=0,
            frame="paths",
            labels={"estimate": "camsmooth path", "reference": "ground truth"},
        )
        preview(
            fly,
            tmp / "orbit.mp4",
            **ren,
            **common,
            frames=orbit_frames,
            fps=fps,
            title="orbit: camsmooth vs ground truth",
        )
        step("orbit video", t0)
        t0 = time.perf_counter()
        preview(
            fly,
            tmp / "follow.mp4",
            **common,
            view="follow",
            fps=fps,
            title="follow: the smoothed fly-through",
        )
        step("follow video", t0)
        t0 = time.perf_counter()
        preview(fly, tmp / "orbit.png", **ren, **common, title="camsmooth demo")
        preview(
            fly,
            tmp / "sheet.png",
            **ren,
            **{**common, "width": w // 2, "height": h // 2},
            sheet="3x2",
            title="",
        )
        preview(fly, tmp / "follow.png", **common, view="follow", title="follow")
        closeup = _closeup(path, noisy, gt, tmp / "closeup.png", w, h, workers, progress, preview)
        step("stills", t0)
        # 7. the main job on the embedded real sample: a COLMAP model to a nerfstudio path
        t0 = time.perf_counter()
        real = _real_sample(tmp / "splatam", w, h, workers, progress, preview, as_points, notes)
        if real:
            step("real sample", t0)
        # 8. page and report
        files = {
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
        if real:
            files.update(real)
        total = time.perf_counter() - started
        timings["total"] = round(total, 3)
        metrics = {
            "scene": scene,
            "seed": seed,
            "duration_s": duration_s,
            "fps": fps,
            "fit": how,
            "keys": len(path.keys),
            "noisy_poses": len(noisy),
            "noise": model.to_dict(),
            "counts": noisy_obs.summary(),
            "rows": rows,
            "closeup_s": closeup,
        }
        report = {
            "metrics": metrics,
            "timings_s": timings,
            "files": files,
            "notes": notes,
            "reports": {k: r.to_dict() for k, r in reports.items()},
        }
        (tmp / "report.json").write_text(json.dumps(report, indent=2, default=float) + "\n")
        (tmp / "index.html").write_text(_html(metrics, timings, notes, bool(real)), encoding="utf-8")
    return DemoResult(out, out / "index.html", files, metrics, timings, tuple(notes))


CLOSEUP_S = 0.6  # seconds of path in the close-up
UP = np.array([0.0, 0.0, 1.0])  # the synthetic scenes' up


def _beside(positions: np.ndarray, cams: Any, w: int, h: int, up: np.ndarray = UP) -> tuple[Any, Any]:
    """Eye and target of a still that fits ``positions`` side on, behind ``cams``' views."""
    from camsmooth.preview.views import fit_camera, side_view

    forward = cams.matrices()[:, :3, 2].mean(axis=0)
    return side_view(positions, forward, up, fit_camera(None, w, h), elevation_deg=25.0)


def _closeup(
    path: Any, noisy: Any, gt: Any, out: Path, w: int, h: int, workers: Any, progress: bool,
    preview: Any,
) -> tuple[float, float]:
    """A still of :data:`CLOSEUP_S` seconds of path around the raw pose farthest from the
    smoothed path (away from the ends): raw poses as blue frustums joined by a line, the
    camsmooth path at the same times in orange, the ground truth dashed green, seen from
    beside the stretch and above, framed to it. Returns the stretch's start and end times
    (seconds from the start of the path)."""
    t0, t1 = float(path.t_start), float(path.t_end)
    inside = (noisy.times >= t0) & (noisy.times <= t1)
    raw = noisy.select(inside)
    dev = np.linalg.norm(raw.positions - path.sample(raw.times).positions, axis=1)
    half = 0.5 * min(CLOSEUP_S, 0.5 * (t1 - t0))
    away = (raw.times >= t0 + 1.5 * half) & (raw.times <= t1 - 1.5 * half)
    tc = float(raw.times[np.argmax(np.where(away, dev, -1.0))]) if away.any() else 0.5 * (t0 + t1)
    a, b = tc - half, tc + half
    near = raw.select((raw.times >= a) & (raw.times <= b))
    est = path.sample(near.times)
    ref = gt.select((gt.times >= a) & (gt.times <= b))
    h = 2 * (h // 4)  # a wide strip: the stretch is long and low
    eye, centre = _beside(np.concatenate([est.positions, near.positions]), est, w, h)
    preview(
        est, out, reference=ref, raw=near, view="fixed", eye=eye, target=centre, up=UP,
        frustum_every=2, raw_frustum_every=2, frame="paths", width=w, height=h,
        workers=workers, progress=progress,
        labels={"estimate": "camsmooth path", "reference": "ground truth",
                "raw": "raw input (noisy)"},
        title=f"close-up: {a - t0:.2f} to {b - t0:.2f} s", at_time=0.0,
    )
    return round(a - t0, 3), round(b - t0, 3)


def _real_html() -> str:
    return """<h2>The main job on real data: a COLMAP model to a nerfstudio camera path</h2>
<p>The embedded SplaTAM model (50 views of a real video; <code>samples/colmap-splatam</code>),
fitted with <code>camsmooth fit samples/colmap-splatam/sparse/0 --time-from-name --level-horizon
--constant-speed --ease 0.1 --end clamped --duration 10 --frames 300 --resolution 1280x720
-o camera_path.json</code>:
blue the COLMAP views (a frustum each), orange the fly-through; the model's points in grey.</p>
<p><img src="splatam/path.png" alt="fly-through over the real reconstruction"></p>
<p>Files: <a href="splatam/camera_path.json">camera_path.json</a> (for <code>ns-render
camera-path</code>), <a href="splatam/sparse/">sparse/</a> (COLMAP cameras of the path),
<a href="splatam/flythrough.tum">flythrough.tum</a>.</p>
"""


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}g}" if np.isfinite(v) else "–"
    return html.escape(str(v))


def _sample_model() -> Path | None:
    """The embedded COLMAP sample, package data of ``camsmooth.samples`` (None without it)."""
    from importlib.resources import files

    model = Path(str(files("camsmooth.samples") / "colmap-splatam" / "sparse" / "0"))
    return model if model.is_dir() else None


def _real_sample(
    out: Path, w: int, h: int, workers: Any, progress: bool, preview: Any, as_points: Any, notes: list[str]
) -> dict[str, str]:
    """``camsmooth fit samples/colmap-splatam/sparse/0 --time-from-name --level-horizon
    --constant-speed --end clamped``, written as nerfstudio ``camera_path.json``, a COLMAP
    model of the virtual cameras and TUM, plus a still of the path over the model's points.
    Skipped (with a note) when the package runs without the repository's samples."""
    from camsmooth import fit
    from camsmooth import io as cio
    from camsmooth.flythrough.horizon import estimate_up, level_horizon
    from camsmooth.flythrough.shaping import override_intrinsics
    from camsmooth.preview.views import guess_up

    model = _sample_model()
    if model is None:
        notes.append("the embedded COLMAP sample (samples/colmap-splatam) is not here; skipped")
        return {}
    traj = cio.read(model, time_from_name=True)
    path = fit(traj, end="clamped")
    fly = path.sample(n=300, duration=10.0, constant_speed="both", ease=0.1)
    fly = level_horizon(fly, estimate_up(traj.quaternions))  # up from the real views
    # Render camera: ns-render's centred pinhole at the source's field of view, 1280x720.
    fly = override_intrinsics(fly, fov=traj.camera.vertical_fov_deg, resolution=(1280, 720))
    out.mkdir()
    cio.write(fly, out / "camera_path.json", format="nerfstudio")
    cio.write(fly, out / "flythrough.tum")
    cio.write(fly, out / "sparse", format="colmap")
    cloud = traj.points
    pts = as_points(np.array(cloud.xyz), np.array(cloud.rgb)) if cloud is not None else None
    # framed to the fly-through and the views (not the whole cloud), seen side on
    up = guess_up(traj.matrices())
    eye, centre = _beside(np.concatenate([fly.positions, traj.positions]), fly, w, h, up)
    preview(
        fly,
        out / "path.png",
        raw=traj,
        points=pts,
        view="fixed",
        eye=eye,
        target=centre,
        up=up,
        frame="paths",
        raw_frustum_every=1,
        width=w,
        height=h,
        workers=workers,
        progress=progress,
        labels={"estimate": "fly-through", "raw": "COLMAP views"},
        title="real COLMAP sample: 10 s constant-speed fly-through",
        at_time=5.0,
    )
    notes.append(
        f"real sample: {len(traj)} COLMAP views of samples/colmap-splatam -> "
        f"{len(fly)} frames, level horizon, constant speed, eased ends"
    )
    return {
        "real_camera_path": "splatam/camera_path.json",
        "real_flythrough": "splatam/flythrough.tum",
        "real_colmap": "splatam/sparse/",
        "real_still": "splatam/path.png",
    }


def _html(metrics: dict[str, Any], timings: dict[str, float], notes: list[str], real: bool = False) -> str:
    cols = [
        ("trajectory", "trajectory"),
        ("matched", "poses"),
        ("ape_translation_rmse_m", "APE transl. RMSE (m)"),
        ("ape_rotation_rmse_deg", "APE rot. RMSE (deg)"),
        ("rpe_translation_rmse_m", "RPE transl. RMSE (m)"),
        ("rpe_rotation_rmse_deg", "RPE rot. RMSE (deg)"),
        ("angular_acceleration_rms_deg_s2", "ang. accel. RMS (deg/s²)"),
        ("angular_jerk_rms_deg_s3", "ang. jerk RMS (deg/s³)"),
    ]
    head = "".join(f"<th>{html.escape(t)}</th>" for _, t in cols)
    body = "".join(
        "<tr>" + "".join(f"<td>{_fmt(r[k])}</td>" for k, _ in cols) + "</tr>" for r in metrics["rows"]
    )
    counts = ", ".join(f"{k} {v}" for k, v in metrics["counts"].items())
    noise = metrics["noise"]
    note_html = "".join(f'<p class="note">{html.escape(n)}</p>' for n in notes)
    steps = ", ".join(f"{k} {v:.1f} s" for k, v in timings.items())
    a, b = metrics["closeup_s"]
    closeup = f"{b - a:.1f} s of path, from {a:.2f} to {b:.2f} s"
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>camsmooth demo: {html.escape(metrics["scene"])}</title>
<style>
body {{ font-family: system-ui, sans-serif; max-width: 1000px; margin: 2em auto; padding: 0 1em;
       color: #222; }}
video, img {{ max-width: 100%; border: 1px solid #ccc; }}
table {{ border-collapse: collapse; margin: 1em 0; }}
td, th {{ border: 1px solid #ccc; padding: 4px 8px; text-align: right; }}
td:first-child, th:first-child {{ text-align: left; }}
.note {{ background: #fff3cd; padding: .5em; }}
.caption {{ color: #444; font-size: 95%; }}
table {{ display: block; max-width: 100%; overflow-x: auto; }}
code {{ background: #f3f3f3; padding: 0 .2em; }}
</style></head><body>
<h1>camsmooth demo</h1>
<p>Scene <b>{html.escape(metrics["scene"])}</b> (seed {metrics["seed"]}), {metrics["duration_s"]:g} s
at {metrics["fps"]:g} fps. Noise: rotation {noise["rotation_deg"]:g} deg, position
{noise["position_m"]:g} m, {noise["outlier_fraction"]:.0%} outliers, {noise["sign_flip_fraction"]:.0%}
quaternion sign flips, {noise["drop_fraction"]:.0%} dropped frames ({counts}).
Path: <code>{html.escape(metrics["fit"])}</code>, {metrics["keys"]} keys from
{metrics["noisy_poses"]} noisy poses.</p>
{note_html}
<h2>Raw input against the camsmooth path</h2>
<p><img src="closeup.png" alt="close-up of the raw input's poses against the smoothed path"></p>
<p class="caption">A close-up of {closeup}: the raw input (blue, a frustum at every
second pose) jitters by centimetres and a degree or two, and one pose is an outlier; the
camsmooth path (orange, frustums at the same times) runs smoothly through them, on the
ground truth (dashed green). At the scale of the whole scene (below) the three lie within
a few centimetres of each other.</p>
<h2>Errors against the ground truth</h2>
<table><tr>{head}</tr>{body}</table>
<p>Smoothness columns: RMS over the matched poses, by divided differences (computed alike
for every row; the ground-truth row is the truth's own motion, for scale). Full numbers
in <a href="report.json">report.json</a>.</p>
<h2>Orbit preview</h2>
<p>Orange: the camsmooth path; dashed green: ground truth; blue: the raw noisy input (seen
where it strays, at its outliers); the magenta frustum rides the path. The scene's points
are drawn in grey, so that none of its objects takes a path's colour.</p>
<video src="orbit.mp4" poster="orbit.png" controls autoplay muted loop playsinline></video>
<p><img src="sheet.png" alt="contact sheet of the orbit preview"></p>
<h2>Fly-through (through the path's own cameras)</h2>
<video src="follow.mp4" poster="follow.png" controls muted loop playsinline></video>
<h2>Motion over time</h2>
<p><img src="motion.png" alt="angular speed, angular acceleration and speed over time"></p>
<p class="caption">The angular acceleration of the camsmooth path (middle panel) is a
sawtooth, with a small jump at every key, and it spikes and drops to zero at the two ends.
Both are expected of Shoemake's curve, which is C1: its angular velocity is continuous (the
top panel has no jumps), its angular acceleration is not, and jumps where one key's segment
meets the next. The ends are "natural": the curve's second derivative is zero at the first
and last key, so the acceleration is zero there and changes quickly within the end
segments. The ground truth (dashed) is a smooth synthetic motion. The third line is the C2
curve through the same keys (<code>fit(..., curve="c2")</code>, <code>--curve c2</code>): its
angular acceleration is continuous at every key, at the price of more ringing where the
motion changes abruptly.</p>
<p>With the raw input (its noise needs a log scale):</p>
<p><img src="motion_raw.png" alt="the same with the raw input, log scale"></p>
<h2>Error over time</h2>
<p><img src="errors.png" alt="camsmooth APE over time"></p>
<p><img src="errors_raw.png" alt="raw input APE over time"></p>
{_real_html() if real else ""}<h2>Files</h2>
<ul>
<li><a href="scene/">scene/</a>: ground truth <code>gt.tum</code>, noisy input
<code>noisy.tum</code>, <code>points.ply</code>, a COLMAP model <code>sparse/0</code></li>
<li><a href="smoothed.tum">smoothed.tum</a>: the camsmooth path at the ground-truth times</li>
<li><a href="flythrough.json">flythrough.json</a>: the fly-through at {metrics["fps"]:g} fps</li>
</ul>
<p>Try it yourself: <code>camsmooth eval smoothed.tum --reference scene/gt.tum</code>,
<code>camsmooth preview flythrough.json --view follow --points scene/points.ply -o my.mp4</code>.</p>
<p style="color:#888">Timings: {html.escape(steps)}.</p>
</body></html>
"""
