"""Rotation and position as one strategy type: what differs between the two parts of a pose.

Every stage after screening (level choice, relaxation, the no-harm checks, the spike test)
treats the two parts alike through :class:`PartModel`: fit at a level, the residual vectors
and fitted values at the samples, frame-to-frame increments, and cross-validation. Rotation
residuals and increments are rotation vectors in radians (body frame), positions in metres.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.fitting.outliers import rotation_steps
from camsmooth.fitting.smoothing.smoother import CrossValidation, FitResult, Smoother
from camsmooth.vocabulary import Part

Array = NDArray[np.float64]

MIN_LEVEL = 1e-9  # s: level 0 is fitted at this level (the penalty then only breaks ties)


class PartModel:
    """One part of a pose (base class: the two instances are :data:`ROTATION`, :data:`POSITION`)."""

    name: Part
    unit: str  # of the report's noise and moves: "deg" or "m"
    scale: float  # from the part's internal unit (rad or m) to ``unit``

    def fit(self, sm: Smoother, tau: float, w: Array, keys0: Array | None = None) -> FitResult:
        """The (non-robust) fit at level ``tau`` (s) with sample weights ``w``."""
        raise NotImplementedError

    def residuals(self, sm: Smoother, fit: FitResult) -> Array:
        """Residual vectors ``(N, 3)`` of ``fit`` at the samples (fit minus data)."""
        raise NotImplementedError

    def values(self, sm: Smoother, fit: FitResult) -> Array:
        """The fitted values at the samples (quaternions ``(N, 4)`` or positions ``(N, 3)``)."""
        raise NotImplementedError

    def data(self, sm: Smoother) -> Array:
        """The observed values at the samples."""
        raise NotImplementedError

    def steps(self, values: Array) -> Array:
        """Frame-to-frame increments ``(N-1, 3)`` of values."""
        raise NotImplementedError

    def cross_validation(self, sm: Smoother, fit: FitResult, w: Array,
                         scored: NDArray[np.bool_] | None) -> CrossValidation:
        """Held-out errors of this part at any level, linearised at ``fit``."""
        raise NotImplementedError


class RotationPart(PartModel):
    name: Part = "rotation"
    unit = "deg"
    scale = float(np.degrees(1.0))

    def fit(self, sm: Smoother, tau: float, w: Array, keys0: Array | None = None) -> FitResult:
        assert keys0 is not None, "a rotation fit starts from keys"
        return sm.fit_rotations(max(tau, MIN_LEVEL), keys0, w, robust=False)

    def residuals(self, sm: Smoother, fit: FitResult) -> Array:
        return sm.rotation_frames(fit)[0]

    def values(self, sm: Smoother, fit: FitResult) -> Array:
        return sm.rotation_frames(fit)[1]

    def data(self, sm: Smoother) -> Array:
        return sm.q

    def steps(self, values: Array) -> Array:
        return rotation_steps(values)

    def cross_validation(self, sm: Smoother, fit: FitResult, w: Array,
                         scored: NDArray[np.bool_] | None) -> CrossValidation:
        return sm.rotation_cross_validation(fit.keys, w, scored)


class PositionPart(PartModel):
    name: Part = "position"
    unit = "m"
    scale = 1.0

    def fit(self, sm: Smoother, tau: float, w: Array, keys0: Array | None = None) -> FitResult:
        return sm.fit_positions(max(tau, MIN_LEVEL), w, robust=False)

    def residuals(self, sm: Smoother, fit: FitResult) -> Array:
        return sm.system.predict(fit.keys) - sm.p

    def values(self, sm: Smoother, fit: FitResult) -> Array:
        return sm.system.predict(fit.keys)

    def data(self, sm: Smoother) -> Array:
        return sm.p

    def steps(self, values: Array) -> Array:
        return np.diff(values, axis=0)

    def cross_validation(self, sm: Smoother, fit: FitResult, w: Array,
                         scored: NDArray[np.bool_] | None) -> CrossValidation:
        return sm.position_cross_validation(w, scored)


ROTATION = RotationPart()
POSITION = PositionPart()
PARTS: dict[str, PartModel] = {"rotation": ROTATION, "position": POSITION}

__all__ = ["MIN_LEVEL", "PARTS", "POSITION", "ROTATION", "PartModel", "PositionPart", "RotationPart"]
