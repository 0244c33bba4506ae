"""camsmooth: smooth camera trajectories for vision data.

Shoemake's spherical Bezier orientation curves (SIGGRAPH 1985) with positions on the same
knots, fitted to COLMAP or AprilTag poses and sampled into fly-throughs.

Conventions (binding; docs/conventions.md): quaternions ``(w, x, y, z)``, Hamilton product, unit norm;
poses world_from_cam (rotation ``R_wc``, camera centre ``c``); camera axes x right, y down,
z forward; time in seconds; radians in the API, degrees on the command line.
"""

from __future__ import annotations

__version__ = "0.1.0"

from typing import TYPE_CHECKING

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.lazy import lazy_attributes

if TYPE_CHECKING:
    from camsmooth.curves.path import PosePath
    from camsmooth.evaluation import evaluate
    from camsmooth.fitting.batch import fit_many
    from camsmooth.fitting.interpolate import fit
    from camsmooth.fitting.reports import FitReport
    from camsmooth.geometry.lift import LiftReport, lift
    from camsmooth.io import read, write
    from camsmooth.timebase import TimeOrigin
    from camsmooth.trajectory import Camera, PointCloud, Trajectory

__all__ = [
    "__version__",
    "Camera",
    "FitReport",
    "CamsmoothError",
    "InputError",
    "PointCloud",
    "PosePath",
    "TimeOrigin",
    "LiftReport",
    "Trajectory",
    "evaluate",
    "fit",
    "fit_many",
    "lift",
    "read",
    "write",
]


# Loaded on first use, so that ``import camsmooth.errors`` (the command line's --help, a
# worker process) does not pay for numpy and scipy.
_LAZY = {
    "Camera": "trajectory", "PointCloud": "trajectory", "Trajectory": "trajectory",
    "PosePath": "curves.path", "TimeOrigin": "timebase",
    "LiftReport": "geometry.lift", "lift": "geometry.lift", "fit": "fitting.interpolate",
    "fit_many": "fitting.batch", "read": "io", "write": "io", "FitReport": "fitting.reports",
    "evaluate": "evaluation",
}


__getattr__ = lazy_attributes(__name__, _LAZY)
