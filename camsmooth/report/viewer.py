"""The page's interactive 3D view: paths as lines, camera frusta, a time slider, layers.

Drawn by plotly.js (a maintained WebGL plotting library, installed with the ``preview``
extra), embedded inline in the page, so that the page needs no network: it works from a USB
stick. Each :class:`ViewLayer` is one legend entry (a click hides or shows it, with its frusta
and its marker); the slider under the view moves one marker per layer to the pose at that
time (linear between the layer's own poses; hidden outside its time span).

Colours are the previews' (:data:`camsmooth.preview.scene.COLORS`) by role; positions in
the scene's units (metres), times in seconds on the input's clock (0 at its first pose).
Layers are thinned to :data:`MAX_POINTS` poses each: a 200 Hz reference would make the page
tens of megabytes for no visible gain.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.lazy import optional_import

__all__ = ["ViewLayer", "viewer_html", "plotly_script", "MAX_POINTS", "VIEW_ID"]

Array = NDArray[np.float64]
MAX_POINTS = 4000  # poses per layer drawn (and interpolated by the slider)
VIEW_ID = "view3d"  # the plot's element id; the slider is VIEW_ID + "-time"

# Moves every layer's marker to the pose at the slider's time; the layers' times and
# positions are in the page as JSON. Plotly.restyle updates only the marker traces.
_SLIDER_JS = """
(function () {
  const gd = document.getElementById(%(id)s), cfg = %(cfg)s;
  const slider = document.getElementById(%(id)s + "-time");
  const label = document.getElementById(%(id)s + "-time-label");
  function at(layer, t) {
    const ts = layer.t, n = ts.length;
    if (n === 0 || t < ts[0] - 1e-9 || t > ts[n - 1] + 1e-9) return [null, null, null];
    let lo = 0, hi = n - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (ts[mid] <= t) lo = mid; else hi = mid; }
    const u = ts[hi] > ts[lo] ? Math.min(Math.max((t - ts[lo]) / (ts[hi] - ts[lo]), 0), 1) : 0;
    return [0, 1, 2].map(k => layer.p[lo][k] + u * (layer.p[hi][k] - layer.p[lo][k]));
  }
  function move() {
    const t = cfg.t0 + (cfg.t1 - cfg.t0) * slider.value / cfg.steps;
    const xyz = cfg.layers.map(l => at(l, t));
    Plotly.restyle(gd, {x: xyz.map(p => [p[0]]), y: xyz.map(p => [p[1]]), z: xyz.map(p => [p[2]])},
                   cfg.layers.map(l => l.marker));
    label.textContent = "t = " + t.toFixed(2) + " s";
  }
  slider.addEventListener("input", move);
  gd.camsmoothMove = move;
  if (gd.data) move(); else gd.addEventListener("plotly_afterplot", move, {once: true});
})();
"""


@dataclass(frozen=True, eq=False)
class ViewLayer:
    """One path of the 3D view: ``name`` (its legend label), ``role`` (a key of the previews'
    ``COLORS``: ``raw``, ``estimate``, ``reference``, ``flythrough``), ``times`` (N,) seconds
    and ``positions`` (N, 3); ``frusta`` world_from_cam ``(M, 4, 4)`` drawn as wire pyramids
    (None: none); ``dots``: a dot at every pose (the raw input's frames); ``dash``: a dashed
    line (the reference, so that a path on top of it still shows)."""

    name: str
    role: str
    times: Array
    positions: Array
    frusta: Array | None = None
    dots: bool = False
    dash: bool = False


def _thin(n: int) -> slice:
    return slice(None, None, -(-n // MAX_POINTS)) if n > MAX_POINTS else slice(None)


def _frustum_lines(m: Array, size: float) -> tuple[Array, Array, Array]:
    """x, y, z of the pyramids' edges (OpenCV axes, 4:3, 50 deg high), NaN between strokes."""
    h = size * np.tan(np.radians(25.0))
    w = h * 4.0 / 3.0
    c = np.array([[-w, -h, size], [w, -h, size], [w, h, size], [-w, h, size]])
    corners = np.einsum("nij,kj->nki", m[:, :3, :3], c) + m[:, None, :3, 3]  # (M, 4, 3)
    apex = m[:, :3, 3]
    # apex-TL-TR-apex-BR-BL-apex, then TL-BL and TR-BR closes the base: one stroke each
    order = [apex, corners[:, 0], corners[:, 1], apex, corners[:, 2], corners[:, 3], apex]
    gap = np.full_like(apex, np.nan)
    strokes = np.stack(order + [gap, corners[:, 0], corners[:, 3], gap, corners[:, 1], corners[:, 2],
                                gap], axis=1)
    pts = strokes.reshape(-1, 3)
    return pts[:, 0], pts[:, 1], pts[:, 2]


def plotly_script() -> str:
    """plotly.js itself (minified, a few MB), to inline once per page."""
    offline = optional_import("plotly.offline", "the report's 3D view", "preview")
    return offline.get_plotlyjs()


def viewer_html(layers: list[ViewLayer], *, up: Array | None = None, height_px: int = 620,
                steps: int = 500) -> str:
    """The 3D view as an HTML fragment: the plot (``<div id="view3d">``), a time slider
    (``<input id="view3d-time">``, ``steps`` positions from the first layer time to the last)
    and the script that moves the markers. Needs :func:`plotly_script` earlier in the page.
    ``up``: the world up, for the initial camera (default +z)."""
    go = optional_import("plotly.graph_objects", "the report's 3D view", "preview")
    from camsmooth.preview.scene import hex_color

    layers = [ly for ly in layers if len(ly.times)]
    if not layers:
        raise CamsmoothError("the 3D view has nothing to draw")
    allp = np.concatenate([ly.positions for ly in layers])
    span = float(np.ptp(allp, axis=0).max()) or 1.0
    traces, markers, cfg_layers = [], [], []
    for ly in layers:
        color, keep = hex_color(ly.role), _thin(len(ly.times))
        p = np.asarray(ly.positions, dtype=np.float64)[keep]
        t = np.asarray(ly.times, dtype=np.float64)[keep]
        mode = "lines+markers" if ly.dots else "lines"
        traces.append(go.Scatter3d(
            x=p[:, 0], y=p[:, 1], z=p[:, 2], mode=mode, name=ly.name, legendgroup=ly.name,
            line=dict(color=color, width=3 if ly.dots else 6, dash="dash" if ly.dash else "solid"),
            marker=dict(size=2.5, color=color), hovertemplate=f"{ly.name}<extra></extra>"))
        if ly.frusta is not None and len(ly.frusta):
            fx, fy, fz = _frustum_lines(np.asarray(ly.frusta, dtype=np.float64), 0.03 * span)
            traces.append(go.Scatter3d(x=fx, y=fy, z=fz, mode="lines", name=f"{ly.name} cameras",
                                       legendgroup=ly.name, showlegend=False, hoverinfo="skip",
                                       line=dict(color=color, width=2)))
        markers.append(go.Scatter3d(
            x=p[:1, 0], y=p[:1, 1], z=p[:1, 2], mode="markers", name=f"{ly.name} now",
            legendgroup=ly.name, showlegend=False, hovertemplate=f"{ly.name}<extra></extra>",
            marker=dict(size=7, color=hex_color("marker"), symbol="diamond",
                        line=dict(color="#000000", width=1))))
        cfg_layers.append({"t": np.round(t, 6).tolist(), "p": np.round(p, 6).tolist()})
    for k, c in enumerate(cfg_layers):
        c["marker"] = len(traces) + k  # markers come after every line
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=np.float64)
    fig = go.Figure(traces + markers)
    fig.update_layout(
        height=height_px, margin=dict(l=0, r=0, t=0, b=0), paper_bgcolor="white",
        legend=dict(x=0.01, y=0.99, bgcolor="rgba(255,255,255,0.8)", font=dict(size=14)),
        scene=dict(aspectmode="data", xaxis_title="x (m)", yaxis_title="y (m)", zaxis_title="z (m)",
                   camera=dict(up=dict(x=up[0], y=up[1], z=up[2]),
                               eye=dict(x=1.45, y=1.45, z=1.1))),
    )
    pio = optional_import("plotly.io", "the report's 3D view", "preview")
    plot = pio.to_html(fig, include_plotlyjs=False, full_html=False, div_id=VIEW_ID,
                       config={"displaylogo": False, "responsive": True})
    t0 = min(ly.times[0] for ly in layers)
    t1 = max(ly.times[-1] for ly in layers)
    cfg = {"t0": float(t0), "t1": float(t1), "steps": steps, "layers": cfg_layers}
    script = _SLIDER_JS % {"id": json.dumps(VIEW_ID), "cfg": json.dumps(cfg, separators=(",", ":"))}
    return (f'<div class="view3d">{plot}\n<p class="slider"><label for="{VIEW_ID}-time">time</label> '
            f'<input type="range" id="{VIEW_ID}-time" min="0" max="{steps}" value="0" step="1"> '
            f'<output id="{VIEW_ID}-time-label">t = {t0:.2f} s</output></p>\n'
            f"<script>{script}</script></div>")
