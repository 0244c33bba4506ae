"""From trajectories and points to a drawable :class:`~camsmooth.preview.renderer.Scene`.

The estimate (the path being previewed) is an orange tube with frustums at its keys and at
every k-th pose; the reference (ground truth) is green and dashed, the raw input a thin blue
line with beads (wider than the tubes, so that it shows where the other paths run over it);
a legend names them. :data:`COLORS` is the one palette of every picture camsmooth makes: the
previews, the plots (:mod:`camsmooth.evaluation.plots`) and the report's 3D view use the
same colour for the same role. Where paths are drawn, the scene points are drawn in greys
(their luminance): a scene has objects of every hue (a synthetic scene's objects take random
hues, a real capture whatever it holds), and a green box or a blue sphere must not read as a
path of the legend. Sizes are fractions of the scene's diameter so that any unit (metres,
COLMAP units) looks the same. Poses are world_from_cam with OpenCV camera axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.preview.geometry import (
    MeshData,
    dashed_tube,
    frustums,
    merge,
    polyline_tube,
    speed_colors,
    tube_segments,
)
from camsmooth.preview.overlay import LegendEntry
from camsmooth.preview.renderer import Marker, Points, Scene
from camsmooth.preview.views import guess_up, scene_bounds
from camsmooth.trajectory import Trajectory

__all__ = ["COLORS", "FRAMINGS", "SceneLayout", "build_scene", "hex_color", "marker_for", "muted_colors"]

COLORS: dict[str, tuple[float, float, float]] = {  # role -> RGB in [0, 1]
    "estimate": (0.95, 0.45, 0.0),
    "keys": (0.55, 0.2, 0.0),
    "reference": (0.05, 0.65, 0.15),
    "raw": (0.15, 0.35, 0.95),
    "flythrough": (0.55, 0.2, 0.75),
    "marker": (0.85, 0.0, 0.35),
}


def hex_color(role: str) -> str:
    """``COLORS[role]`` as ``#rrggbb`` (matplotlib, HTML and plotly take it)."""
    return "#" + "".join(f"{int(round(255 * v)):02x}" for v in COLORS[role])


MAX_KEY_FRUSTUMS = 30
MAX_RAW_FRUSTUMS = 200  # raw frustums beyond this are thinned evenly
FRAMINGS = ("scene", "paths")


def muted_colors(rgb: NDArray[np.float64]) -> NDArray[np.float64]:
    """Greys for point colours ``rgb`` (N, 3) in [0, 1]: their luminance (Rec. 601 weights)
    mapped to 0.4..0.85, dark enough to see on the white background and without a hue
    that could be taken for a path colour."""
    luma = np.asarray(rgb, dtype=np.float64) @ np.array([0.299, 0.587, 0.114])
    return np.repeat((0.4 + 0.45 * luma)[:, None], 3, axis=1)


@dataclass(frozen=True)
class SceneLayout:
    """A scene ready to render plus what views and legends need to know about it:
    ``centre`` and ``radius`` of a sphere around what is framed, ``extent`` the positions
    themselves (N, 3), which the orbit and top views fit into the picture."""

    scene: Scene
    entries: tuple[LegendEntry, ...]
    colorbar: tuple[str, float, float, str] | None
    centre: NDArray[np.float64]
    radius: float
    up: NDArray[np.float64]
    extent: NDArray[np.float64] | None = None


def _frustum_shape(traj: Trajectory) -> tuple[float, float]:
    cam = traj.camera
    if cam is None:
        return 4.0 / 3.0, 50.0
    return cam.width / cam.height, min(cam.vertical_fov_deg, 90.0)


def marker_for(traj: Trajectory, size: float) -> Marker:
    """The current-pose frustum's shape, from the path's camera."""
    aspect, fov = _frustum_shape(traj)
    return Marker(size, aspect, fov, COLORS["marker"])


def build_scene(
    path: Trajectory,
    *,
    reference: Trajectory | None = None,
    raw: Trajectory | None = None,
    keys: Trajectory | None = None,
    points: Points | None = None,
    color_by: str | None = None,
    frustum_every: int | None = None,
    show_path: bool = True,
    marker: bool = False,
    up: NDArray[np.float64] | None = None,
    point_size: float = 2.0,
    labels: dict[str, str] | None = None,
    frame: str = "scene",
    raw_frustum_every: int = 0,
) -> SceneLayout:
    """Meshes for ``path`` (and optional reference, raw input, keys) and the point cloud.

    ``frustum_every``: a frustum every k-th pose of ``path`` (default: about 24 in all, 12
    beside ``keys``; 0 for none); ``keys`` get darker frustums (at most
    :data:`MAX_KEY_FRUSTUMS`, spread evenly). ``color_by="speed"`` colours
    the path tube by speed (scene units per second) with a colour bar. ``show_path=False`` leaves the path out
    (the follow view flies along it). ``marker`` adds a moving current-pose frustum.
    ``frame``: what the views fit, ``"scene"`` (the paths and the central part of the point
    cloud) or ``"paths"`` (the bounding box of the paths and cameras only; the cloud is
    context around them). ``raw_frustum_every``: a frustum at every k-th raw pose (0: none;
    at most :data:`MAX_RAW_FRUSTUMS`), in the raw colour, to show its orientations.
    Scene points are drawn in greys (:func:`muted_colors`) when any path is drawn.
    """
    if len(path) == 0:
        raise CamsmoothError("the path to preview has no poses")
    if len(path) < 2:
        raise CamsmoothError("the path to preview has only one pose; a path needs at least two")
    if color_by not in (None, "speed"):
        raise CamsmoothError(f"unknown colouring {color_by!r}; use 'speed'")
    if frame not in FRAMINGS:
        raise CamsmoothError(f"unknown framing {frame!r}; use one of {', '.join(FRAMINGS)}")
    names = {"estimate": "estimate", "keys": "keys", "reference": "reference", "raw": "raw input"}
    names.update(labels or {})
    # frame the paths and the core of the point cloud (its 20-80 % box), with a margin: the
    # whole cloud (ground planes, stray points) would make the paths tiny
    core = None
    if points is not None and len(points.xyz):
        core = np.percentile(points.xyz, [20, 80], axis=0)
    centre, path_radius = scene_bounds(
        path.positions,
        *(t.positions for t in (reference, keys) if t is not None and len(t)),
        robust=raw.positions if raw is not None and len(raw) else None,
    )
    paths = [path.positions, *(t.positions for t in (reference, keys) if t is not None and len(t))]
    if frame == "paths":  # the paths' and cameras' box, every camera kept
        if raw is not None and len(raw):
            paths.append(raw.positions)
        centre, radius = scene_bounds(*paths)
        path_radius = radius
        radius *= 1.15
        extent = np.concatenate(paths)
    elif core is not None:
        centre, radius = scene_bounds(path.positions, core, *paths[1:])
        radius *= 1.2
        corners = np.stack(np.meshgrid(*core.T, indexing="ij"), axis=-1).reshape(-1, 3)
        extent = np.concatenate([*paths, corners])
    else:
        radius = 1.15 * path_radius
        extent = np.concatenate(paths)
    if raw is not None and len(raw) and frame != "paths":  # its central 96 %, as the sphere
        lo, hi = np.percentile(raw.positions, [2, 98], axis=0)
        extent = np.concatenate([extent, raw.positions[np.all((raw.positions >= lo)
                                                              & (raw.positions <= hi), axis=1)]])
    diameter = 2.0 * radius
    up = guess_up(path.matrices()) if up is None else np.asarray(up, dtype=np.float64)
    aspect, fov = _frustum_shape(path)
    fsize = 0.05 * max(2.0 * path_radius, 0.2 * diameter)
    frad = 0.0008 * diameter
    meshes: list[MeshData] = []
    entries: list[LegendEntry] = []
    colorbar = None
    if show_path:
        if color_by == "speed":
            cols, _, (lo, hi) = speed_colors(path.times, path.positions)
            colorbar = ("speed (units/s)", lo, hi, "viridis")
        else:
            cols = np.asarray(COLORS["estimate"])
        meshes.append(polyline_tube(path.positions, 0.0025 * diameter, cols))
        per = 12 if keys is not None and len(keys) else 24  # fewer beside the key frustums
        k = frustum_every if frustum_every is not None else max(1, len(path) // per)
        if k > 0:
            sel = path.matrices()[::k]
            meshes.append(frustums(sel, 0.7 * fsize, frad, COLORS["estimate"], aspect=aspect,
                                   vertical_fov_deg=fov))
        entries.append(LegendEntry(names["estimate"], COLORS["estimate"]))
        if keys is not None and len(keys):
            step = -(-len(keys) // MAX_KEY_FRUSTUMS)  # many keys would wall the path in
            meshes.append(frustums(keys.matrices()[::step], fsize, 1.5 * frad, COLORS["keys"],
                                   aspect=aspect, vertical_fov_deg=fov))
            shown = f", 1 in {step} shown" if step > 1 else ""
            entries.append(LegendEntry(f"{names['keys']} ({len(keys)}{shown})", COLORS["keys"]))
    # Where the paths agree (a good fit) they lie within a tube's width of each other: the
    # reference is dashed and thicker than the estimate, so that both show in turn, and the
    # raw input is a thin line with beads along it, wider than both tubes, so that it
    # shows even where the others run over it (a line alone disappeared inside them).
    if reference is not None and len(reference) >= 2:
        ref = reference.positions
        if show_path:
            meshes.append(dashed_tube(ref, 0.004 * diameter, COLORS["reference"], 0.012 * diameter))
        else:
            meshes.append(polyline_tube(ref, 0.0016 * diameter, COLORS["reference"]))
        entries.append(LegendEntry(names["reference"], COLORS["reference"]))
    if raw is not None and len(raw) >= 2:
        meshes.append(polyline_tube(raw.positions, 0.0009 * diameter, COLORS["raw"], sides=6))
        meshes.append(_beads(raw.positions, 0.0055 * diameter, COLORS["raw"]))
        if raw_frustum_every > 0:
            step = max(int(raw_frustum_every), -(-len(raw) // MAX_RAW_FRUSTUMS))
            meshes.append(frustums(raw.matrices()[::step], 0.7 * fsize, frad, COLORS["raw"],
                                   aspect=aspect, vertical_fov_deg=fov))
        entries.append(LegendEntry(names["raw"], COLORS["raw"]))
    mk = None
    if marker:
        mk = marker_for(path, 1.6 * fsize)
        entries.append(LegendEntry("current pose", COLORS["marker"]))
    pts: tuple[Points, ...] = ()
    if points is not None and len(points.xyz):
        pts = (Points(points.xyz, muted_colors(points.rgb)) if meshes else points,)
    if not meshes and not pts:
        raise CamsmoothError("nothing to draw: give scene points (`points`) or other paths")
    scene = Scene(meshes=(merge(meshes),) if meshes else (), points=pts, marker=mk,
                  point_size=point_size)
    return SceneLayout(scene, tuple(entries), colorbar, centre, radius, up, extent)


MAX_BEADS = 2000  # raw poses beyond this get a bead evenly thinned


def _beads(positions: NDArray[np.float64], radius: float, color: tuple[float, float, float]) -> MeshData:
    """A short closed-looking cylinder (as long as it is wide) at the positions, along the
    line through their neighbours: a dot at every raw pose, or every k-th where they would
    touch."""
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    if len(p) < 2:
        return merge([])
    # beads at least three of their widths apart, so that the paths show between them
    step = float(np.median(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    apart = int(np.ceil(6.0 * radius / step)) if step > 0 else len(p)
    p = p[::max(1, apart, -(-len(p) // MAX_BEADS))]
    d = np.gradient(p, axis=0) if len(p) > 1 else np.zeros_like(p)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.where(n > 0, d / np.where(n > 0, n, 1.0), np.array([0.0, 0.0, 1.0]))
    return merge([tube_segments(p - 0.6 * radius * d, p + 0.6 * radius * d, radius, color, sides=8),
                  tube_segments(p - 0.3 * radius * d, p + 0.3 * radius * d, 0.5 * radius, color,
                                sides=8)])
