"""Noise models: turn a ground-truth trajectory into observations as real trackers give them.

Units (also the command line's): angles in **degrees** in :class:`NoiseModel` (the API's one
exception, so that the model reads like the flags and ``scene.json``), distances in metres,
times in seconds, fractions in ``[0, 1]``. Everything is drawn from ``numpy.random`` with a
seed, vectorised, and labelled so tests can check what a smoother did with each frame.

Applied in this order:

1. ``rotation_deg``: isotropic rotation noise: each pose is right-multiplied (in the camera
   frame) by ``exp(w)`` with the rotation vector ``w ~ N(0, sigma^2 I3)``, sigma in degrees
   per axis (so the RMS rotation angle is ``sqrt(3) sigma``).
2. ``position_m``: isotropic position noise, ``N(0, sigma^2 I3)`` metres per axis.
3. ``outlier_fraction`` of the frames (chosen at random) get an extra rotation of exactly
   ``outlier_rotation_deg`` about a uniformly random axis and a displacement of exactly
   ``outlier_position_m`` in a uniformly random direction.
4. ``planar_flip_fraction``: the planar-pose ambiguity of a single square tag (the second
   IPPE solution): the camera swings about the point it looks at (``pivots``, or the point
   ``flip_depth_m`` ahead on its optical axis) by ``planar_flip_deg`` about a random axis
   perpendicular to the line of sight. The pivot stays where it projects in the image; the
   pose is wrong by a rotation and the matching translation.
5. ``sign_flip_fraction``: the quaternion is negated (the same rotation, as a matrix-to-
   quaternion converter that picks any sign produces).
6. ``time_jitter_s``: timestamps get ``N(0, sigma^2)`` seconds, clipped to +-0.45 of the
   shortest frame interval so the order stays strictly increasing. The pose is still the true
   one at the true time: only the recorded time is wrong.
7. ``drop_fraction`` of the frames vanish at random, and ``gaps`` runs of ``gap_s`` seconds
   each vanish whole (dropped frames; the returned ``kept`` indexes the survivors).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.synth.scenes import random_generator
from camsmooth.trajectory import Trajectory

__all__ = ["NoiseModel", "NoisyTrajectory", "apply_noise", "random_unit_vectors"]


@dataclass(frozen=True)
class NoiseModel:
    """Parameters of :func:`apply_noise`; see the module docstring for each unit."""

    rotation_deg: float = 0.0
    position_m: float = 0.0
    outlier_fraction: float = 0.0
    outlier_rotation_deg: float = 20.0
    outlier_position_m: float = 0.5
    planar_flip_fraction: float = 0.0
    planar_flip_deg: float = 30.0
    flip_depth_m: float = 2.0
    sign_flip_fraction: float = 0.0
    time_jitter_s: float = 0.0
    drop_fraction: float = 0.0
    gaps: int = 0
    gap_s: float = 1.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not np.isfinite(v) or v < 0:
                raise CamsmoothError(f"noise {f.name} must be a finite number >= 0, got {v}")
        for name in ("outlier_fraction", "planar_flip_fraction", "sign_flip_fraction",
                     "drop_fraction"):
            if getattr(self, name) > 1:
                v = getattr(self, name)
                raise CamsmoothError(f"noise {name} is a fraction in [0, 1], got {v}")
        if self.drop_fraction >= 1:
            raise CamsmoothError("noise drop_fraction must be below 1 (some frames must remain)")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True, eq=False)
class NoisyTrajectory:
    """The noisy observations and what was done to each frame.

    ``trajectory``: the surviving noisy poses. ``kept``: their indices in the ground truth.
    Boolean masks over the *ground-truth* frames: ``outliers``, ``planar_flips``,
    ``sign_flips``, ``dropped``. ``time_offsets_s``: recorded minus true time, per
    ground-truth frame.
    """

    trajectory: Trajectory
    kept: NDArray[np.intp]
    outliers: NDArray[np.bool_]
    planar_flips: NDArray[np.bool_]
    sign_flips: NDArray[np.bool_]
    dropped: NDArray[np.bool_]
    time_offsets_s: NDArray[np.float64]

    def summary(self) -> dict[str, int]:
        return {
            "frames": len(self.dropped),
            "kept": int(len(self.kept)),
            "dropped": int(self.dropped.sum()),
            "outliers": int(self.outliers.sum()),
            "planar_flips": int(self.planar_flips.sum()),
            "sign_flips": int(self.sign_flips.sum()),
        }


def random_unit_vectors(rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    """``n`` directions uniform on the unit sphere, ``(n, 3)``."""
    v = rng.normal(size=(n, 3))
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(norm > 0, norm, 1.0)


def _pick(rng: np.random.Generator, n: int, fraction: float) -> NDArray[np.bool_]:
    """Exactly ``round(fraction n)`` frames at random, as a mask."""
    mask = np.zeros(n, bool)
    k = int(round(fraction * n))
    if k:
        mask[rng.choice(n, size=k, replace=False)] = True
    return mask


def apply_noise(
    traj: Trajectory,
    model: NoiseModel,
    *,
    seed: int = 0,
    pivots: ArrayLike | None = None,
) -> NoisyTrajectory:
    """Apply ``model`` to the ground truth ``traj``; deterministic in ``seed``.

    ``pivots (N, 3)``: the world point each camera looks at (a tag, a scene target), used as
    the centre of planar flips; by default the point ``model.flip_depth_m`` ahead on the
    optical axis. Names and cameras of surviving frames are kept.

    Parameters
    ----------
    traj : Trajectory
        The ground truth (world_from_cam, seconds, metres).
    model : NoiseModel
        What to do to it (angles in degrees; see the module docstring for each step).
    seed : int, default 0
        Seed of the random draws; every draw is made whatever the model, so changing one
        parameter leaves the others' draws as they were.
    pivots : array_like of float, shape (N, 3), optional
        The point each camera looks at (world, metres), the centre of its planar flip.

    Returns
    -------
    NoisyTrajectory
        The noisy ``trajectory`` of the surviving frames, their indices ``kept`` in
        ``traj``, and masks over ``traj``'s frames of what was done to each.

    Raises
    ------
    CamsmoothError
        An empty ``traj``; ``pivots`` of the wrong shape. (:class:`NoiseModel` refuses
        negative values and fractions above 1 when it is made.)

    Examples
    --------
    One centimetre of noise per axis on a 31-frame orbit, and a tenth of the frames dropped
    (exactly ``round(0.1 * 31)`` = 3):

    >>> import numpy as np
    >>> from camsmooth.synth import make_scene
    >>> from camsmooth.synth.noise import NoiseModel, apply_noise
    >>> truth = make_scene("orbit", duration=1.0, n_points=10).trajectory
    >>> noisy = apply_noise(truth, NoiseModel(position_m=0.01, drop_fraction=0.1), seed=1)
    >>> len(noisy.trajectory), int(noisy.dropped.sum())
    (28, 3)
    >>> error = noisy.trajectory.positions - truth.positions[noisy.kept]
    >>> bool(0.005 < error.std() < 0.02)
    True

    Sign flips change the quaternions, not the rotations:

    >>> flipped = apply_noise(truth, NoiseModel(sign_flip_fraction=0.2), seed=1)
    >>> int(flipped.sign_flips.sum())
    6
    >>> dots = np.sum(flipped.trajectory.quaternions * truth.quaternions, axis=1)
    >>> bool(np.allclose(np.abs(dots), 1.0)), bool((dots[flipped.sign_flips] < 0).all())
    (True, True)
    """
    n = len(traj)
    if n == 0:
        raise CamsmoothError("cannot add noise to an empty trajectory")
    rng = random_generator(seed)
    q = traj.quaternions.copy()
    p = traj.positions.copy()
    # Every draw happens whatever the parameters, so one parameter's value does not change
    # the random numbers another gets.
    w = rng.normal(size=(n, 3)) * np.radians(model.rotation_deg)
    dp = rng.normal(size=(n, 3)) * model.position_m
    outliers = _pick(rng, n, model.outlier_fraction)
    out_axis = random_unit_vectors(rng, n)
    out_dir = random_unit_vectors(rng, n)
    flips = _pick(rng, n, model.planar_flip_fraction)
    flip_dir = random_unit_vectors(rng, n)
    signs = _pick(rng, n, model.sign_flip_fraction)
    jitter = rng.normal(size=n) * model.time_jitter_s
    drops = _pick(rng, n, model.drop_fraction)
    gap_starts = rng.uniform(traj.times[0], traj.times[-1], size=model.gaps)

    # 1-2: Gaussian noise (rotation in the camera frame, position in the world).
    if model.rotation_deg > 0:
        q = qt.multiply(q, rt.quat_from_rotvec(w))
    if model.position_m > 0:
        p = p + dp
    # 3: outliers.
    if outliers.any():
        k = outliers
        q[k] = qt.multiply(rt.quat_from_axis_angle(out_axis[k], np.radians(
            model.outlier_rotation_deg)), q[k])
        p[k] = p[k] + model.outlier_position_m * out_dir[k]
    # 4: planar flips: rotate the camera about the pivot, axis perpendicular to the sight line.
    if flips.any():
        k = flips
        if pivots is None:
            piv = p[k] + model.flip_depth_m * qt.rotate(q[k], np.array([0.0, 0.0, 1.0]))
        else:
            piv = np.asarray(pivots, float)
            if piv.shape != (n, 3):
                raise CamsmoothError(f"pivots must have shape ({n}, 3), got {piv.shape}")
            piv = piv[k]
        sight = piv - p[k]
        sight /= np.linalg.norm(sight, axis=1, keepdims=True)
        axis = np.cross(sight, flip_dir[k])
        bad = np.linalg.norm(axis, axis=1) < 1e-9
        axis[bad] = np.cross(sight[bad], [1.0, 0.0, 0.0])
        g = rt.quat_from_axis_angle(axis, np.radians(model.planar_flip_deg))
        q[k] = qt.multiply(g, q[k])
        p[k] = piv + qt.rotate(g, p[k] - piv)
    # 5: sign flips.
    q[signs] = -q[signs]
    # 6: timestamp jitter, order kept.
    t = traj.times.copy()
    if n > 1 and model.time_jitter_s > 0:
        lim = 0.45 * float(np.min(np.diff(t)))
        jitter = np.clip(jitter, -lim, lim)
    else:
        jitter = np.zeros(n)
    t = t + jitter
    # 7: dropped frames and gaps.
    dropped = drops.copy()
    for s in gap_starts:  # a handful of gaps: one vectorised mask each
        dropped |= (traj.times >= s) & (traj.times < s + model.gap_s)
    kept = np.flatnonzero(~dropped)
    if len(kept) == 0:
        raise CamsmoothError("the noise model dropped every frame")
    out = Trajectory(
        t[kept], q[kept], p[kept],
        names=None if traj.names is None else [traj.names[i] for i in kept],
        cameras=None if traj.cameras is None else [traj.cameras[i] for i in kept],
        metadata={**traj.metadata, "noise": model.to_dict(), "noise_seed": int(seed)},
        time_origin=traj.time_origin,
    )
    return NoisyTrajectory(out, kept, outliers, flips, signs, dropped, jitter)
