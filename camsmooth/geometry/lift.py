"""Hemisphere lift (Shoemake 1985, section 3.4).

``q`` and ``-q`` are the same rotation; an interpolating curve must not jump between them.
The lift walks the sequence and gives each quaternion the sign nearer its predecessor, so
small rotation steps become small steps on S^3. It also reports where that choice was
uncertain: a step near 180 degrees (the two signs are nearly equally near) or a long gap.
:func:`hemisphere_signs` is the sign choice alone, in any array namespace: the lift, the
curves' tensor path and the smoothing loop all take their signs from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.quaternion import QuatArray
from camsmooth.summaries import summary_repr, summary_str
from camsmooth.wording import count, plural


@dataclass(frozen=True)
class LiftReport:
    """What the lift did and what it could not be sure of.

    ``flipped``: indices whose sign was changed. ``ambiguous``: indices ``i`` whose step
    from ``i - 1`` is within ``ambiguous_deg`` of 180 degrees of rotation, where either sign
    is about as near. ``gaps``: indices ``i`` whose time step from ``i - 1`` exceeds
    ``gap_factor`` times the median step. ``step_deg``: the rotation angle of every step.
    """

    flipped: NDArray[np.intp]
    ambiguous: NDArray[np.intp]
    gaps: NDArray[np.intp]
    step_deg: NDArray[np.float64]

    def summary(self) -> str:
        parts = [f"{count(len(self.flipped), 'sign flip')} corrected"]
        if len(self.ambiguous):
            parts.append(f"{count(len(self.ambiguous), 'step')} near 180 deg (ambiguous) at "
                         f"{_few(self.ambiguous)}")
        if len(self.gaps):
            parts.append(f"{count(len(self.gaps), 'large time gap')} before "
                         f"{plural('frame', len(self.gaps))} {_few(self.gaps)}")
        return "; ".join(parts)

    __repr__ = summary_repr  # the summary on one line, never the arrays
    __str__ = summary_str

    def counts(self) -> str:
        """The counts alone, in one clause: ``"N quaternion signs corrected"``, then the
        ambiguous steps and the large time gaps when there are any."""
        text = f"{count(len(self.flipped), 'quaternion sign')} corrected"
        if len(self.ambiguous):
            text += f", {count(len(self.ambiguous), 'step')} near 180 deg (ambiguous)"
        if len(self.gaps):
            text += f", {count(len(self.gaps), 'large time gap')}"
        return text

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types: the flipped, ambiguous and gap indices, and the largest step (deg)."""
        return {
            "flipped": [int(i) for i in self.flipped],
            "ambiguous": [int(i) for i in self.ambiguous],
            "gaps": [int(i) for i in self.gaps],
            "max_step_deg": float(self.step_deg.max()) if len(self.step_deg) else 0.0,
        }


def _few(idx: NDArray[np.intp], n: int = 5) -> str:
    s = ", ".join(str(int(i)) for i in idx[:n])
    return s + (", ..." if len(idx) > n else "")


def hemisphere_signs(q: QuatArray) -> QuatArray:
    """``+1`` or ``-1`` per quaternion of a sequence ``(N >= 1, 4)``: the signs that lift it.

    The first keeps its sign; key ``n`` flips when an odd number of the steps up to it have a
    negative dot product, so the sign is ``(-1)**(count of negative steps)``: no Python loop.
    NumPy arrays or torch tensors (the signs are constants: gradients pass through ``q * s``).
    """
    xp = qt.namespace(q)
    if xp is np:  # einsum: the dot products the lift has always taken, bit for bit
        flips = np.cumsum(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0)
    else:
        flips = xp.cumulative_sum(xp.astype(xp.sum(q[1:] * q[:-1], axis=-1) < 0, q.dtype))
    # flips are small whole numbers, exact in floating point
    return xp.concat([xp.ones_like(q[:1, 0]), 1.0 - 2.0 * (flips % 2.0)])


def lift(
    quaternions: ArrayLike,
    times: ArrayLike | None = None,
    *,
    ambiguous_deg: float = 10.0,
    gap_factor: float = 5.0,
) -> tuple[NDArray[np.float64], LiftReport]:
    """Lift ``quaternions (N, 4)`` onto one consistent hemisphere chain.

    The first quaternion keeps its sign; each next one takes the sign with the non-negative
    dot product with its (already lifted) predecessor (:func:`hemisphere_signs`). Returns the
    lifted array and a :class:`LiftReport`.

    Parameters
    ----------
    quaternions : array_like, shape (N, 4)
        Unit quaternions ``(w, x, y, z)``, in order.
    times : array_like of float, shape (N,), optional
        Their times (seconds), only to report large gaps; ``None``: no gap report.
    ambiguous_deg : float, default 10.0
        A step within this many degrees of a half turn is reported as ambiguous (either sign
        is about as near).
    gap_factor : float, default 5.0
        A time step longer than this many median steps is reported as a gap.

    Returns
    -------
    lifted : ndarray, shape (N, 4)
        The same rotations, each quaternion's sign chosen as above (a new array).
    report : LiftReport
        The indices flipped, the ambiguous steps, the gaps and every step's angle (degrees).

    Raises
    ------
    ValueError
        ``quaternions`` is not an ``(N, 4)`` array.

    Examples
    --------
    Three steps of 0.2 rad about z, the second quaternion with the other sign (the same
    rotation, as a matrix-to-quaternion converter may give it):

    >>> import numpy as np
    >>> import camsmooth
    >>> half = 0.1 * np.arange(3)
    >>> q = np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=1)
    >>> q[1] *= -1
    >>> lifted, report = camsmooth.lift(q)
    >>> report.flipped.tolist()
    [1]
    >>> bool(np.allclose(lifted[1], -q[1]))
    True
    >>> report.step_deg.round(4).tolist()  # 0.2 rad = 11.4592 deg
    [11.4592, 11.4592]
    >>> report.ambiguous.tolist(), report.gaps.tolist()  # no step near a half turn, no times
    ([], [])
    """
    q = qt.asquat(quaternions)
    if q.ndim != 2:
        raise ValueError(f"lift expects (N, 4) quaternions, got shape {q.shape}")
    n = len(q)
    if n == 0:
        empty = np.zeros(0, dtype=np.intp)
        return q.copy(), LiftReport(empty, empty, empty, np.zeros(0))
    sign = hemisphere_signs(q)
    lifted = q * sign[:, None]
    step_deg = np.degrees(qt.angle(q[1:], q[:-1]))
    flipped = np.flatnonzero(sign < 0)
    ambiguous = np.flatnonzero(step_deg > 180.0 - ambiguous_deg) + 1
    gaps = np.zeros(0, dtype=np.intp)
    if times is not None and n > 2:
        dt = np.diff(np.asarray(times, dtype=np.float64))
        med = np.median(dt)
        if med > 0:
            gaps = np.flatnonzero(dt > gap_factor * med) + 1
    return lifted, LiftReport(flipped, ambiguous, gaps, step_deg)
