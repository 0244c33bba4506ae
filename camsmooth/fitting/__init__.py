"""From poses to a path: interpolation, smoothing, keyframes, many trajectories at once.

``interpolate``    :func:`fit`, the entry point: keys, end conditions, the lift
``smoothing``      penalised least squares on the frames, levels that must show no harm
``outliers``       frames judged against their neighbours before any fit
``keyframes``      the fewest keys within a tolerance of a smoothed path
``torch_backend``  the smoothing loop on torch tensors (optional extra)
``batch``          :func:`fit_many` over worker processes or a dask cluster
``reports``        :class:`FitReport` and its parts: what a fit did (``path.report``)
"""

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
