"""The option strings of fitting, declared once as ``Literal`` types (used in signatures).

Each ``*_CHOICES`` tuple lists the values of its type, in the order error messages give them.
"""

from __future__ import annotations

from typing import Literal, get_args

EndCondition = Literal["natural", "clamped", "closed"]
"""How a path ends: free (``natural``), at rest (``clamped``) or a loop (``closed``)."""

SmoothEnd = Literal["natural", "clamped"]
"""The end conditions smoothing supports (a smoothed loop is not supported)."""

PositionTangents = Literal["bessel", "pchip", "spline"]
"""Tangents of the position curve (see :mod:`camsmooth.curves.hermite`)."""

Curve = Literal["bezier", "c2"]
"""The orientation curve: Shoemake's C1 spherical Bezier (``bezier``), or the C2 one of
:mod:`camsmooth.curves.c2` (``c2``, with C2 cubic-spline positions by default)."""

SmoothFrame = Literal["world", "camera"]
"""What smoothing smooths for positions: camera centres in the world, or the translation in
the camera frame (``t = -R_cw c``)."""

GapMode = Literal["split", "bridge"]
"""What a path does at a long gap in time: ``split`` (each side fitted on its own, the path
crossing on the geodesic between the gap's ends) or ``bridge`` (one C1 curve across)."""

Part = Literal["rotation", "position"]
"""The two parts of a pose that are fitted, each at its own level."""

LevelChoice = Literal["cross-validation", "given"]
"""How the smoothing levels were chosen."""

END_CHOICES: tuple[str, ...] = get_args(EndCondition)
SMOOTH_END_CHOICES: tuple[str, ...] = get_args(SmoothEnd)
TANGENT_CHOICES: tuple[str, ...] = get_args(PositionTangents)
CURVE_CHOICES: tuple[str, ...] = get_args(Curve)
FRAME_CHOICES: tuple[str, ...] = get_args(SmoothFrame)
GAP_CHOICES: tuple[str, ...] = get_args(GapMode)

__all__ = [
    "CURVE_CHOICES",
    "END_CHOICES",
    "FRAME_CHOICES",
    "GAP_CHOICES",
    "SMOOTH_END_CHOICES",
    "TANGENT_CHOICES",
    "Curve",
    "EndCondition",
    "GapMode",
    "LevelChoice",
    "Part",
    "PositionTangents",
    "SmoothEnd",
    "SmoothFrame",
]
