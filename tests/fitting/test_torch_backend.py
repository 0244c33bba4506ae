"""The torch backend equals the NumPy one on the same problem, and is differentiable."""

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="torch not installed (extra 'torch'; make test installs it)")
pytest.importorskip("kornia", reason="kornia not installed (extra 'torch')")

import camsmooth as cs  # noqa: E402
from camsmooth.fitting.smoothing import Smoother, make_knots  # noqa: E402
from camsmooth.fitting.torch_backend import TorchPosePath, fit_torch  # noqa: E402
from camsmooth.geometry import quaternion as qt  # noqa: E402
from camsmooth.geometry import rotations as rt  # noqa: E402
from camsmooth.geometry.lift import lift  # noqa: E402


def noisy(n=120, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 30.0
    rv = np.c_[0.3 * np.sin(t), 0.2 * np.cos(0.7 * t), 0.8 * t] + rng.normal(scale=0.015, size=(n, 3))
    p = np.c_[np.sin(t), np.cos(t), 0.1 * t] + rng.normal(scale=0.01, size=(n, 3))
    return cs.Trajectory(t, rt.quat_from_rotvec(rv), p)


def test_path_evaluation_matches_numpy_and_kornia_matrices():
    traj = noisy()
    path = cs.fit(traj.select(slice(0, None, 6)), end="clamped")
    tp = TorchPosePath.from_path(path)
    t = np.linspace(path.t_start, path.t_end, 333)
    np.testing.assert_allclose(tp.orientation(t).numpy(), path.orientation(t), atol=1e-12)
    np.testing.assert_allclose(tp.position(t).numpy(), path.position(t), atol=1e-12)
    m = tp.matrices(t).numpy()
    np.testing.assert_allclose(m[:, :3, :3], rt.matrix_from_quat(path.orientation(t)), atol=1e-12)


def test_fit_equals_the_numpy_fit_on_the_same_problem():
    traj = noisy()
    level = 0.4
    w = np.random.default_rng(1).uniform(0.5, 1.0, len(traj))
    q, _ = lift(traj.quaternions)
    knots = make_knots(traj.times, 2)
    sm = Smoother(traj.times, q, traj.positions, knots, "natural")
    rot = sm.fit_rotations(level, sm.initial_keys(q), w, iterations=20, robust=False, tol_rad=1e-13)
    pos = sm.fit_positions(level, w, robust=False)
    tp = fit_torch(traj, level, weights=w, iterations=20)
    assert float(qt.angle(tp.orientation_curve.keys.numpy(), rot.keys).max()) < 1e-6
    np.testing.assert_allclose(tp.position_curve.keys.numpy(), pos.keys, atol=1e-6)


def test_fit_is_differentiable_in_the_observations():
    traj = noisy(60)
    yq = torch.tensor(lift(traj.quaternions)[0], requires_grad=True)
    yp = torch.tensor(traj.positions, requires_grad=True)
    tp = fit_torch(traj, 0.3, observations=(yq, yp), iterations=4)
    t = torch.linspace(float(traj.times[0]), float(traj.times[-1]), 50, dtype=torch.float64)
    loss = tp.position(t).sum() + tp.orientation(t)[:, 1].sum()
    loss.backward()
    assert torch.isfinite(yq.grad).all() and torch.isfinite(yp.grad).all()
    assert float(yp.grad.abs().sum()) > 0 and float(yq.grad.abs().sum()) > 0
    # Positions are linear in the data: the gradient is the column sums of the smoother matrix,
    # so nudging one observation moves the loss by exactly grad * nudge.
    i, eps = 17, 1e-3
    yp2 = yp.detach().clone()
    yp2[i, 0] += eps
    tp2 = fit_torch(traj, 0.3, observations=(yq.detach(), yp2), iterations=4)
    change = float((tp2.position(t).sum() - tp.position(t).sum()).detach())
    assert change == pytest.approx(float(yp.grad[i, 0]) * eps, rel=1e-6)
