"""The two orientation curves on knots, by name: ``bezier`` (Shoemake's C1 spherical Bezier,
the default) and ``c2`` (the same segments with control points solved for continuous angular
acceleration, :mod:`camsmooth.curves.c2`), with the position tangents that go with each."""

from __future__ import annotations

from numpy.typing import ArrayLike

from camsmooth.curves.c2 import C2SphericalBezier
from camsmooth.curves.sbezier import SphericalBezier
from camsmooth.errors import CamsmoothError
from camsmooth.geometry.quaternion import QuatLike
from camsmooth.vocabulary import CURVES

#: The position tangents of each curve when none are asked for: C1 Bessel with C1 Shoemake,
#: the C2 cubic spline with the C2 curve.
DEFAULT_TANGENTS = {"bezier": "bessel", "c2": "spline"}


def orientation_curve(times: QuatLike, quaternions: QuatLike, end: str = "natural",
                      curve: str = "bezier", breaks: ArrayLike | None = None) -> SphericalBezier:
    """The orientation curve named ``curve`` through ``quaternions`` at ``times`` (seconds);
    ``breaks``: segments bridged as gaps (:mod:`camsmooth.curves.gaps`)."""
    if curve == "bezier":
        return SphericalBezier(times, quaternions, end, breaks)
    if curve == "c2":
        return C2SphericalBezier(times, quaternions, end, breaks)
    raise CamsmoothError(f"unknown curve {curve!r}; choose one of {', '.join(CURVES)}")


def curve_name(orientation: SphericalBezier) -> str:
    """The name of an orientation curve's construction (``bezier`` or ``c2``)."""
    return "c2" if isinstance(orientation, C2SphericalBezier) else "bezier"
