"""Robust scales and weights: Tukey's biweight, the median noise scale, clipped residuals."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.fitting.outliers import MAXWELL_MEDIAN, TUKEY_C

Array = NDArray[np.float64]


INCONSISTENT_DEG = 15.0  # residual noise per axis beyond which there is no motion to smooth
MAX_REJECT = 0.2  # never reject more than about this fraction: beyond it, the model is off


def tukey_weights(r: Array, sigma: float) -> Array:
    """Tukey's biweight of residual norms ``r`` at scale ``sigma``: zero beyond
    ``TUKEY_C sigma``, or beyond 1.5 times the 80th percentile of ``r`` if that is larger
    (when a fifth of the frames look like outliers, the motion, not the frames, is what
    the fit misses: sparse, jerky real data)."""
    cut = max(TUKEY_C * sigma, 1.5 * float(np.quantile(r, 1.0 - MAX_REJECT)) if len(r) else 0.0, 1e-300)
    x = r / cut
    return np.where(x < 1.0, (1.0 - x * x) ** 2, 0.0)


def robust_sigma(r: Array, w: Array | None = None) -> float:
    """Per-axis noise scale from residual norms (median over the currently kept frames)."""
    keep = r if w is None else r[w > 0]
    if len(keep) == 0:
        return 0.0
    return float(np.median(keep)) / MAXWELL_MEDIAN


DISCREPANCY = 1.5  # a fit whose residuals exceed this many noise sigmas cuts real motion


CLIP_SIGMAS = 3.0 * np.sqrt(3.0)  # residual norms are clipped here for the level checks


def clipped(e: Array, sigma: float) -> Array:
    """Residual vectors with norms clipped at ``CLIP_SIGMAS sigma``: one frame the neighbour
    test let through cannot swing a level check; many frames off the same way still do."""
    if not sigma > 0:  # accurate input: nothing to clip against
        return e
    r = np.linalg.norm(e, axis=1, keepdims=True)
    cap = CLIP_SIGMAS * sigma
    return e * np.minimum(1.0, cap / np.maximum(r, 1e-300))


def running_median(x: Array, width: int) -> Array:
    """Median over a centred window of ``width`` samples, per column (edges: shrinking window)."""
    from scipy.ndimage import median_filter

    return median_filter(x, size=(width, 1), mode="nearest")


def tukey_reweight(e: Array, w: Array) -> tuple[Array, bool]:
    """Tukey weights of the residual norms at their robust scale, and whether they equal ``w``."""
    r = np.linalg.norm(e, axis=1)
    w_new = tukey_weights(r, robust_sigma(r))
    return w_new, bool(np.allclose(w_new, w, atol=1e-6))
