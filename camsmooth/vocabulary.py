"""The option words of camsmooth, declared once: each as a ``Literal`` type and a tuple.

Layer 0 and plain Python (no numpy), so that the command line's ``choices=`` read the same
tuples as the library without loading it. Each tuple is the ``get_args`` of its type, in the
order that help texts and error messages list the words; the types go in signatures.

Format names are not here: the io format table (:mod:`camsmooth.io.formats`) declares them
with their readers and writers.
"""

from __future__ import annotations

from typing import Literal, get_args

__all__ = [
    "CURVES", "DELTA_UNITS", "END_CONDITIONS", "GAP_MODES", "LEVEL_CHOICES", "PARTS", "PLOT_MODES",
    "POSE_RELATIONS", "SCENE_NAMES", "SMOOTH_END_CONDITIONS", "SMOOTH_FRAMES", "SPEED_MODES",
    "TANGENTS", "Curve", "DeltaUnit", "EndCondition", "GapMode", "LevelChoice", "Part", "PlotMode",
    "PoseRelation", "SceneName", "SmoothEnd", "SmoothFrame", "SpeedMode", "PositionTangents",
]

# -- curves and fitting ---------------------------------------------------------------------

EndCondition = Literal["natural", "clamped", "closed"]
"""How a path ends: free (``natural``), at rest (``clamped``) or a loop (``closed``)."""

SmoothEnd = Literal["natural", "clamped"]
"""The end conditions smoothing supports (a smoothed loop is not supported)."""

Curve = Literal["bezier", "c2"]
"""The orientation curve: Shoemake's C1 spherical Bezier (``bezier``), or the C2 one of
:mod:`camsmooth.curves.c2` (``c2``, with C2 cubic-spline positions by default)."""

PositionTangents = Literal["bessel", "pchip", "spline"]
"""Tangents of the position curve (see :mod:`camsmooth.curves.hermite`)."""

SpeedMode = Literal["rotation", "position", "both"]
"""What constant speed keeps constant: the angular speed (rad/s), the speed (m/s), or
``sqrt(|v|^2 + (L |omega|)^2)`` with a length scale ``L`` (metres per radian)."""

SmoothFrame = Literal["world", "camera"]
"""What smoothing smooths for positions: camera centres in the world, or the translation in
the camera frame (``t = -R_cw c``)."""

GapMode = Literal["split", "bridge"]
"""What a path does at a long gap in time: ``split`` (each side fitted on its own, the path
crossing on the geodesic between the gap's ends) or ``bridge`` (one C1 curve across)."""

Part = Literal["rotation", "position"]
"""The two parts of a pose that are fitted, each at its own level (in the fit report)."""

LevelChoice = Literal["cross-validation", "given"]
"""How the smoothing levels were chosen (in the fit report)."""

# -- evaluation -----------------------------------------------------------------------------

PoseRelation = Literal["trans_part", "angle_deg", "angle_rad", "full"]
"""What an APE or RPE measures of a pose pair, evo's names: ``trans_part`` metres,
``angle_deg`` degrees, ``angle_rad`` radians, ``full`` the unit-less ``|E - I|``."""

PlotMode = Literal["xy", "xz", "yx", "yz", "zx", "zy", "xyz"]
"""evo's plot modes: the two axes drawn (first horizontal), or ``xyz`` in 3D."""

DeltaUnit = Literal["frames", "meters", "degrees", "radians", "seconds"]
"""What an RPE ``delta`` counts between the two poses of a pair, evo's ``Unit`` names: poses
(``frames``), metres travelled (``meters``), the angle turned (``degrees``, ``radians``); and
camsmooth's own ``seconds`` (evo has no time delta)."""

# -- synthetic scenes -----------------------------------------------------------------------

SceneName = Literal["flythrough", "gimbal", "handheld", "orbit", "tags", "turntable"]
"""The built-in synthetic scenes (:mod:`camsmooth.synth`), alphabetically."""

END_CONDITIONS: tuple[str, ...] = get_args(EndCondition)
SMOOTH_END_CONDITIONS: tuple[str, ...] = get_args(SmoothEnd)
CURVES: tuple[str, ...] = get_args(Curve)
TANGENTS: tuple[str, ...] = get_args(PositionTangents)
SPEED_MODES: tuple[str, ...] = get_args(SpeedMode)
SMOOTH_FRAMES: tuple[str, ...] = get_args(SmoothFrame)
GAP_MODES: tuple[str, ...] = get_args(GapMode)
PARTS: tuple[str, ...] = get_args(Part)
LEVEL_CHOICES: tuple[str, ...] = get_args(LevelChoice)
POSE_RELATIONS: tuple[str, ...] = get_args(PoseRelation)
PLOT_MODES: tuple[str, ...] = get_args(PlotMode)
DELTA_UNITS: tuple[str, ...] = get_args(DeltaUnit)
SCENE_NAMES: tuple[str, ...] = get_args(SceneName)
