"""``fit``: from a trajectory of poses to a :class:`PosePath`."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from camsmooth.curves.gaps import gap_segments
from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.kinds import DEFAULT_TANGENTS, orientation_curve
from camsmooth.curves.path import PosePath
from camsmooth.errors import CamsmoothError
from camsmooth.fitting.reports import FitReport
from camsmooth.geometry.lift import lift
from camsmooth.timebase import TimeOrigin, check_fittable
from camsmooth.trajectory import Camera, Trajectory
from camsmooth.vocabulary import (
    CURVES,
    END_CONDITIONS,
    GAP_MODES,
    TANGENTS,
    Curve,
    EndCondition,
    GapMode,
    PositionTangents,
)


def select_keys(traj: Trajectory, keys: str | ArrayLike = "all") -> np.ndarray:
    """Indices of the poses used as keys.

    ``"all"``; ``"every:K"`` (every K-th pose, the last one always included); or an
    explicit array of indices (sorted, unique).
    """
    n = len(traj)
    if isinstance(keys, str):
        if keys == "all":
            return np.arange(n)
        if keys.startswith("every:"):
            try:
                k = int(keys.split(":", 1)[1])
            except ValueError:
                raise CamsmoothError(f"`keys` {keys!r}: expected every:K with an integer K") from None
            if k < 1:
                raise CamsmoothError(f"`keys` {keys!r}: K must be at least 1")
            idx = np.arange(0, n, k)
            return idx if idx[-1] == n - 1 else np.append(idx, n - 1)
        raise CamsmoothError(f"keys {keys!r}: expected 'all', 'every:K', 'auto' or indices")
    idx = np.unique(np.asarray(keys, dtype=np.int64))
    if len(idx) and (idx[0] < 0 or idx[-1] >= n):
        raise CamsmoothError(f"key indices must be in [0, {n - 1}]")
    return idx


def close_loop(traj: Trajectory) -> Trajectory:
    """Append the first pose after the last one (one median step later) to close a loop."""
    step = float(np.median(np.diff(traj.times)))
    return Trajectory(
        np.append(traj.times, traj.times[-1] + step),
        np.vstack([traj.quaternions, traj.quaternions[:1]]),
        np.vstack([traj.positions, traj.positions[:1]]),
        cameras=None if traj.cameras is None else traj.cameras + traj.cameras[:1],
        metadata=traj.metadata,
    )


def fit(
    traj: Trajectory,
    *,
    keys: str | ArrayLike = "all",
    end: EndCondition = "natural",
    position: PositionTangents | None = None,
    smooth: float | str | None = None,
    camera: Camera | None = None,
    curve: Curve = "bezier",
    gaps: GapMode = "split",
    **smooth_options: Any,
) -> PosePath:
    """Fit a smooth :class:`PosePath` to ``traj``.

    Without ``smooth`` the path interpolates the keys (Shoemake's spherical Bezier for
    orientations, C1 Hermite cubics for positions, both time-aware). ``keys`` picks the keys
    (``"all"``, ``"every:K"``, indices). ``end``: ``natural``, ``clamped`` (at rest at both
    ends) or ``closed`` (a loop; the first pose is appended one median step after the last
    when the input does not already end where it starts). ``position``: ``bessel``,
    ``pchip`` or ``spline`` tangents (see :mod:`camsmooth.curves.hermite`); by default
    ``bessel`` with the ``bezier`` curve, ``spline`` with ``c2``.

    ``curve``: ``bezier`` (Shoemake's, C1: the angular acceleration jumps at the keys) or
    ``c2`` (continuous angular acceleration, with C2 spline positions; see
    :mod:`camsmooth.curves.c2`).

    ``gaps``: at a step longer than :data:`~camsmooth.curves.gaps.GAP_FACTOR` median steps,
    ``split`` (default) crosses on the shortest arc between the gap's ends, monotonically,
    without swinging past either end (:mod:`camsmooth.curves.gaps`); ``bridge`` keeps one C1
    curve across.

    With ``smooth`` (a level >= 0 or ``"auto"``) the path approximates noisy poses instead
    (see :mod:`camsmooth.fitting.smoothing`); ``smooth_options`` go there.

    Parameters
    ----------
    traj : Trajectory
        The poses (world_from_cam, quaternions ``(w, x, y, z)``, metres) at strictly
        increasing times (seconds), at least 2.
    keys : str or array_like of int, default "all"
        ``"all"``, ``"every:K"``, key indices into ``traj``, or ``"auto"`` (keyframes chosen
        by the smoothing; needs ``smooth``).
    end : {"natural", "clamped", "closed"}, default "natural"
        The end conditions, as above.
    position : {"bessel", "pchip", "spline"}, optional
        The position tangents; ``None``: ``bessel`` for ``bezier``, ``spline`` for ``c2``.
    smooth : float or "auto", optional
        ``None`` interpolates; a smoothing level (seconds, >= 0) or ``"auto"`` approximates.
    camera : Camera, optional
        The intrinsics the path's samples carry; default ``traj.camera``.
    curve : {"bezier", "c2"}, default "bezier"
        The orientation curve, as above.
    gaps : {"split", "bridge"}, default "split"
        How the path crosses a gap in time, as above.
    **smooth_options
        Options of the smoothing (:func:`camsmooth.fitting.smoothing.smooth_fit`); only
        with ``smooth``.

    Returns
    -------
    PosePath
        The path, answering on ``traj``'s own clock (its times and ``time_origin``);
        ``path.report`` is a :class:`~camsmooth.fitting.reports.FitReport`.

    Raises
    ------
    CamsmoothError
        An unknown ``end``, ``curve``, ``position`` or ``gaps``; fewer than 2 poses or keys;
        ``keys`` out of range; ``smooth_options`` or ``keys="auto"`` without ``smooth``.

    Examples
    --------
    Five poses turning steadily about z (0.2 rad/s) while moving along x (1 m/s):

    >>> import numpy as np
    >>> import camsmooth
    >>> t = np.arange(5) * 0.5
    >>> half = 0.1 * t  # half the rotation angle
    >>> q = np.stack([np.cos(half), 0 * t, 0 * t, np.sin(half)], axis=1)
    >>> p = np.stack([t, 0 * t, 0 * t + 1.5], axis=1)
    >>> path = camsmooth.fit(camsmooth.Trajectory(t, q, p))
    >>> path
    PosePath(curve='bezier', end='natural', positions='bessel', 5 keys, t=[0, 2] s)

    The interpolating path keeps a steady turn and a straight line between the keys: at
    0.75 s the camera has turned 0.15 rad and moved 0.75 m.

    >>> bool(np.allclose(path.orientation(0.75), [np.cos(0.075), 0, 0, np.sin(0.075)]))
    True
    >>> [round(float(v), 6) for v in path.position(0.75)[0]]
    [0.75, 0.0, 1.5]

    Smoothing a noisy orbit (1 cm of position noise per axis) comes closer to the truth
    than the noisy poses themselves:

    >>> from camsmooth.synth import make_scene
    >>> from camsmooth.synth.noise import NoiseModel, apply_noise
    >>> truth = make_scene("orbit", duration=2.0, n_points=10).trajectory
    >>> noisy = apply_noise(truth, NoiseModel(position_m=0.01), seed=0).trajectory
    >>> smoothed = camsmooth.fit(noisy, smooth="auto")
    >>> def mean_error(positions):
    ...     return np.linalg.norm(positions - truth.positions, axis=1).mean()
    >>> bool(mean_error(smoothed.position(truth.times)) < 0.5 * mean_error(noisy.positions))
    True

    A user mistake is one line:

    >>> camsmooth.fit(camsmooth.Trajectory(t, q, p), end="loop")
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: unknown end condition 'loop'; choose one of natural, clamped, closed
    """
    if gaps not in GAP_MODES:
        raise CamsmoothError(f"unknown gap mode {gaps!r}; choose one of {', '.join(GAP_MODES)}")
    if end not in END_CONDITIONS:
        raise CamsmoothError(f"unknown end condition {end!r}; choose one of {', '.join(END_CONDITIONS)}")
    if curve not in CURVES:
        raise CamsmoothError(f"unknown curve {curve!r}; choose one of {', '.join(CURVES)}")
    position = DEFAULT_TANGENTS[curve] if position is None else position
    if position not in TANGENTS:
        raise CamsmoothError(
            f"unknown position tangents {position!r}; choose one of {', '.join(TANGENTS)}"
        )
    if len(traj) < 2:
        raise CamsmoothError(f"a path needs at least 2 poses, got {len(traj)}")
    check_fittable(traj.times)  # before any curve squares a step of 1e-300 s or a span of 1e300
    camera = camera if camera is not None else traj.camera
    # The curves run on local times that start near zero (Unix seconds would quantise every
    # table node to 0.24 us); the path maps its trajectory's clock onto them.
    offset = clock_offset(traj.times)
    local = traj.replace(times=traj.times - offset) if offset else traj
    if smooth is None:
        return _interpolate(local, keys, end, position, curve, camera, gaps, smooth_options,
                            time_origin=traj.time_origin, offset=offset)
    from camsmooth.fitting.smoothing import smooth_fit

    path = smooth_fit(local, level=smooth, keys=keys, end=end, position=position, camera=camera,
                      curve=curve, gaps=gaps, **smooth_options)
    return path.with_clock(traj.time_origin, offset)  # the smoothed curves, on the trajectory's clock


def clock_offset(times: np.ndarray) -> float:
    """The first time, when subtracting it and adding it back is exact for every time (all
    within a factor of two of it, Sterbenz's lemma) and it is large enough to matter; else 0."""
    if len(times) == 0:
        return 0.0
    t0, t1 = float(times[0]), float(times[-1])
    span = t1 - t0
    if t0 > 0 and t1 <= 2 * t0 and t0 > span:
        return t0
    if t1 < 0 and t0 >= 2 * t1 and -t1 > span:
        return t0
    return 0.0


def _interpolate(traj: Trajectory, keys: str | ArrayLike, end: EndCondition, position: PositionTangents,
                 curve: Curve, camera: Camera | None, gaps: GapMode, smooth_options: dict[str, Any], *,
                 time_origin: TimeOrigin, offset: float) -> PosePath:
    """The interpolating path through the keys of ``traj`` (on local times), answering on the
    trajectory clock given by ``time_origin`` and ``offset``."""
    if smooth_options:
        raise CamsmoothError(f"options {sorted(smooth_options)} only apply with smooth=...")
    if isinstance(keys, str) and keys == "auto":
        raise CamsmoothError("keys='auto' needs smoothing (smooth=LEVEL or 'auto')")
    idx = select_keys(traj, keys)
    if len(idx) < 2:
        raise CamsmoothError(f"a path needs at least 2 keys, got {len(idx)}")
    k = traj.select(idx)
    closed_loop = False
    if end == "closed":
        if not _is_closed(k):  # two keys too: the appended pose makes the loop, and is reported
            k = close_loop(k)
            closed_loop = True
        if len(k) < 3:
            raise CamsmoothError("a closed path needs at least 2 distinct poses")
    breaks = gap_segments(k.times) if gaps == "split" and end != "closed" else None
    orientation = orientation_curve(k.times, k.quaternions, end, curve, breaks)
    pos = HermiteCurve(k.times, k.positions, end, position, breaks=breaks)
    _warn_close_keys(k.times, orientation.keys, k.positions)
    lifted = orientation.lift_report
    if lifted is None:  # only curves on torch tensors lack one
        lifted = lift(k.quaternions, k.times)[1]
    report = FitReport(lift=lifted, input_poses=len(traj), keys=len(idx), closed_loop=closed_loop)
    return PosePath(orientation, pos, camera, report, time_origin=time_origin, clock_offset=offset)


def _is_closed(k: Trajectory) -> bool:
    from camsmooth.geometry.quaternion import angle

    scale = max(1.0, float(np.abs(k.positions).max()))
    return bool(
        float(angle(k.quaternions[0], k.quaternions[-1])) <= 1e-6
        and np.abs(k.positions[0] - k.positions[-1]).max() <= 1e-9 * scale
    )


CLOSE_KEYS = 0.05  # a key step this much shorter than the typical one is "close"
FAST_STEP = 5.0  # ... and a problem when the motion over it is this much faster than typical


def _warn_close_keys(t: np.ndarray, q: np.ndarray, p: np.ndarray) -> None:
    """Warn when two keys sit much closer in time than the others yet apart in pose: an
    interpolating curve must then turn fast between them, and its tangents (which see that
    fast step) make it swing around the neighbouring keys."""
    import warnings

    from camsmooth.geometry.quaternion import angle

    h = np.diff(t)
    if len(h) < 2:
        return
    typical = float(np.median(h))
    rate = angle(q[1:], q[:-1]) / h
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / h
    close = (h < CLOSE_KEYS * typical) & ((rate > FAST_STEP * max(float(np.median(rate)), 1e-12))
                                          | (speed > FAST_STEP * max(float(np.median(speed)), 1e-12)))
    if close.any():
        i = int(np.argmax(close))
        more = f" ({int(close.sum())} such pairs)" if close.sum() > 1 else ""
        warnings.warn(
            f"keys {i} and {i + 1} (t = {t[i]:.6g} and {t[i + 1]:.6g} s) are {h[i]:.3g} s apart where keys "
            f"are usually {typical:.3g} s apart, yet {np.degrees(angle(q[i], q[i + 1])):.3g} deg and "
            f"{float(np.linalg.norm(p[i + 1] - p[i])):.3g} m apart: the curve must swing between them"
            f"{more}; drop one of them, or smooth (smooth='auto')",
            stacklevel=3,
        )
