"""Smoothness of a motion: angular and linear velocity, acceleration and jerk.

Of sampled poses by divided differences in time (:func:`motion_profile`): angular velocity
(world frame) from consecutive relative rotations, then acceleration and jerk; the same for
positions. For a fitted path, :func:`path_smoothness` uses its analytic derivatives.

Radians, metres and seconds in the arrays; the reports (dicts) state their units in every key:
degrees, metres, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.evaluation.errors import rotation_angle
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.trajectory import Trajectory

__all__ = ["MotionProfile", "motion_profile", "smoothness", "path_smoothness", "matched_smoothness"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class MotionProfile:
    """Divided-difference derivatives of sampled poses (radians, metres, seconds).

    Angular velocity (world frame) and velocity sit at the midpoints ``t_mid`` of consecutive
    samples; accelerations at the interior samples ``t_acc``; jerks at ``t_jerk``.
    """

    t_mid: Array
    angular_velocity: Array
    velocity: Array
    t_acc: Array
    angular_acceleration: Array
    acceleration: Array
    t_jerk: Array
    angular_jerk: Array
    jerk: Array
    step_angle: Array

    @property
    def angular_speed(self) -> Array:
        return np.linalg.norm(self.angular_velocity, axis=1)

    @property
    def speed(self) -> Array:
        return np.linalg.norm(self.velocity, axis=1)


def motion_profile(times: ArrayLike, quaternions: ArrayLike, positions: ArrayLike) -> MotionProfile:
    """Angular and linear velocity, acceleration and jerk of samples by divided differences.

    ``omega_k = rotvec(q_{k+1} q_k^-1) / (t_{k+1} - t_k)`` (the world-frame rotation of the
    step, shortest way, so quaternion sign flips do not count as motion); each next
    derivative divides the difference of the previous one by the distance between the times
    it sits at. Needs at least 4 samples for jerk (fewer give empty arrays).
    """
    t = np.asarray(times, float)
    q = np.asarray(quaternions, float)
    p = np.asarray(positions, float)
    dt = np.diff(t)
    step = rt.rotvec_from_quat(qt.multiply(q[1:], qt.conjugate(q[:-1])))
    w = step / dt[:, None]
    v = np.diff(p, axis=0) / dt[:, None]
    tm = 0.5 * (t[1:] + t[:-1])
    dtm = np.diff(tm)[:, None]
    a_w, a = np.diff(w, axis=0) / dtm, np.diff(v, axis=0) / dtm
    ta = t[1:-1]
    dta = np.diff(ta)[:, None]
    j_w, j = np.diff(a_w, axis=0) / dta, np.diff(a, axis=0) / dta
    tj = 0.5 * (ta[1:] + ta[:-1])
    return MotionProfile(tm, w, v, ta, a_w, a, tj, j_w, j, np.linalg.norm(step, axis=1))


def _rms(a: Array) -> float:
    return float(np.sqrt(np.mean(np.sum(a * a, axis=-1)))) if len(a) else float("nan")


def _peak(a: Array) -> float:
    return float(np.max(np.linalg.norm(a, axis=-1))) if len(a) else float("nan")


def _smooth_dict(w: Array, a_w: Array, j_w: Array, v: Array, a: Array, j: Array,
                 path_deg: float, n: int) -> dict[str, float | int]:
    deg = np.degrees
    return {
        "samples": n,
        "angular_speed_rms_deg_s": deg(_rms(w)),
        "angular_speed_peak_deg_s": deg(_peak(w)),
        "angular_acceleration_rms_deg_s2": deg(_rms(a_w)),
        "angular_jerk_rms_deg_s3": deg(_rms(j_w)),
        "speed_rms_m_s": _rms(v),
        "speed_peak_m_s": _peak(v),
        "acceleration_rms_m_s2": _rms(a),
        "jerk_rms_m_s3": _rms(j),
        "rotation_path_length_deg": float(path_deg),
    }


def _profile_dict(m: MotionProfile, n: int) -> dict[str, float | int]:
    """The report of divided-difference derivatives of ``n`` samples."""
    return _smooth_dict(m.angular_velocity, m.angular_acceleration, m.angular_jerk, m.velocity,
                        m.acceleration, m.jerk, float(np.degrees(m.step_angle.sum())), n)


def smoothness(traj: Trajectory) -> dict[str, float | int]:
    """Smoothness of sampled poses (see :func:`motion_profile`), as a report in degrees,
    metres and seconds: RMS angular speed, acceleration and jerk, peak angular speed, RMS
    speed, acceleration and jerk of positions, and the path length in SO(3) (sum of the
    step angles)."""
    if len(traj) < 4:
        raise CamsmoothError(f"smoothness needs at least 4 poses, got {len(traj)}")
    return _profile_dict(motion_profile(traj.times, traj.quaternions, traj.positions), len(traj))


def path_smoothness(path: Any, *, samples: int = 2001) -> dict[str, float | int]:
    """:func:`smoothness` of a fitted path from its analytic derivatives on ``samples``
    evenly spaced times over ``[t_start, t_end]`` (a :class:`camsmooth.PosePath`)."""
    t = np.linspace(path.t_start, path.t_end, samples)
    q = path.orientation(t)
    step = rotation_angle(q[1:], q[:-1])
    return _smooth_dict(path.angular_velocity(t), path.angular_acceleration(t),
                        path.angular_jerk(t), path.velocity(t), path.acceleration(t),
                        path.jerk(t), float(np.degrees(step.sum())), samples)


def matched_smoothness(times: Array, quaternions: Array, positions: Array) -> dict[str, float | int]:
    """:func:`smoothness` of matched poses, where a time may repeat (nearest association pairs
    a reference pose with more than one estimate pose, and a repeated stamp counts twice): the
    first pose at each time is used. ``{}`` (nothing to report) when fewer than 4 times remain."""
    if np.all(np.diff(times) >= 0):  # sorted (as matched poses are): the first of each run, in one pass
        first = np.flatnonzero(np.diff(times, prepend=-np.inf) > 0)
        t = times[first]
    else:
        t, first = np.unique(times, return_index=True)
    if len(t) < 4:
        return {}
    return _profile_dict(motion_profile(t, quaternions[first], positions[first]), len(t))
