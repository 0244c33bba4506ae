"""The smoothing fit's linear-time machinery against straightforward dense computations.

The fit assembles its banded normal equations through a scatter pattern found once, predicts
held-out rows only, and evaluates its curves block by block at precomputed segments. Each of
these is checked here against the obvious dense construction (an explicit ``B`` and ``D``,
``np.linalg.solve``) or against :class:`SphericalBezier` itself, on small problems.
"""

import warnings

import numpy as np
import pytest

import camsmooth as cs
from camsmooth.curves import sbezier
from camsmooth.curves.sbezier import SphericalBezier
from camsmooth.fitting import smoothing
from camsmooth.fitting.smoothing import (
    BandScatter,
    FrameCurve,
    PenalisedSystem,
    Smoother,
    difference_operator,
    hermite_basis,
    key_roughness,
    level_to_lambda,
    make_knots,
    robust_sigma,
    tukey_weights,
)
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.geometry.lift import lift

TOL = 1e-12


def dense(cols, vals, n):
    """The explicit matrix of a banded operator given by ``cols``/``vals`` rows."""
    m = np.zeros((len(cols), n))
    for j in range(cols.shape[1]):
        np.add.at(m, (np.arange(len(cols)), cols[:, j]), vals[:, j])
    return m


def accumulate_by_offset(ab, cols, vals, w):
    """The assembly the fit used before its scatter was precomputed: per column pair and per
    offset, select the rows and ``bincount`` them into the band."""
    u = ab.shape[0] - 1
    for a in range(cols.shape[1]):
        for b in range(a, cols.shape[1]):
            lo, hi = np.minimum(cols[:, a], cols[:, b]), np.maximum(cols[:, a], cols[:, b])
            off = hi - lo
            contrib = w * vals[:, a] * vals[:, b]
            if a != b:
                contrib = np.where(off == 0, 2.0 * contrib, contrib)
            for o in np.unique(off):
                sel = off == o
                ab[u - o] += np.bincount(hi[sel], weights=contrib[sel], minlength=ab.shape[1])


def banded(a, u=3):
    """Upper banded storage of a symmetric matrix (scipy's ``solveh_banded`` layout)."""
    n = len(a)
    ab = np.zeros((u + 1, n))
    for o in range(u + 1):
        ab[u - o, o:] = np.diagonal(a, o)
    return ab


def problem(n=90, seed=0, span=4.0):
    """Uneven sample times (some outside the knots, so the basis clips columns at both ends),
    noisy rotations about a smooth motion, weights with zeros."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(-0.1, span + 0.1, n))
    knots = np.linspace(0.0, span, 13)
    rv = np.c_[0.4 * np.sin(t), 0.2 * np.cos(1.3 * t), 0.5 * t] + rng.normal(scale=0.02, size=(n, 3))
    q = rt.quat_from_rotvec(rv)
    w = rng.uniform(0.2, 1.0, n)
    w[rng.choice(n, 8, replace=False)] = 0.0
    return t, knots, q, w, rng


def explicit(knots, t, end, order=3):
    basis = hermite_basis(knots, t, end)
    dcols, dcoef, h = difference_operator(knots, order)
    return basis, dense(basis.cols, basis.vals, len(knots)), dense(dcols, dcoef, len(knots)), h


@pytest.mark.parametrize("end", ["natural", "clamped"])
def test_band_scatter_equals_the_dense_normal_matrix(end):
    t, knots, _, w, _ = problem()
    basis, B, _, _ = explicit(knots, t, end)
    assert (basis.cols[:, 0] == basis.cols[:, 1]).any()  # clipped duplicate columns are covered
    got = BandScatter(basis.cols, len(knots)).assemble(np.ascontiguousarray(basis.vals.T), w)
    np.testing.assert_allclose(got, banded(B.T @ (w[:, None] * B)), rtol=0, atol=TOL)
    # and it sums in the order of the assembly by offset: the same bits
    ref = np.zeros((4, len(knots)))
    accumulate_by_offset(ref, basis.cols, basis.vals, w)
    np.testing.assert_array_equal(got, ref)


def test_band_scatter_counts_coinciding_columns_twice():
    """Rows whose columns coincide (clipped at the ends) put both cross products on the
    diagonal; the Hermite basis gives such columns zero values, so check it on its own."""
    rng = np.random.default_rng(4)
    n, k = 200, 30
    cols = np.clip(rng.integers(-2, k, n)[:, None] + np.sort(rng.integers(0, 4, (n, 4)), axis=1), 0, k - 1)
    assert (np.diff(cols, axis=1) == 0).any()
    vals = rng.normal(size=(n, 4))
    w = rng.uniform(0.0, 1.0, n)
    B = dense(cols, vals, k)
    got = BandScatter(cols, k).assemble(np.ascontiguousarray(vals.T), w)
    np.testing.assert_allclose(got, banded(B.T @ (w[:, None] * B)), rtol=0, atol=TOL)
    ref = np.zeros((4, k))
    accumulate_by_offset(ref, cols, vals, w)
    np.testing.assert_array_equal(got, ref)


def test_penalised_system_equals_the_dense_normal_equations():
    t, knots, _, w, rng = problem()
    basis, B, D, h = explicit(knots, t, "natural")
    system = PenalisedSystem(basis, knots, 3)
    y = rng.normal(size=(len(t), 3))
    g = rng.normal(size=(len(D), 3))
    f = rng.uniform(0.1, 1.0, len(D))
    np.testing.assert_allclose(system.data_matrix(w), banded(B.T @ (w[:, None] * B)), rtol=0, atol=TOL)
    np.testing.assert_allclose(system.rhs(w, y), B.T @ (w[:, None] * y), rtol=0, atol=TOL)
    np.testing.assert_allclose(system.penalty, banded(D.T @ (h[:, None] * D)), rtol=1e-13, atol=TOL)
    np.testing.assert_allclose(system.penalty_rhs(g), D.T @ (h[:, None] * g), rtol=1e-13, atol=TOL)
    system.set_row_weights(f)  # a level varying along the path
    np.testing.assert_allclose(system.penalty, banded(D.T @ ((h * f)[:, None] * D)), rtol=1e-13, atol=TOL)
    np.testing.assert_allclose(system.penalty_rhs(g), D.T @ ((h * f)[:, None] * g), rtol=1e-13, atol=TOL)
    system.set_row_weights(None)
    np.testing.assert_allclose(system.penalty, banded(D.T @ (h[:, None] * D)), rtol=1e-13, atol=TOL)
    x = rng.normal(size=(len(knots), 3))
    rows = np.flatnonzero(w > 0.5)
    np.testing.assert_allclose(system.predict(x), B @ x, rtol=0, atol=TOL)
    np.testing.assert_allclose(system.predict(x, system.rows(rows)), B[rows] @ x, rtol=0, atol=TOL)


def dense_solve(B, D, h, w, y, lam, g=None):
    """The penalised least-squares solution from the dense normal equations, with the
    banded solve's ridge (1e-12 of the largest diagonal entry)."""
    a = B.T @ (w[:, None] * B) + lam * D.T @ (h[:, None] * D)
    a += 1e-12 * np.diagonal(a).max() * np.eye(len(a))
    rhs = B.T @ (w[:, None] * y) - (0.0 if g is None else lam * D.T @ (h[:, None] * g))
    return np.linalg.solve(a, rhs)


def residuals(keys, knots, end, t, y):
    """``2 log(R(t)^-1 y)`` through :class:`SphericalBezier`, written out."""
    r = SphericalBezier(knots, keys, end).evaluate(t, clamp=True)
    d = qt.multiply(qt.conjugate(r), y)
    return 2.0 * qt.log(np.where(d[:, :1] < 0, -d, d))


@pytest.mark.parametrize("robust", [False, True])
def test_gauss_newton_equals_a_dense_reference(robust):
    t, knots, q, w, _ = problem(n=120, seed=3)
    q, _ = lift(q)
    end, tau, steps = "natural", 0.4, 5
    _, B, D, h = explicit(knots, t, end)
    sm = Smoother(t, q, np.zeros((len(t), 3)), knots, end)
    keys0 = sm.initial_keys(q)
    lam = level_to_lambda(tau, (len(t) - 1) / (t[-1] - t[0]))
    keys, wr = keys0, w.copy()
    for it in range(steps):
        keys = SphericalBezier(knots, keys, end).keys
        e = residuals(keys, knots, end, t, q)
        delta = dense_solve(B, D, h, wr, e, lam, key_roughness(keys, knots, 3))
        keys = qt.multiply(keys, qt.exp(0.5 * delta))
        if robust and it >= 1:
            r = np.linalg.norm(residuals(keys, knots, end, t, q), axis=1)
            wr = tukey_weights(r, robust_sigma(r))
    want = SphericalBezier(knots, keys, end).keys
    got = sm.fit_rotations(tau, keys0, w, iterations=steps, robust=robust, tol_rad=0.0)
    assert float(qt.angle(got.keys, want).max()) < TOL
    np.testing.assert_allclose(got.weights, wr, rtol=0, atol=1e-9)
    # what the fit keeps for the checks after it is its curve at the samples, and only its:
    # an earlier fit, or other observations, get their own
    other = sm.fit_rotations(2.0, keys0, w, iterations=2, robust=False)
    for fit, y in ((got, q), (other, q), (got, q), (other, q[::-1].copy())):
        sm.q = y
        e, r = sm.rotation_frames(fit)
        want_r = SphericalBezier(knots, fit.keys, end).evaluate(t, clamp=True)
        np.testing.assert_allclose(r, want_r, atol=1e-15)
        np.testing.assert_allclose(e, residuals(fit.keys, knots, end, t, y), atol=1e-14)


def dense_cv(B, D, h, w, y, lam, g=None):
    errs = []
    for fold in range(smoothing.FOLDS):
        wf = w.copy()
        wf[fold :: smoothing.FOLDS] = 0.0
        held = (w > 0) & (wf == 0)
        r = B[held] @ dense_solve(B, D, h, wf, y, lam, g) - y[held]
        errs.append(w[held] * np.sum(r * r, axis=1))
    return np.concatenate(errs)


def test_cross_validation_equals_dense_held_out_fits():
    t, knots, q, w, rng = problem(n=150, seed=5)
    q, _ = lift(q)
    _, B, D, h = explicit(knots, t, "natural")
    p = np.c_[np.sin(t), np.cos(2 * t), t] + rng.normal(scale=0.01, size=(len(t), 3))
    sm = Smoother(t, q, p, knots, "natural")
    taus = np.array([0.2, 0.6, 1.5])
    rate = (len(t) - 1) / (t[-1] - t[0])
    got = sm.cv_positions(taus, w)
    for tau in taus:
        want = dense_cv(B, D, h, w, p, level_to_lambda(tau, rate))
        np.testing.assert_allclose(got[float(tau)], want, rtol=1e-10, atol=TOL)
    keys = sm.fit_rotations(0.5, sm.initial_keys(q), w, iterations=3, robust=False).keys
    got = sm.cv_rotations(taus, keys, w)
    e = residuals(keys, knots, "natural", t, q)
    g = key_roughness(SphericalBezier(knots, keys).keys, knots, 3)
    for tau in taus:
        want = dense_cv(B, D, h, w, e, level_to_lambda(tau, rate), g)
        np.testing.assert_allclose(got[float(tau)], want, rtol=1e-10, atol=TOL)


@pytest.mark.parametrize("end", ["natural", "clamped"])
def test_blocked_curves_equal_the_spherical_bezier(end, monkeypatch):
    rng = np.random.default_rng(8)
    knots = np.cumsum(rng.uniform(0.5, 1.5, 40))  # uneven key times
    keys = rt.quat_from_rotvec(np.cumsum(rng.normal(scale=0.3, size=(40, 3)), axis=0))
    keys[rng.random(40) < 0.3] *= -1  # unlifted signs
    t = np.sort(rng.uniform(knots[0] - 1.0, knots[-1] + 1.0, 500))  # clamped beyond the ends
    ref = SphericalBezier(knots, keys, end)
    monkeypatch.setattr(smoothing.rotations, "BLOCK", 7)
    monkeypatch.setattr(smoothing.banded, "BLOCK", 7)  # many blocks, and blocks of one key's worth
    on = FrameCurve(knots, t, end)
    c = on.curve(keys)
    np.testing.assert_array_equal(c.keys, ref.keys)
    np.testing.assert_allclose(c.a, ref.a, rtol=0, atol=1e-15)
    np.testing.assert_allclose(c.b, ref.b, rtol=0, atol=1e-15)
    np.testing.assert_allclose(on.evaluate(c), ref.evaluate(t, clamp=True), rtol=0, atol=1e-15)
    for block in (1, 2, 3, 38, 39, 40, 1000):
        a, b = sbezier.control_points_blocked(knots, ref.keys, end, block=block)
        np.testing.assert_allclose(a, ref.a, rtol=0, atol=1e-15)
        np.testing.assert_allclose(b, ref.b, rtol=0, atol=1e-15)


def noisy_flight(n=240, seed=2):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 30.0
    gt = rt.quat_from_rotvec(np.c_[0.2 * np.sin(0.7 * t), 0.1 * np.cos(0.4 * t), 0.6 * t])
    q = qt.multiply(gt, rt.quat_from_rotvec(rng.normal(scale=np.radians(1.0), size=(n, 3))))
    p = np.c_[3 * np.sin(0.3 * t), 2 * np.cos(0.2 * t), 0.1 * t] + rng.normal(scale=0.01, size=(n, 3))
    bad = rng.choice(n, n // 20, replace=False)
    q[bad] = qt.multiply(q[bad], rt.quat_from_rotvec(rng.normal(scale=0.6, size=(len(bad), 3))))
    p[bad] += 0.5
    return cs.Trajectory(t, q, p)


@pytest.mark.parametrize("level", [0.4, "auto"])
def test_fit_does_not_depend_on_the_block_size(level, monkeypatch):
    traj = noisy_flight()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        whole = cs.fit(traj, smooth=level)
        monkeypatch.setattr(smoothing.rotations, "BLOCK", 13)
        monkeypatch.setattr(smoothing.banded, "BLOCK", 13)
        blocked = cs.fit(traj, smooth=level)
    assert float(qt.angle(whole.orientation_curve.keys, blocked.orientation_curve.keys).max()) < TOL
    np.testing.assert_allclose(whole.position_curve.keys, blocked.position_curve.keys, rtol=0, atol=TOL)
    np.testing.assert_array_equal(whole.report.smoothing.rejected_frames,
                                  blocked.report.smoothing.rejected_frames)


def test_what_a_smoother_holds_is_linear_in_the_samples():
    """The fixed parts of the fit hold a few numbers per sample (the basis, each sample's
    segment), whatever the length: no dense matrices, no stored products, and the scatter
    pattern only lists the rows clipped at the ends."""
    per_pose = []
    for n in (2000, 8000):
        t = np.arange(n) / 30.0
        sm = Smoother(t, np.tile([1.0, 0, 0, 0], (n, 1)), np.zeros((n, 3)), make_knots(t, 2), "natural")
        s = sm.system
        scatter = sum(x.nbytes for p in s._data.pairs for x in p[2:])
        assert scatter < 2000  # the clipped rows at the two ends only
        held = [s._cols_t, s._vals_t, sm.frames.seg, sm.frames.u, s._dcols_t, s._dcoef_t]
        per_pose.append((sum(a.nbytes for a in held) + scatter) / n)
    assert per_pose[1] < 1.01 * per_pose[0] and per_pose[1] < 120
