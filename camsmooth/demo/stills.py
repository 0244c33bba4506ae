"""The demo's framed stills: a close-up of raw poses against the smoothed path, and the
embedded real sample (a COLMAP model to a nerfstudio camera path) over its own points.

Both are seen side on, from beside the stretch and above (:func:`beside`), framed to the
paths rather than to the whole scene. Positions in metres, times in seconds from the start
of the path.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from camsmooth.curves.path import PosePath
    from camsmooth.demo.pipeline import Render
    from camsmooth.trajectory import Trajectory

__all__ = ["beside", "closeup", "real_sample", "sample_model", "RealSample", "CLOSEUP_S"]

CLOSEUP_S = 0.6  # seconds of path in the close-up
UP = np.array([0.0, 0.0, 1.0])  # the synthetic scenes' up


def beside(positions: np.ndarray, cams: Trajectory, w: int, h: int, up: np.ndarray = UP) -> tuple[Any, Any]:
    """Eye and target of a still that fits ``positions`` side on, behind ``cams``' views."""
    from camsmooth.preview.views import fit_camera, side_view

    forward = cams.matrices()[:, :3, 2].mean(axis=0)
    return side_view(positions, forward, up, fit_camera(None, w, h), elevation_deg=25.0)


def closeup(path: PosePath, noisy: Trajectory, gt: Trajectory, out: Path,
            render: Render) -> tuple[float, float]:
    """A still of :data:`CLOSEUP_S` seconds of path around the raw pose farthest from the
    smoothed path (away from the ends): raw poses as blue frustums joined by a line, the
    camsmooth path at the same times in orange, the ground truth dashed green, seen from
    beside the stretch and above, framed to it. Returns the stretch's start and end times
    (seconds from the start of the path)."""
    from camsmooth.preview import preview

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
    # the render's own size: in a wide strip the legend, scaled by the height, was 6 px high
    w, h = render.width, render.height
    eye, centre = beside(np.concatenate([est.positions, near.positions]), est, w, h)
    preview(
        est, out, reference=ref, raw=near, view="fixed", eye=eye, target=centre, up=UP,
        frustum_every=2, raw_frustum_every=2, frame="paths", width=w, height=h,
        workers=render.workers, progress=render.progress,
        labels={"estimate": "camsmooth path", "reference": "ground truth",
                "raw": "raw input (noisy)"},
        title="", at_time=0.0,  # the page's caption says which stretch it is
    )
    return round(a - t0, 3), round(b - t0, 3)


def sample_model() -> Path | None:
    """The embedded COLMAP sample, package data of ``camsmooth.samples`` (None without it)."""
    model = Path(str(files("camsmooth.samples") / "colmap-splatam" / "sparse" / "0"))
    return model if model.is_dir() else None


@dataclass(frozen=True)
class RealSample:
    """The real sample's files (by report key), the COLMAP views read and the fly-through's
    frames."""

    files: dict[str, str]
    views: int
    frames: int


def real_sample(out: Path, render: Render, notes: list[str]) -> RealSample | None:
    """``camsmooth fit samples/colmap-splatam/sparse/0 --time-from-name --level-horizon
    --constant-speed --end clamped``, written as nerfstudio ``camera_path.json``, a COLMAP
    model of the virtual cameras and TUM, plus a still of the path over the model's points.
    Returns what was written (:class:`RealSample`); None (and a note) without the sample."""
    from camsmooth import fit
    from camsmooth import io as cio
    from camsmooth.flythrough.horizon import estimate_up, level_horizon
    from camsmooth.flythrough.shaping import override_intrinsics
    from camsmooth.preview import preview
    from camsmooth.preview.sources import as_points
    from camsmooth.preview.views import guess_up

    model = sample_model()
    if model is None:
        notes.append("the embedded COLMAP sample (samples/colmap-splatam) is not here; skipped")
        return None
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
    w, h = render.width, render.height
    eye, centre = beside(np.concatenate([fly.positions, traj.positions]), fly, w, h, up)
    preview(
        fly, out / "path.png", raw=traj, points=pts, view="fixed", eye=eye, target=centre, up=up,
        frame="paths", raw_frustum_every=1, width=w, height=h, workers=render.workers,
        progress=render.progress, labels={"estimate": "fly-through", "raw": "COLMAP views"},
        title="", at_time=5.0,  # a title would sit over the point cloud; the page has it
    )
    return RealSample({
        "real_camera_path": "splatam/camera_path.json",
        "real_flythrough": "splatam/flythrough.tum",
        "real_colmap": "splatam/sparse/",
        "real_still": "splatam/path.png",
    }, len(traj), len(fly))
