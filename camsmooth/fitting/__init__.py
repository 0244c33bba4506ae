"""From poses to a path: interpolation, smoothing, keyframes, many trajectories at once.

``interpolate``    :func:`fit`, the entry point: keys, end conditions, the lift
``smoothing``      penalised least squares on the frames, levels that must show no harm
``outliers``       frames judged against their neighbours before any fit
``keyframes``      the fewest keys within a tolerance of a smoothed path
``torch_backend``  the smoothing loop on torch tensors (optional extra)
``batch``          :func:`fit_many` over worker processes or a dask cluster
``reports``        :class:`FitReport` and its parts: what a fit did (``path.report``)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camsmooth.lazy import lazy_attributes

if TYPE_CHECKING:
    from camsmooth.fitting.interpolate import clock_offset, close_loop, fit, select_keys
    from camsmooth.fitting.reports import FitReport, KeyframeReport, NoHarmCheck, RelaxReport, SmoothingReport

__all__ = [
    "FitReport",
    "NoHarmCheck",
    "KeyframeReport",
    "RelaxReport",
    "SmoothingReport",
    "clock_offset",
    "close_loop",
    "fit",
    "select_keys",
]

# Loaded on first use, as the package's own front door (camsmooth) does.
_LAZY = {
    "clock_offset": "interpolate",
    "close_loop": "interpolate",
    "fit": "interpolate",
    "select_keys": "interpolate",
    "FitReport": "reports",
    "KeyframeReport": "reports",
    "NoHarmCheck": "reports",
    "RelaxReport": "reports",
    "SmoothingReport": "reports",
}

__getattr__ = lazy_attributes(__name__, _LAZY)
