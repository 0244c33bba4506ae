"""The C2 orientation curve: continuity of the angular acceleration at the keys (measured with
the exact jets, not the closed form the solver uses), interpolation, invariance, the great-arc
case, agreement with scipy's RotationSpline on one axis, and the rest of the library on it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, RotationSpline
from strategies import key_sequences

import camsmooth
from camsmooth.curves import jets
from camsmooth.curves.c2 import C2SphericalBezier, end_second_derivatives, inverse_right_jacobian
from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.sbezier import SphericalBezier, de_casteljau_jet
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.rotations import matrix_from_quat, quat_from_xyzw, xyzw_from_quat
from camsmooth.trajectory import Trajectory


def _body_acceleration(curve: SphericalBezier, seg: np.ndarray, u: float) -> np.ndarray:
    """Exact body angular acceleration (rad/s^2) of segment ``seg`` at ``u`` (0 or 1), from the
    Taylor jets of De Casteljau's construction: ``alpha_b = 2 Im(q* q'')``."""
    seg = np.asarray(seg)
    jet = de_casteljau_jet(curve.keys[seg], curve.a[seg], curve.b[seg], curve.keys[seg + 1],
                           np.full(len(seg), u), 2)
    h = np.diff(curve.times)[seg][:, None]
    return 4.0 * qt.multiply(qt.conjugate(jet[0]), jet[2])[:, 1:] / h**2


def _jumps(curve: SphericalBezier) -> tuple[np.ndarray, float]:
    """The jump of the exact angular acceleration at every interior key, and its scale."""
    n = len(curve)
    right = _body_acceleration(curve, np.arange(1, n - 1), 0.0)
    left = _body_acceleration(curve, np.arange(0, n - 2), 1.0)
    scale = max(float(np.abs(right).max()), float(np.abs(left).max()), 1e-300)
    return np.linalg.norm(right - left, axis=1), scale


def _uneven(times: np.ndarray, seed: int, low: float = 0.3) -> np.ndarray:
    """Key times with steps from ``low`` to 1.5 s (seconds)."""
    rng = np.random.default_rng(seed)
    return np.concatenate([[0.0], np.cumsum(rng.uniform(low, 1.5, len(times) - 1))])


# -- the closed form of the end second derivative, against the jets ----------------------


@settings(max_examples=40, deadline=None)
@given(key_sequences(min_keys=3, max_keys=7, max_step_deg=150.0), st.integers(0, 2**31 - 1))
def test_end_second_derivative_closed_form_equals_the_jets(seq, seed):
    times, q = seq
    curve = SphericalBezier(_uneven(times, seed), q)
    w_start, w_end = end_second_derivatives(curve.keys, curve.a, curve.b, np.diff(curve.times))
    seg = np.arange(len(curve) - 1)
    start = _body_acceleration(curve, seg, 0.0)
    end = _body_acceleration(curve, seg, 1.0)
    scale = max(float(np.abs(start).max()), 1.0)
    assert np.abs(2.0 * w_start - start).max() <= 1e-10 * scale
    assert np.abs(2.0 * w_end - end).max() <= 1e-10 * scale


def test_inverse_right_jacobian_inverts_the_exponential_to_first_order():
    rng = np.random.default_rng(3)
    for size in (1e-6, 0.05, 0.099, 0.101, 0.7, 1.4):  # both sides of the series' threshold
        x = rng.normal(size=3)
        x *= size / np.linalg.norm(x)
        y = rng.normal(size=3)
        e = 1e-6
        ahead, behind = (qt.log(qt.multiply(qt.exp(x), qt.exp(s * e * y))) for s in (1.0, -1.0))
        numeric = ahead - behind
        np.testing.assert_allclose(inverse_right_jacobian(x, y), numeric / (2 * e), atol=1e-8)


# -- C2, interpolation, invariance ---------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(key_sequences(min_keys=3, max_keys=9, max_step_deg=60.0), st.integers(0, 2**31 - 1),
       st.sampled_from(["natural", "clamped"]))
def test_angular_acceleration_is_continuous_at_every_key_for_uneven_times(seq, seed, end):
    times, q = seq
    t = _uneven(times, seed)
    curve = C2SphericalBezier(t, q, end)
    if len(curve) > 2:
        jump, scale = _jumps(curve)
        assert jump.max() <= 1e-9 * scale
    # it interpolates
    assert qt.angle(curve.evaluate(t), q).max() < 1e-12
    n = len(curve)
    if end == "natural":  # zero angular acceleration at both ends
        ends = np.concatenate([_body_acceleration(curve, np.array([0]), 0.0),
                               _body_acceleration(curve, np.array([n - 2]), 1.0)])
        assert np.abs(ends).max() <= 1e-9 * max(_jumps(curve)[1] if n > 2 else 1.0, 1.0)
    else:  # at rest at both ends
        w = curve.angular_velocity(t[[0, -1]])
        assert np.abs(w).max() < 1e-12


def test_the_shoemake_curve_is_not_c2_on_the_same_keys():
    """The check above can fail: on the same keys the default curve's acceleration jumps."""
    rng = np.random.default_rng(5)
    q = qt.normalize(np.cumsum(rng.normal(size=(8, 4)) * 0.3, axis=0) + [4, 0, 0, 0])
    t = _uneven(np.arange(8.0), 1)
    jump, scale = _jumps(SphericalBezier(t, q))
    assert jump.max() > 1e-2 * scale
    jump, scale = _jumps(C2SphericalBezier(t, q))
    assert jump.max() < 1e-11 * scale


def test_closed_curve_is_c2_across_the_join():
    angles = np.linspace(0, 2 * np.pi, 9)
    axis = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    q = qt.exp(0.5 * angles[:, None] * axis)
    q = qt.multiply(q, qt.exp(0.2 * np.c_[np.sin(3 * angles), np.cos(2 * angles), 0 * angles]))
    q[-1] = q[0]
    t = _uneven(angles, 9)
    curve = C2SphericalBezier(t, q, "closed")
    jump, scale = _jumps(curve)
    assert jump.max() <= 1e-9 * scale
    last = np.array([len(t) - 2])
    join = _body_acceleration(curve, np.array([0]), 0.0) - _body_acceleration(curve, last, 1.0)
    assert np.abs(join).max() <= 1e-9 * scale
    w = curve.angular_velocity(t[[0, -1]])
    np.testing.assert_allclose(w[0], w[1], atol=1e-10 * np.abs(w).max())


@settings(max_examples=25, deadline=None)
@given(key_sequences(min_keys=3, max_keys=7, max_step_deg=60.0), st.integers(0, 2**31 - 1))
def test_invariant_under_world_and_camera_rotations(seq, seed):
    times, q = seq
    t = _uneven(times, seed)
    rng = np.random.default_rng(seed)
    g, c = qt.normalize(rng.normal(size=(2, 4)))
    at = np.linspace(t[0], t[-1], 37)
    base = C2SphericalBezier(t, q).evaluate(at)
    world = C2SphericalBezier(t, qt.multiply(g, q)).evaluate(at)
    camera = C2SphericalBezier(t, qt.multiply(q, c)).evaluate(at)
    assert qt.angle(world, qt.multiply(g, base)).max() < 1e-10
    assert qt.angle(camera, qt.multiply(base, c)).max() < 1e-10


def test_keys_on_one_great_arc_at_constant_speed_give_the_arc():
    """Uneven times, angles proportional to them: the arc at constant speed, zero acceleration,
    the same curve as Shoemake's."""
    rng = np.random.default_rng(2)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 1.0, 7))])
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    rate = 0.9  # rad/s
    base = qt.normalize(rng.normal(size=4))
    q = qt.multiply(base, qt.exp(0.5 * rate * t[:, None] * axis))
    curve = C2SphericalBezier(t, q)
    at = np.linspace(0, t[-1], 101)
    truth = qt.multiply(base, qt.exp(0.5 * rate * at[:, None] * axis))
    assert qt.angle(curve.evaluate(at), truth).max() < 1e-12
    np.testing.assert_allclose(curve.angular_acceleration(at), 0.0, atol=1e-11)
    assert qt.angle(curve.evaluate(at), SphericalBezier(t, q).evaluate(at)).max() < 1e-12


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_agrees_with_scipy_rotation_spline_for_keys_on_one_axis(seed):
    """About one fixed axis both curves are cubic splines of the angle in time: ours the
    natural one, scipy's with its end rates held at the first and last chords' rates. The
    end conditions' influence decays by 2 - sqrt(3) per key, so away from the ends of a
    long sequence the two must agree to rounding."""
    rng = np.random.default_rng(seed)
    n = 41
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 1.5, n - 1))])
    angle = np.cumsum(rng.uniform(-0.6, 0.6, n))
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    q = qt.exp(0.5 * angle[:, None] * axis)
    at = np.linspace(0, t[-1], 2000)
    ours = C2SphericalBezier(t, q).evaluate(at)
    theirs = quat_from_xyzw(RotationSpline(t, Rotation.from_quat(xyzw_from_quat(q)))(at).as_quat())
    middle = (at > t[12]) & (at < t[-13])
    # scipy stops its own iteration at a relative change of RotationSpline.TOL (1e-9) in the rates
    assert qt.angle(ours[middle], theirs[middle]).max() < 20 * RotationSpline.TOL
    assert qt.angle(ours, theirs).max() > 1e-6  # ... and the ends do differ: the test can fail
    # the whole of ours is the natural cubic spline of the angle
    spline = CubicSpline(t, angle, bc_type="natural")(at)
    assert qt.angle(ours, qt.exp(0.5 * spline[:, None] * axis)).max() < 1e-10


def test_keys_that_cannot_be_joined_c2_give_one_clear_error():
    """A 86 deg turn in 0.1 s between slow seconds-long steps: no C2 curve near Shoemake's."""
    q = np.array([[-0.60903234, 0.00502228, 0.65930517, -0.44087535],
                  [0.35518252, -0.29457935, -0.8240599, 0.32862389],
                  [0.50533341, -0.09815651, -0.83201995, 0.20675166],
                  [0.60981447, -0.10298622, -0.78578665, -0.00771326],
                  [0.77726393, -0.00339847, -0.62841835, 0.03065299],
                  [-0.77476375, -0.57484046, 0.21775692, 0.147924],
                  [-0.75797263, -0.44012972, 0.4034454, 0.26266923]])
    t = np.array([0.0, 1.41280958, 1.66038331, 2.14531461, 3.65278863, 3.75774726, 5.74565194])
    with pytest.raises(camsmooth.CamsmoothError, match=r"no solution near key \d .*default curve"):
        C2SphericalBezier(t, q)


def test_large_turns_between_keys_still_converge():
    rng = np.random.default_rng(4)
    q = [qt.normalize(rng.normal(size=4))]
    for _ in range(30):
        axis = rng.normal(size=3)
        q.append(qt.multiply(q[-1], qt.exp(np.radians(60) * axis / np.linalg.norm(axis))))  # 120 deg
    t = _uneven(np.arange(31.0), 4, low=0.7)
    curve = C2SphericalBezier(t, np.array(q))
    jump, scale = _jumps(curve)
    assert jump.max() <= 1e-9 * scale


# -- positions --------------------------------------------------------------------------


@pytest.mark.parametrize("end", ["natural", "clamped", "closed"])
def test_spline_positions_are_c2_in_seconds(end):
    rng = np.random.default_rng(7)
    t = _uneven(np.arange(9.0), 3)
    p = rng.normal(size=(9, 3))
    if end == "closed":
        p[-1] = p[0]
    curve = HermiteCurve(t, p, end, "spline")
    # the acceleration at the end of each segment (u = 1), from its monomial coefficients
    second = np.array([0.0, 0.0, 2.0, 6.0])
    acc = [second @ curve.coefficients[i - 1] / np.diff(t)[i - 1] ** 2 for i in range(1, 9)]
    after = curve.acceleration(t[1:-1])
    np.testing.assert_allclose(np.array(acc[:-1]), after, atol=1e-10 * np.abs(after).max())
    np.testing.assert_allclose(curve.evaluate(t), p, atol=1e-12)
    if end == "natural":
        np.testing.assert_allclose(curve.acceleration(t[[0, -1]]), 0.0, atol=1e-10)
    if end == "clamped":
        np.testing.assert_allclose(curve.velocity(t[[0, -1]]), 0.0, atol=1e-12)


# -- the rest of the library on it -------------------------------------------------------


def _real_motion(n: int = 60, origin: float = 0.0) -> Trajectory:
    """A car-like drive: straight, a 35 deg/s turn, a stop, on uneven stamps."""
    rng = np.random.default_rng(11)
    # stamps on a 2^-20 s grid: exact after adding 1.3e9 s (whose ulp is 2^-22 s)
    t = np.round(np.cumsum(rng.uniform(0.08, 0.12, n)) * 2**20) / 2**20
    yaw_rate = np.where((t > 1.5) & (t < 3.5), np.radians(35.0), 0.0)
    yaw = np.cumsum(yaw_rate * np.gradient(t))
    speed = np.where(t > 5.0, 0.0, 8.0)
    heading = np.c_[np.cos(yaw), np.sin(yaw), 0 * yaw]
    pos = np.cumsum(heading * (speed * np.gradient(t))[:, None], axis=0)
    q = qt.exp(0.5 * np.c_[0 * yaw, 0 * yaw, yaw])
    return Trajectory(t + origin, q, pos)


def test_fit_with_the_c2_curve_is_c2_and_unchanged_by_unix_or_nanosecond_clocks():
    traj = _real_motion()
    path = camsmooth.fit(traj, curve="c2")
    assert isinstance(path.orientation_curve, C2SphericalBezier)
    assert path.position_curve.kind == "spline"
    jump, scale = _jumps(path.orientation_curve)
    assert jump.max() <= 1e-9 * scale
    at = np.round(np.linspace(traj.times[0], traj.times[-1], 333) * 2**20) / 2**20  # exact at 1.3e9 too
    ref = path.sample(at, exact=True)
    unix = camsmooth.fit(_real_motion(origin=1.3e9), curve="c2").sample(at + 1.3e9, exact=True)
    assert qt.angle(unix.quaternions, ref.quaternions).max() < 1e-9
    np.testing.assert_allclose(unix.positions, ref.positions, atol=1e-7)
    ns = traj.replace(times=traj.times * 1e9)
    nano = camsmooth.fit(ns, curve="c2").sample(at * 1e9, exact=True)
    assert qt.angle(nano.quaternions, ref.quaternions).max() < 1e-9


@pytest.mark.filterwarnings("ignore:the rotation residuals look like motion")
def test_fast_sampler_constant_speed_and_keyframes_work_on_the_c2_path():
    traj = _real_motion()
    path = camsmooth.fit(traj, curve="c2")
    at = np.linspace(path.t_start, path.t_end, 5000)
    fast = path.sample(at)
    exact = path.sample(at, exact=True)
    assert qt.angle(fast.quaternions, exact.quaternions).max() < 1e-9
    # exact jets: the world angular acceleration is continuous through the keys
    k = path.orientation_curve.times[5:50]
    before = path.orientation_curve.angular_acceleration(k - 1e-7)
    after = path.orientation_curve.angular_acceleration(k + 1e-7)
    assert np.abs(before - after).max() < 1e-4 * max(np.abs(after).max(), 1.0)
    even = path.sample(n=400, constant_speed="both")
    assert len(even) == 400
    reduced = camsmooth.fit(traj, curve="c2", smooth=0.05, keys="auto", tolerance=(0.5, 0.05))
    assert isinstance(reduced.orientation_curve, C2SphericalBezier)
    assert reduced.position_curve.kind == "spline"


@pytest.mark.filterwarnings("ignore:the rotation residuals look like motion",
                            "ignore:smoothing adds rotation jerk")
def test_smoothing_with_the_c2_curve_gives_a_c2_path_near_the_c1_one():
    traj = _real_motion(200)
    rng = np.random.default_rng(1)
    noisy = traj.replace(positions=traj.positions + rng.normal(scale=0.02, size=traj.positions.shape))
    c1 = camsmooth.fit(noisy, smooth=0.2)
    c2 = camsmooth.fit(noisy, smooth=0.2, curve="c2")
    assert isinstance(c2.orientation_curve, C2SphericalBezier)
    assert c2.position_curve.kind == "spline"
    jump, scale = _jumps(c2.orientation_curve)
    assert jump.max() <= 1e-9 * scale
    # as close to the truth as the C1 fit, at the input frames
    a, b = c1.sample(traj.times, exact=True), c2.sample(traj.times, exact=True)
    rot = [np.degrees(qt.angle(x.quaternions, traj.quaternions)) for x in (a, b)]
    pos = [np.linalg.norm(x.positions - traj.positions, axis=1) for x in (a, b)]
    # (the C2 curve rings more where the true angular velocity steps, at the turn's start)
    assert rot[0].max() < 0.05 and rot[1].max() < 0.1
    assert np.sqrt(np.mean(pos[1] ** 2)) <= 1.1 * np.sqrt(np.mean(pos[0] ** 2))


def test_world_acceleration_matches_the_body_one_rotated():
    """The public angular_acceleration (world frame) is R times the body one the tests use."""
    rng = np.random.default_rng(8)
    q = qt.normalize(np.cumsum(rng.normal(size=(6, 4)) * 0.3, axis=0) + [3, 0, 0, 0])
    curve = C2SphericalBezier(_uneven(np.arange(6.0), 2), q)
    t = curve.times[1:-1]
    world = curve.angular_acceleration(t)
    body = _body_acceleration(curve, np.arange(1, 5), 0.0)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", matrix_from_quat(curve.keys[1:-1]), body), world,
                               atol=1e-10 * np.abs(world).max())
    assert jets is not None


def test_torch_backend_evaluates_the_c2_path_as_numpy_does():
    torch = pytest.importorskip("torch")
    pytest.importorskip("kornia")
    from camsmooth.fitting.torch_backend import TorchPosePath

    path = camsmooth.fit(_real_motion(40), curve="c2")  # before the stop: slerp's gradient at rest is NaN
    tp = TorchPosePath.from_path(path, requires_grad=True)
    at = np.linspace(path.t_start, path.t_end, 300) - path.clock_offset
    q = tp.orientation(torch.as_tensor(at))
    p = tp.position(torch.as_tensor(at))
    exact = path.sample(at + path.clock_offset, exact=True)
    assert qt.angle(q.detach().numpy(), exact.quaternions).max() < 1e-12
    np.testing.assert_allclose(p.detach().numpy(), exact.positions, atol=1e-10)
    keys_q = torch.tensor(path.orientation_curve.keys, requires_grad=True)
    keys_p = torch.tensor(path.position_curve.keys, requires_grad=True)
    leaf = TorchPosePath(torch.as_tensor(path.orientation_curve.times), keys_q, keys_p, "natural", "c2")
    (leaf.orientation(torch.as_tensor(at))[:, 1].sum() + leaf.position(torch.as_tensor(at)).sum()).backward()
    assert torch.isfinite(keys_q.grad).all() and keys_q.grad.abs().sum() > 0  # differentiable
    assert torch.isfinite(keys_p.grad).all() and keys_p.grad.abs().sum() > 0
    back = tp.to_path()
    assert isinstance(back.orientation_curve, C2SphericalBezier)
    assert qt.angle(back.sample(at, exact=True).quaternions, exact.quaternions).max() < 1e-12


@pytest.mark.parametrize("closed", [False, True])
def test_the_block_tridiagonal_solve_is_the_dense_one(closed):
    """The C2 Jacobian's storage and solve (banded LU open, natural-order sparse LU closed)
    against numpy's dense solve of the same blocks, corners included when closed."""
    from camsmooth.curves.c2 import BlockTridiagonal

    rng = np.random.default_rng(7)
    m = 9
    dense = np.zeros((3 * m, 3 * m))
    jac = BlockTridiagonal(m, closed)
    for offset in (-1, 0, 1):
        i = np.arange(m)
        j = (i + offset) % m if closed else i + offset
        ok = (j >= 0) & (j < m)
        blocks = rng.normal(size=(int(ok.sum()), 3, 3)) + (6 * np.eye(3) if offset == 0 else 0)
        jac.add(i[ok], j[ok], blocks)
        for b, (r, c) in zip(blocks, zip(i[ok], j[ok])):
            dense[3 * r:3 * r + 3, 3 * c:3 * c + 3] += b
    rhs = rng.normal(size=3 * m)
    np.testing.assert_allclose(jac.factor()(rhs), np.linalg.solve(dense, rhs), rtol=1e-12, atol=1e-12)
