"""camsmooth: smooth camera trajectories for vision data.

Shoemake's spherical Bezier orientation curves (SIGGRAPH 1985) with positions on the same
knots, fitted to COLMAP or AprilTag poses and sampled into fly-throughs.

Conventions (binding; DESIGN.md): quaternions ``(w, x, y, z)``, Hamilton product, unit norm;
poses world_from_cam (rotation ``R_wc``, camera centre ``c``); camera axes x right, y down,
z forward; time in seconds; radians in the API, degrees on the command line.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import CamsmoothError, InputError
from .fitting import fit
from .io import read, write
from .lift import LiftReport, lift
from .path import PosePath
from .timebase import TimeOrigin
from .trajectory import Camera, Trajectory

__all__ = [
    "__version__",
    "Camera",
    "CamsmoothError",
    "InputError",
    "PosePath",
    "TimeOrigin",
    "LiftReport",
    "Trajectory",
    "fit",
    "lift",
    "read",
    "write",
]

