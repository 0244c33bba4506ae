"""The demo's page: its body ``index.html`` (package data, a :class:`string.Template`) filled
with what the run measured, in the shell, legend and 3D view it shares with
``camsmooth report`` (:mod:`camsmooth.report.page`, :mod:`camsmooth.report.viewer`). Every
value is escaped as HTML; numbers are shown to 4 significant digits, a missing one as a dash.
"""

from __future__ import annotations

import html
from dataclasses import asdict
from importlib.resources import files
from string import Template
from typing import TYPE_CHECKING, Any

from camsmooth.report.page import legend, shell, shown

if TYPE_CHECKING:
    from camsmooth.demo.pipeline import MetricsRow
    from camsmooth.demo.stills import RealSample
    from camsmooth.report.viewer import ViewLayer

__all__ = ["render_page", "TABLE_COLUMNS"]

# (MetricsRow field, column heading), in the order shown
TABLE_COLUMNS = (
    ("trajectory", "trajectory"),
    ("matched", "poses"),
    ("ape_translation_rmse_m", "APE transl. RMSE (m)"),
    ("ape_rotation_rmse_deg", "APE rot. RMSE (deg)"),
    ("rpe_translation_rmse_m", "RPE transl. RMSE (m)"),
    ("rpe_rotation_rmse_deg", "RPE rot. RMSE (deg)"),
    ("angular_acceleration_rms_deg_s2", "ang. accel. RMS (deg/s²)"),
    ("angular_jerk_rms_deg_s3", "ang. jerk RMS (deg/s³)"),
)


def _template(name: str) -> str:
    return (files("camsmooth.demo") / name).read_text(encoding="utf-8")


def render_page(metrics: dict[str, Any], rows: list[MetricsRow], timings: dict[str, float],
                notes: list[str], real: RealSample | None = None,
                layers: list[ViewLayer] | None = None) -> str:
    """The page for one demo run: ``metrics`` as written to report.json, the error table's
    ``rows``, each step's ``timings`` (s), ``notes`` (what was skipped), the real sample's
    section when it was made, and the 3D view of ``layers``."""
    from camsmooth.report.viewer import viewer_html

    noise = metrics["noise"]
    a, b = metrics["closeup_s"]
    cells = [asdict(r) for r in rows]
    body = Template(_template("index.html")).substitute(
        scene=html.escape(metrics["scene"]),
        seed=metrics["seed"],
        duration=f"{metrics['duration_s']:g}",
        fps=f"{metrics['fps']:g}",
        noise_rotation_deg=f"{noise['rotation_deg']:g}",
        noise_position_m=f"{noise['position_m']:g}",
        outlier_percent=f"{noise['outlier_fraction']:.0%}",
        sign_flip_percent=f"{noise['sign_flip_fraction']:.0%}",
        drop_percent=f"{noise['drop_fraction']:.0%}",
        counts=", ".join(f"{k} {v}" for k, v in metrics["counts"].items()),
        fit=html.escape(metrics["fit"]),
        keys=metrics["keys"],
        noisy_poses=metrics["noisy_poses"],
        notes="".join(f'<p class="caption">{html.escape(n)}</p>' for n in notes),
        closeup=f"{b - a:.1f} s of path, from {a:.2f} to {b:.2f} s",
        table_head="".join(f"<th>{html.escape(t)}</th>" for _, t in TABLE_COLUMNS),
        table_body="".join("<tr>" + "".join(f"<td>{shown(c[k])}</td>" for k, _ in TABLE_COLUMNS) + "</tr>"
                           for c in cells),
        real_sample=(Template(_template("real_sample.html")).substitute(views=real.views, frames=real.frames)
                     if real is not None else ""),
        timings=html.escape(", ".join(f"{k} {v:.1f} s" for k, v in timings.items())),
        legend=legend(("raw", "estimate", "reference", "flythrough", "marker")),
        viewer=viewer_html(layers) if layers else "",
    )
    return shell(f"camsmooth demo: {metrics['scene']}", body, with_3d=bool(layers))
