"""Previews of camera paths: Open3D offscreen renders to H.264 MP4 or PNG.

The path is a thick tube with camera frustums, beside the reference (ground truth) and the
raw input in their own colours, over the scene's points, with a legend; views orbit, top,
follow (through the path's own cameras) and fixed. Rendering uses Open3D's legacy
``Visualizer`` offscreen through EGL (Mesa llvmpipe on CPU); where it cannot
render, :class:`RenderError` names the Debian packages to install.

Modules: :mod:`.geometry` (tube and frustum meshes, NumPy), :mod:`.views` (view cameras),
:mod:`.renderer` (the only Open3D renderer code), :mod:`.scene` (trajectories to meshes),
:mod:`.overlay` (legend), :mod:`.frames` (serial or multi-process frame loop),
:mod:`.output` (MP4/PNG writers), :mod:`.api` (:func:`preview`); :mod:`.rerun_log`
(:func:`record`: a rerun ``.rrd`` recording, with the optional ``rerun`` extra).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camsmooth.lazy import lazy_attributes

if TYPE_CHECKING:
    from camsmooth.preview.api import PreviewResult, preview
    from camsmooth.preview.renderer import DEBIAN_PACKAGES, Points, Renderer, RenderError, Scene
    from camsmooth.preview.rerun_log import RecordResult, record
    from camsmooth.preview.sources import load_points

__all__ = [
    "DEBIAN_PACKAGES",
    "Points",
    "PreviewResult",
    "RecordResult",
    "RenderError",
    "Renderer",
    "Scene",
    "load_points",
    "preview",
    "record",
]

# Loaded on first use, as the package's own front door (camsmooth) does.
_LAZY = {
    "PreviewResult": "api",
    "preview": "api",
    "DEBIAN_PACKAGES": "renderer",
    "Points": "renderer",
    "Renderer": "renderer",
    "RenderError": "renderer",
    "Scene": "renderer",
    "RecordResult": "rerun_log",
    "record": "rerun_log",
    "load_points": "sources",
}

__getattr__ = lazy_attributes(__name__, _LAZY)
