"""Smoothing noisy poses: a penalised, robust least-squares fit that must prove it did no harm.

Interpolating noisy poses (the paper's method) reproduces the noise. Here the keys of the
path sit on the frames' own times (every ``knot_step`` frames, the frames on both sides of
every gap always among them) and their values are chosen to fit the frames in the
least-squares sense with a roughness penalty, robustly:

* **Positions**: the C1 Hermite curve with Bessel tangents is linear in its key values, so
  ``p(t_i) = sum_k B_ik P_k`` with a banded ``B``. The fit minimises
  ``sum_i w_i |p(t_i) - y_i|^2 + lam * sum_r h_r |D3 P|_r^2`` where ``D3`` is the third
  divided difference of the keys on their (irregular) times: about ``lam`` times the
  integral of the squared jerk. Penalising jerk rather than acceleration leaves steady turns
  alone. The normal equations are banded: O(N) work and memory (:mod:`.banded`).
* **Orientations**: the same problem on the rotation group, by Gauss-Newton in the tangent
  spaces of the current keys (:mod:`.rotations`).
* **Gaps**: a step longer than :data:`~camsmooth.curves.gaps.GAP_FACTOR` times the median
  step splits the fit: no penalty row spans it, so each side is smoothed on its own, and the
  path crosses the gap on the geodesic between its ends (:mod:`camsmooth.curves.gaps`).
* **Robustness**: outliers are found before any fit, each frame against its neighbours
  (:mod:`camsmooth.fitting.outliers`), then as spikes against a pilot fit
  (:mod:`.screening`); rejected frames are bridged by the curve through the kept frames at a
  small weight.

The level is a time scale ``tau`` in seconds: motions with periods shorter than ``tau`` are
attenuated by more than half. ``auto`` picks it per part (rotation, position) by
cross-validation, lowers it while the residuals exceed the noise (the discrepancy principle)
and relaxes the penalty where the residuals look like motion (:mod:`.levels`). Then it must
show that it did no harm (:mod:`.no_harm`): the smoothed part predicts held-out frames
better than plain interpolation of the raw ones, its residuals are no larger than the noise
and not correlated in time the way removed motion is. A part that fails is held back: the
path interpolates its kept frames, and the report says why in one line. Level 0
interpolates every kept frame.

Modules, in the order of the data flow: :mod:`.banded` (linear algebra), :mod:`.robust`
(scales and weights), :mod:`.rotations` (the fit on the group), :mod:`.smoother` (one knot
grid, both fits, cross-validation), :mod:`.parts` (rotation and position as one strategy
type), :mod:`.screening`, :mod:`.levels`, :mod:`.no_harm`, :mod:`.fit` (the pipeline).
"""

from camsmooth.fitting.smoothing.banded import (
    BandScatter,
    Basis,
    PenalisedSystem,
    difference_operator,
    hermite_basis,
)
from camsmooth.fitting.smoothing.fit import SmoothOptions, smooth_fit
from camsmooth.fitting.smoothing.robust import robust_sigma, tukey_weights
from camsmooth.fitting.smoothing.rotations import (
    FrameCurve,
    GaussNewtonResult,
    KeyedCurve,
    TangentSolver,
    gauss_newton_rotations,
    key_roughness,
)
from camsmooth.fitting.smoothing.smoother import (
    FOLDS,
    CrossValidation,
    FitResult,
    Smoother,
    frame_knots,
    level_to_lambda,
    make_knots,
)

__all__ = [
    "FOLDS",
    "BandScatter",
    "Basis",
    "CrossValidation",
    "FitResult",
    "FrameCurve",
    "GaussNewtonResult",
    "KeyedCurve",
    "PenalisedSystem",
    "SmoothOptions",
    "Smoother",
    "TangentSolver",
    "difference_operator",
    "frame_knots",
    "gauss_newton_rotations",
    "hermite_basis",
    "key_roughness",
    "level_to_lambda",
    "make_knots",
    "robust_sigma",
    "smooth_fit",
    "tukey_weights",
]
