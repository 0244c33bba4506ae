"""Hypothesis strategies shared by the tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


@st.composite
def unit_quaternions(draw: st.DrawFn, n: int | None = None) -> np.ndarray:
    """Unit quaternions ``(n, 4)``, well away from zero norm before normalising."""
    count = n if n is not None else draw(st.integers(1, 8))
    q = draw(arrays(np.float64, (count, 4), elements=finite))
    norms = np.linalg.norm(q, axis=1)
    q = np.where(norms[:, None] < 1e-3, np.array([1.0, 0.0, 0.0, 0.0]), q)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@st.composite
def key_sequences(
    draw: st.DrawFn, min_keys: int = 3, max_keys: int = 8, even: bool = False, max_step_deg: float = 120.0
):
    """``(times, quaternions)``: a random walk of rotations with steps below ``max_step_deg``."""
    n = draw(st.integers(min_keys, max_keys))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    ang = np.radians(rng.uniform(1.0, max_step_deg, n))
    steps = np.c_[np.cos(ang / 2), np.sin(ang / 2)[:, None] * axes]
    from camsmooth.geometry import quaternion as qt

    q = [qt.normalize(rng.normal(size=4))]
    for s in steps[1:]:
        q.append(qt.multiply(q[-1], s))
    q = np.array(q) * rng.choice([-1.0, 1.0], size=(n, 1))  # scramble signs
    if even:
        times = np.arange(n, dtype=np.float64) * draw(st.sampled_from([0.5, 1.0, 1 / 30]))
    else:
        times = np.cumsum(rng.uniform(0.2, 3.0, n))
    return times, q


def random_walk(n: int = 200, seed: int = 0, flip: bool = True):
    """A :class:`~camsmooth.Trajectory` of ``n`` keys, 10 per second: orientations a random walk
    of 5-40 degree steps (every other key sign-flipped when ``flip``, for the lift to undo),
    positions a Gaussian random walk of unit steps. The benchmarks' keys as well."""
    import camsmooth as cs
    from camsmooth.geometry import quaternion as qt
    from camsmooth.geometry import rotations as rt

    rng = np.random.default_rng(seed)
    steps = np.radians(rng.uniform(5, 40, n - 1))
    axes = rng.normal(size=(n - 1, 3))
    q = [qt.IDENTITY]
    for s, a in zip(steps, axes, strict=True):
        q.append(qt.multiply(q[-1], rt.quat_from_axis_angle(a, s)))
    q = np.array(q)
    if flip:
        q[::2] *= -1
    return cs.Trajectory(np.arange(n) / 10.0, q, np.cumsum(rng.normal(size=(n, 3)), axis=0))


def car_drive(times: np.ndarray, seed: int, noise_deg: float = 0.0, noise_m: float = 0.0):
    """``(quaternions, positions)`` of a forward camera on a car: straights at up to 12 m/s,
    turns of up to 35 deg/s, and full stops, as a real drive has them (not a smooth orbit).

    Yaw rate and speed are piecewise constant over 1.5-4 s stretches, blended over 0.3 s;
    the camera (x right, y down, z forward) looks along the direction of travel, with a
    little pitch from the suspension. Optional white noise in degrees and metres per axis.
    """
    from camsmooth.geometry import quaternion as qt
    from camsmooth.synth.body import camera_from_body_euler

    rng = np.random.default_rng(seed)
    t = np.asarray(times, dtype=np.float64) - float(times[0])
    edges = np.cumsum(rng.uniform(1.5, 4.0, 64))
    kind = rng.choice(3, size=65, p=[0.45, 0.4, 0.15])  # straight, turn, stop
    yaw_rate = np.where(kind == 1, np.radians(rng.uniform(15, 35, 65)) * rng.choice([-1, 1], 65), 0.0)
    speed = np.where(kind == 2, 0.0, rng.uniform(3.0, 12.0, 65))
    # blend the steps over 0.3 s so the car itself is smooth (C1), as real vehicles are
    fine = np.arange(0.0, t[-1] + 0.01, 0.01)
    k = np.searchsorted(edges, fine)
    w = np.ones(31) / 31
    wr = np.convolve(np.pad(yaw_rate[k], 15, mode="edge"), w, "valid")
    sp = np.convolve(np.pad(speed[k], 15, mode="edge"), w, "valid")
    yaw = np.concatenate([[0.0], np.cumsum(0.5 * (wr[1:] + wr[:-1]) * 0.01)])
    vx, vy = sp * np.cos(yaw), sp * np.sin(yaw)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (vx[1:] + vx[:-1]) * 0.01)])
    y = np.concatenate([[0.0], np.cumsum(0.5 * (vy[1:] + vy[:-1]) * 0.01)])
    yaw_t, x_t, y_t = (np.interp(t, fine, a) for a in (yaw, x, y))
    pitch = np.radians(0.5) * np.sin(2 * np.pi * 0.7 * t)
    q = camera_from_body_euler(yaw_t, pitch, np.zeros_like(t))
    p = np.c_[x_t, y_t, np.full_like(t, 1.4)]
    if noise_deg > 0:
        q = qt.multiply(q, qt.exp(0.5 * np.radians(noise_deg) * rng.normal(size=(len(t), 3))))
    if noise_m > 0:
        p = p + noise_m * rng.normal(size=p.shape)
    return q, p


def slam_errors(times: np.ndarray, q: np.ndarray, p: np.ndarray, seed: int, rot_deg: float = 0.1,
                pos_m: float = 0.005, drift_deg_s: float = 0.05, drift_m_s: float = 0.01, jumps: int = 2):
    """``(quaternions, positions)`` as a SLAM estimate has them: small white noise, a slow
    random-walk drift (degrees and metres per sqrt(second)), and a few relocalisation jumps
    of 0.5-2 deg and 5-20 cm that persist."""
    from camsmooth.geometry import quaternion as qt

    rng = np.random.default_rng(seed)
    n = len(times)
    root_dt = np.sqrt(float(np.median(np.diff(times))))
    dr = np.cumsum(rng.normal(size=(n, 3)), 0) * np.radians(drift_deg_s) * root_dt
    dp = np.cumsum(rng.normal(size=(n, 3)), 0) * drift_m_s * root_dt
    dr -= dr[0]
    dp -= dp[0]
    for j in rng.choice(np.arange(n // 5, n - 5), jumps, replace=False):
        dr[j:] += np.radians(rng.uniform(0.5, 2.0)) * rng.normal(size=3) / np.sqrt(3)
        dp[j:] += rng.uniform(0.05, 0.2) * rng.normal(size=3) / np.sqrt(3)
    noise = np.radians(rot_deg) * rng.normal(size=(n, 3))
    qe = qt.multiply(qt.exp(0.5 * dr), qt.multiply(q, qt.exp(0.5 * noise)))
    return qe, p + dp + pos_m * rng.normal(size=(n, 3))


def sparse_vehicle(seed: int = 0, n: int = 60, step_s: float = 1.4):
    """A vehicle track sampled every ``step_s`` s: straights (yaw change within +-2 deg) and
    turns of 15-60 deg between samples, 3-12 m/s, camera 1.4 m up; exact (no noise), so a
    smoother has nothing to remove and every move is harm. A :class:`~camsmooth.Trajectory`."""
    import camsmooth as cs
    from camsmooth import synth

    rng = np.random.default_rng(seed)
    turn = rng.random(n - 1) < 0.4
    dyaw = np.where(turn, rng.uniform(15.0, 60.0, n - 1) * rng.choice([-1.0, 1.0], n - 1),
                    rng.uniform(-2.0, 2.0, n - 1))
    yaw = np.radians(np.concatenate([[0.0], np.cumsum(dyaw)]))
    speed = rng.uniform(3.0, 12.0, n - 1)
    # the chord of a constant-curvature arc points along the mean heading
    mid = 0.5 * (yaw[1:] + yaw[:-1])
    steps = (speed * step_s)[:, None] * np.c_[np.cos(mid), np.sin(mid)]
    xy = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
    t = np.arange(n) * step_s
    q = synth.camera_from_body_euler(yaw, np.radians(0.5) * rng.normal(size=n), np.zeros(n))
    return cs.Trajectory(t, q, np.c_[xy, np.full(n, 1.4)])
