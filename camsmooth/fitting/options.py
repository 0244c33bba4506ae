"""The option strings of fitting, declared once as ``Literal`` types (used in signatures).

Each ``*_CHOICES`` tuple lists the values of its type, in the order error messages give them.
"""

from __future__ import annotations

from typing import Literal, get_args

EndCondition = Literal["natural", "clamped", "closed"]
"""How a path ends: free (``natural``), at rest (``clamped``) or a loop (``closed``)."""

SmoothEnd = Literal["natural", "clamped"]
"""The end conditions smoothing supports (a smoothed loop is not supported)."""

PositionTangents = Literal["bessel", "pchip"]
"""Tangents of the position curve (see :mod:`camsmooth.curves.hermite`)."""

SmoothFrame = Literal["world", "camera"]
"""What smoothing smooths for positions: camera centres in the world, or the translation in
the camera frame (``t = -R_cw c``)."""

Part = Literal["rotation", "position"]
"""The two parts of a pose that are fitted, each at its own level."""

LevelChoice = Literal["cross-validation", "given"]
"""How the smoothing levels were chosen."""

END_CHOICES: tuple[str, ...] = get_args(EndCondition)
SMOOTH_END_CHOICES: tuple[str, ...] = get_args(SmoothEnd)
TANGENT_CHOICES: tuple[str, ...] = get_args(PositionTangents)
FRAME_CHOICES: tuple[str, ...] = get_args(SmoothFrame)

__all__ = [
    "END_CHOICES",
    "FRAME_CHOICES",
    "SMOOTH_END_CHOICES",
    "TANGENT_CHOICES",
    "EndCondition",
    "LevelChoice",
    "Part",
    "PositionTangents",
    "SmoothEnd",
    "SmoothFrame",
]
