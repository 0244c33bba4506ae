"""The torch backend: the same curves and the same smoothing fit on torch tensors.

Why this is not a second copy of the math: the quaternion algebra
(:mod:`camsmooth.geometry.quaternion`), the spherical Bezier construction and evaluation
(:mod:`camsmooth.curves.sbezier`) and the Hermite positions (:mod:`camsmooth.curves.hermite`) are written
against the array API, so here they run unchanged on tensors: on CPU or GPU, in float64,
and differentiable by autograd. What this module adds is the torch side of the smoothing
fit's linear algebra: the banded normal equations of :mod:`camsmooth.fitting.smoothing` become a
dense (or sparse-times-dense) system solved with ``torch.linalg``, inside the same
Gauss-Newton iteration, so gradients flow from the fitted path back to the observations.
Conversions to rotation matrices use kornia's (wxyz, like camsmooth).

Needs the ``torch`` extra (``pip install torch==2.13.0`` first on CPU-only machines).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from camsmooth.curves.c2 import controls_from_tangents, solve_tangents
from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.kinds import DEFAULT_TANGENTS, curve_name, orientation_curve
from camsmooth.curves.path import PosePath
from camsmooth.curves.sbezier import SphericalBezier
from camsmooth.errors import CamsmoothError
from camsmooth.fitting.smoothing import Smoother, gauss_newton_rotations, level_to_lambda, make_knots
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import lift
from camsmooth.lazy import optional_import
from camsmooth.trajectory import Trajectory
from camsmooth.vocabulary import SmoothEnd


def require_torch() -> Any:
    """Import torch (and kornia), or explain which extra to install."""
    torch = optional_import("torch", "the torch backend")
    optional_import("kornia", "the torch backend")
    return torch


class TorchPosePath:
    """A pose path whose keys are tensors: evaluation is differentiable and runs on ``device``.

    ``knots (K,)`` seconds, ``quaternions (K, 4)`` wxyz world_from_cam, ``positions (K, 3)``.
    ``curve``: ``bezier`` (Shoemake's) or ``c2`` (:mod:`camsmooth.curves.c2`, with spline
    positions). For ``c2`` the tangents that make the curve C2 are solved in NumPy and held
    as constants: values are the NumPy path's, and gradients flow through the keys with the
    tangents fixed (a first-order approximation of the exact derivative of the C2 solve).
    """

    def __init__(self, knots: Any, quaternions: Any, positions: Any, end: SmoothEnd = "natural",
                 curve: str = "bezier") -> None:
        self.orientation_curve = SphericalBezier(knots, quaternions, end)
        if curve == "c2":
            oc = self.orientation_curve
            tangents, _ = solve_tangents(oc.times.detach().cpu().numpy(), oc.keys.detach().cpu().numpy(), end)
            torch = require_torch()
            oc.a, oc.b = controls_from_tangents(
                oc.times, oc.keys, torch.as_tensor(tangents, dtype=oc.keys.dtype, device=oc.keys.device))
        elif curve != "bezier":
            raise CamsmoothError(f"unknown curve {curve!r}; choose bezier or c2")
        self.position_curve = HermiteCurve(knots, positions, end, DEFAULT_TANGENTS[curve])
        self.end = end
        self.curve = curve

    @classmethod
    def from_path(cls, path: PosePath, device: str = "cpu", requires_grad: bool = False) -> TorchPosePath:
        torch = require_torch()

        def tensor(a: np.ndarray) -> Any:
            return torch.tensor(
                np.asarray(a), dtype=torch.float64, device=device, requires_grad=requires_grad
            )

        return cls(
            torch.tensor(path.knots, dtype=torch.float64, device=device),
            tensor(path.orientation_curve.keys),
            tensor(path.position_curve.keys),
            path.orientation_curve.end,
            curve_name(path.orientation_curve),
        )

    @property
    def knots(self) -> Any:
        return self.orientation_curve.times

    def orientation(self, t: Any, clamp: bool = False) -> Any:
        return self.orientation_curve.evaluate(self._times(t), clamp)

    def position(self, t: Any, clamp: bool = False) -> Any:
        return self.position_curve.evaluate(self._times(t), clamp)

    def matrices(self, t: Any, clamp: bool = False) -> Any:
        """world_from_cam ``(M, 4, 4)`` via kornia's quaternion-to-matrix (wxyz)."""
        torch = require_torch()
        from kornia.geometry.conversions import quaternion_to_rotation_matrix

        q = self.orientation(t, clamp)
        out = torch.zeros(q.shape[0], 4, 4, dtype=q.dtype, device=q.device)
        out[:, :3, :3] = quaternion_to_rotation_matrix(q)
        out[:, :3, 3] = self.position(t, clamp)
        out[:, 3, 3] = 1.0
        return out

    def to_path(self) -> PosePath:
        """Back to a NumPy :class:`PosePath` (detached)."""
        k = self.knots.detach().cpu().numpy()
        q = self.orientation_curve.keys.detach().cpu().numpy()
        p = self.position_curve.keys.detach().cpu().numpy()
        return PosePath(orientation_curve(k, q, self.end, self.curve),
                        HermiteCurve(k, p, self.end, DEFAULT_TANGENTS[self.curve]))

    def _times(self, t: Any) -> Any:
        torch = require_torch()
        return torch.as_tensor(t, dtype=self.knots.dtype, device=self.knots.device).reshape(-1)


class TorchSystem:
    """The smoothing fit's normal equations as torch tensors (same B, same penalty)."""

    def __init__(self, smoother: Smoother, device: str) -> None:
        torch = require_torch()
        sys_ = smoother.system
        n, k = len(smoother.t), sys_.n
        rows = np.repeat(np.arange(n), sys_.basis.cols.shape[1])
        B = torch.zeros(n, k, dtype=torch.float64, device=device)
        B.index_put_(
            (
                torch.as_tensor(rows, device=device),
                torch.as_tensor(sys_.basis.cols.reshape(-1), device=device),
            ),
            torch.as_tensor(sys_.basis.vals.reshape(-1), device=device),
            accumulate=True,
        )
        self.B = B
        if k > sys_.order:
            m = len(sys_.dcols)
            D = torch.zeros(m, k, dtype=torch.float64, device=device)
            D.index_put_(
                (
                    torch.as_tensor(np.repeat(np.arange(m), sys_.order + 1), device=device),
                    torch.as_tensor(sys_.dcols.reshape(-1), device=device),
                ),
                torch.as_tensor(sys_.dcoef.reshape(-1), device=device),
                accumulate=True,
            )
            self.D = D
            self.h = torch.as_tensor(sys_.dweight, device=device)
        else:
            self.D = None

    def penalty(self) -> Any:
        return self.D.T @ (self.h[:, None] * self.D)

    def data_matrix(self, w: Any) -> Any:
        """``B^T W B`` (dense ``(K, K)``); ``w``: per-sample weights."""
        return self.B.T @ (w[:, None] * self.B)

    def solve(self, w: Any, y: Any, lam: float, g: Any | None = None) -> Any:
        """Keys of ``(B^T W B + lam P) x = B^T W y - lam D^T H g``."""
        return self.solve_with(self.data_matrix(w), w, y, lam, g)

    def solve_with(self, data: Any, w: Any, y: Any, lam: float, g: Any | None = None) -> Any:
        """:meth:`solve` with ``B^T W B`` given (``data``, for the same ``w``)."""
        torch = require_torch()
        A = data
        rhs = self.B.T @ (w[:, None] * y)
        if self.D is not None:
            A = A + lam * self.penalty()
            if g is not None:
                rhs = rhs - lam * (self.D.T @ (self.h[:, None] * g))
        ridge = 1e-12 * torch.diagonal(A).max()
        A = A + ridge * torch.eye(A.shape[0], dtype=A.dtype, device=A.device)
        return torch.linalg.solve(A, rhs)


class TorchTangentSolver:
    """:class:`camsmooth.fitting.smoothing.TangentSolver` on a :class:`TorchSystem`: curves
    are :class:`SphericalBezier` on tensors, steps dense solves, so the loop of
    :func:`camsmooth.fitting.smoothing.gauss_newton_rotations` stays differentiable.
    ``times (N,)`` s and ``observations (N, 4)`` wxyz, tensors; ``knots (K,)`` s, NumPy."""

    def __init__(self, system: TorchSystem, knots: np.ndarray, order: int, times: Any, observations: Any,
                 end: SmoothEnd) -> None:
        torch = require_torch()
        self.system = system
        self.knots = knots
        self.order = order
        self._kt = torch.as_tensor(knots, dtype=torch.float64, device=times.device)
        self._t = times
        self._y = observations
        self._end = end
        self._w: Any = None
        self._data: Any = None

    def curve(self, keys: Any) -> SphericalBezier:
        return SphericalBezier(self._kt, keys, self._end)

    def residuals(self, curve: SphericalBezier) -> tuple[Any, Any]:
        torch = require_torch()
        r = curve.evaluate(self._t, clamp=True)
        d = qt.multiply(qt.conjugate(r), self._y)
        d = torch.where(d[:, :1] < 0, -d, d)
        return 2.0 * qt.log(d), r

    def set_weights(self, w: Any) -> None:
        self._w = w
        self._data = self.system.data_matrix(w)

    def solve(self, e: Any, g: Any | None, lam: float) -> Any:
        return self.system.solve_with(self._data, self._w, e, lam, g)


def fit_torch(
    traj: Trajectory,
    level: float,
    *,
    weights: np.ndarray | None = None,
    device: str = "cpu",
    knot_step: int = 2,
    end: SmoothEnd = "natural",
    iterations: int = 12,
    observations: tuple[Any, Any] | None = None,
) -> TorchPosePath:
    """The smoothing fit of :func:`camsmooth.fitting.smoothing.smooth_fit` at a given ``level`` (s), in torch.

    Same knots, basis, penalty and Gauss-Newton steps as the NumPy fit, with fixed
    per-frame ``weights`` (default: all 1; pass the NumPy fit's to reproduce it exactly).
    ``observations``: optional tensors ``(quaternions (N, 4), positions (N, 3))`` to fit
    instead of the trajectory's, for example with ``requires_grad=True``: the fitted keys
    are then differentiable functions of them.
    """
    torch = require_torch()
    q_np, _ = lift(traj.quaternions)
    knots = make_knots(traj.times, knot_step)
    sm = Smoother(traj.times, q_np, traj.positions, knots, end)
    ts = TorchSystem(sm, device)
    lam = level_to_lambda(level, sm.rate, sm.order)
    t = torch.tensor(np.array(traj.times), dtype=torch.float64, device=device)
    kt = torch.as_tensor(knots, dtype=torch.float64, device=device)
    if observations is None:
        yq = torch.as_tensor(q_np, device=device)
        yp = torch.tensor(np.array(traj.positions), device=device)
    else:
        yq, yp = observations
        yq = yq * torch.where(
            (yq * torch.as_tensor(q_np, device=device)).sum(-1, keepdim=True) < 0, -1.0, 1.0
        )
    w = (
        torch.ones(len(t), dtype=torch.float64, device=device)
        if weights is None
        else torch.as_tensor(weights, device=device)
    )

    # Positions: one linear solve.
    keys_p = ts.solve(w, yp, lam)
    # Orientations: the NumPy fit's Gauss-Newton loop, on tensors, from the same start.
    keys_q = torch.as_tensor(sm.initial_keys(qt.normalize(q_np)), device=device)
    solver = TorchTangentSolver(ts, knots, sm.order, t, yq, end)
    gn = gauss_newton_rotations(solver, keys_q, w, lam, iterations=iterations, tol_rad=1e-12)
    return TorchPosePath(kt, gn.curve.keys, keys_p, end)


__all__ = ["TorchPosePath", "fit_torch", "require_torch"]
