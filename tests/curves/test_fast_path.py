"""The fast sampling path: trusted construction of sampled trajectories, chunked table
evaluation, the exact route for few samples per key, and batched table fitting."""

import math

import numpy as np
import pytest
from strategies import random_walk

import camsmooth as cs
from camsmooth.curves import polyfast
from camsmooth.curves.path import TABLE_SAMPLES_PER_SEGMENT
from camsmooth.curves.polyfast import PiecewisePolynomial, fit_pieces
from camsmooth.geometry import quaternion as qt

# -- independent references: textbook slerp De Casteljau and the Hermite basis ---------------


def slerp_ref(p, q, u):
    """Shoemake's slerp formula, one pair at a time, in plain floats."""
    d = min(1.0, float(np.dot(p, q)))
    th = math.acos(d)
    if th < 1e-12:
        return p
    return (math.sin((1 - u) * th) * p + math.sin(u * th) * q) / math.sin(th)


def reference_pose(path, t):
    """Orientation (De Casteljau with the slerp above) and position (cubic Hermite basis
    from the keys and tangents) at one local time ``t``, without camsmooth's evaluators."""
    oc, pc = path.orientation_curve, path.position_curve
    k = min(int(np.searchsorted(oc.times, t, side="right")) - 1, len(oc.times) - 2)
    h = oc.times[k + 1] - oc.times[k]
    u = (t - oc.times[k]) / h
    pts = [oc.keys[k], oc.a[k], oc.b[k], oc.keys[k + 1]]
    while len(pts) > 1:
        pts = [slerp_ref(pts[i], pts[i + 1], u) for i in range(len(pts) - 1)]
    h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
    h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
    p0, p1, m0, m1 = pc.keys[k], pc.keys[k + 1], pc.tangents[k], pc.tangents[k + 1]
    return pts[0], h00 * p0 + h10 * h * m0 + h01 * p1 + h11 * h * m1


# -- the public constructor still checks user data -----------------------------------------


def test_public_constructor_still_validates_and_normalises():
    t = np.array([0.0, 1.0, 2.0])
    q = np.array([[2.0, 0, 0, 0], [0, 0, 3.0, 0], [1.0, 1.0, 0, 0]])
    p = np.zeros((3, 3))
    traj = cs.Trajectory(t, q, p)
    np.testing.assert_allclose(np.linalg.norm(traj.quaternions, axis=1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(traj.quaternions[2], [2**-0.5, 2**-0.5, 0, 0], atol=1e-15)
    bad_q = q.copy()
    bad_q[1, 2] = np.nan
    with pytest.raises(cs.CamsmoothError, match="quaternions: NaN or infinite value at frame 1"):
        cs.Trajectory(t, bad_q, p)
    with pytest.raises(cs.CamsmoothError, match="times must increase strictly: frame 2"):
        cs.Trajectory([0.0, 1.0, 0.5], q, p)
    with pytest.raises(cs.CamsmoothError, match="times: NaN or infinite value at frame 0"):
        cs.Trajectory([np.inf, 1.0, 2.0], q, p)
    with pytest.raises(cs.CamsmoothError, match="zero quaternion at frame 0"):
        cs.Trajectory(t, np.r_[[[0.0, 0, 0, 0]], q[1:]], p)
    # the caller's arrays are copied, not frozen
    user_t = t.copy()
    cs.Trajectory(user_t, q, p)
    assert user_t.flags.writeable


def test_trusted_constructor_refuses_wrong_shapes():
    with pytest.raises(ValueError, match="contiguous float64"):
        cs.Trajectory._trusted(np.zeros(3), np.zeros((3, 4))[:, ::-1], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="contiguous float64"):
        cs.Trajectory._trusted(np.zeros(3), np.zeros((2, 4)), np.zeros((3, 3)))


# -- sample() builds its result without a second check or copy ---------------------------


@pytest.mark.parametrize("kwargs", [{"n": 20_000}, {"n": 30}, {"fps": 250.0}, {"n": 500, "exact": True}])
def test_sample_uses_the_trusted_constructor(monkeypatch, kwargs):
    path = cs.fit(random_walk(60))
    calls = []
    init = cs.Trajectory.__init__

    def counting_init(self, *args, **kw):
        calls.append(1)
        init(self, *args, **kw)

    monkeypatch.setattr(cs.Trajectory, "__init__", counting_init)
    out = path.sample(**kwargs)
    assert calls == []
    for a in (out.times, out.quaternions, out.positions):
        assert a.dtype == np.float64 and a.flags.c_contiguous and not a.flags.writeable
        assert a.base is None  # the arrays the sampler filled, not copies of views
    assert out.cameras is None and out.metadata["source"] == "camsmooth path"


def test_sample_still_checks_the_callers_times_and_leaves_them_alone():
    path = cs.fit(random_walk(60))
    user = np.linspace(path.t_start, path.t_end, 5000)
    out = path.sample(user)
    assert user.flags.writeable and not np.shares_memory(user, out.times)
    user[0] = -1.0
    assert out.times[0] == path.t_start
    with pytest.raises(cs.CamsmoothError, match="times must increase strictly"):
        path.sample(np.r_[path.t_start + 1.0, path.t_start + 0.5])
    with pytest.raises(cs.CamsmoothError, match="times: NaN or infinite value at frame 1"):
        path.sample(np.r_[path.t_start, np.nan, path.t_end])


@pytest.mark.parametrize("kwargs", [{"n": 200_001}, {"n": 40}, {"n": 3001, "duration": 4.0}])
def test_sample_equals_the_exact_curve_within_1e9_rad(kwargs):
    path = cs.fit(random_walk(60))
    out = path.sample(**kwargs)
    frac = np.linspace(0.0, 1.0, len(out))
    local = path.orientation_curve.t_start + frac * path.duration
    rng = np.random.default_rng(2)
    for i in np.r_[0, len(out) - 1, rng.choice(len(out), 40, replace=False)]:
        q_ref, p_ref = reference_pose(path, local[i])
        assert float(qt.angle(out.quaternions[i], q_ref)) < 1e-9
        np.testing.assert_allclose(out.positions[i], p_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(out.quaternions, axis=1), 1.0, rtol=0, atol=1e-14)


def test_few_samples_per_key_evaluate_exactly_and_build_no_table():
    path = cs.fit(random_walk(60))
    n = 10 * len(path.knots)
    few = path.sample(n=n)
    assert path._table is None
    np.testing.assert_array_equal(few.quaternions, path.sample(n=n, exact=True).quaternions)
    path.sample(n=TABLE_SAMPLES_PER_SEGMENT * len(path.knots))
    assert path._table is not None


def test_the_table_is_built_once_the_samples_asked_pay_for_it():
    """A one-shot sample below the threshold is exact (the blocked De Casteljau, the same
    values as the curve's own evaluate); repeated ones add up and then get the table."""
    path = cs.fit(random_walk(60))
    segments = len(path.knots) - 1
    half = path.sample(n=TABLE_SAMPLES_PER_SEGMENT * segments // 2)
    assert path._table is None
    local = half.times - path.clock_offset
    np.testing.assert_array_equal(half.quaternions, path.orientation_curve.evaluate(local, clamp=True))
    np.testing.assert_array_equal(half.positions, path.position_curve.evaluate(local, clamp=True))
    path.sample(n=TABLE_SAMPLES_PER_SEGMENT * segments // 2 + 10)
    assert path._table is not None
    assert path.with_report(None)._table is path._table  # a path on the same curves keeps it


# -- chunked evaluation ---------------------------------------------------------------------


def reference_table(table, t):
    """The table at times ``t`` (clamped), one sample at a time with numpy's polyval."""
    out = np.empty((len(t), table.components))
    for m, x in enumerate(np.clip(t, table.breaks[0], table.breaks[-1])):
        i = min(max(int(np.searchsorted(table.breaks, x, side="right")) - 1, 0), len(table) - 1)
        s = (x - table.mid[i]) * table.scale[i]
        out[m] = np.polynomial.polynomial.polyval(s, table.coefficients[i])
    q = out[:, table.normalize]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return out


@pytest.fixture(scope="module")
def table():
    return cs.fit(random_walk(60)).fast_table()


def test_chunked_equals_unchunked_for_sorted_unsorted_and_clamped_times(table):
    lo, hi = table.breaks[0], table.breaks[-1]
    rng = np.random.default_rng(5)
    sorted_t = np.linspace(lo, hi, 150_001)
    cases = {
        "sorted": sorted_t,
        "unsorted": rng.permutation(sorted_t),
        "clamped": np.sort(np.r_[rng.uniform(lo - 2.0, hi + 2.0, 60_000), [lo, hi]]),
        "repeated": np.repeat(sorted_t[::50], 7),
        "mixed": np.r_[sorted_t[:40_000], rng.uniform(lo, hi, 30_000), sorted_t[40_000:]],
    }
    for name, t in cases.items():
        whole = table(t, clamp=True, chunk=len(t))
        for chunk in (1000, 4099, polyfast.CHUNK):
            np.testing.assert_allclose(table(t, clamp=True, chunk=chunk), whole, rtol=0, atol=1e-12,
                                       err_msg=f"{name}, chunk {chunk}")
        pick = rng.choice(len(t), 300, replace=False)
        np.testing.assert_allclose(whole[pick], reference_table(table, t[pick]), rtol=0, atol=1e-12,
                                   err_msg=name)
    # clamped times hold the end values
    ends = table(np.array([lo - 5.0, lo, hi, hi + 5.0]), clamp=True)
    np.testing.assert_array_equal(ends[0], ends[1])
    np.testing.assert_array_equal(ends[2], ends[3])


def test_product_and_gather_kernels_agree(table, monkeypatch):
    t = np.linspace(table.breaks[0], table.breaks[-1], 100_000)
    monkeypatch.setattr(polyfast, "_MIN_RUN", 0)
    by_products = table(t)
    monkeypatch.setattr(polyfast, "_MIN_RUN", 10**9)
    by_gather = table(t)
    np.testing.assert_allclose(by_products, by_gather, rtol=0, atol=1e-12)


def test_evaluate_into_fills_split_outputs_and_checks_their_shapes(table):
    t = np.linspace(table.breaks[0], table.breaks[-1], 7777)
    q, p = np.empty((len(t), 4)), np.empty((len(t), 3))
    table.evaluate_into(t, q, p)
    np.testing.assert_array_equal(np.c_[q, p], table(t))
    raw = table.raw(t)
    np.testing.assert_array_equal(raw[:, 4:], p)
    assert np.abs(np.linalg.norm(raw[:, :4], axis=1) - 1.0).max() < 1e-8
    with pytest.raises(ValueError, match="do not hold"):
        table.evaluate_into(t, np.empty((len(t), 4)), np.empty((len(t), 2)))
    with pytest.raises(ValueError, match="do not hold"):
        table.evaluate_into(t, np.empty((len(t) - 1, 7)))
    assert table(np.zeros(0)).shape == (0, 7)


# -- batched fitting --------------------------------------------------------------------------


def test_fit_pieces_in_batches_gives_the_same_table(monkeypatch):
    path = cs.fit(random_walk(40))
    knots = np.asarray(path.orientation_curve.times)
    sizes = []

    def exact(t):
        sizes.append(len(t))
        return np.c_[path.orientation_curve.evaluate(t, True), path.position_curve.evaluate(t, True)]

    whole, worst = fit_pieces(knots, exact, normalize=slice(0, 4))
    monkeypatch.setattr(polyfast, "_FIT_BATCH", 7)
    monkeypatch.setattr(polyfast, "_FIT_BLOCK", 5)
    sizes.clear()
    batched, worst_b = fit_pieces(knots, exact, normalize=slice(0, 4))
    checks = 4 * (polyfast.DEFAULT_DEGREE + 1) + 2
    assert max(sizes) <= 7 * checks  # the exact curve never sees more than a batch
    np.testing.assert_array_equal(batched.breaks, whole.breaks)
    np.testing.assert_allclose(batched.coefficients, whole.coefficients, rtol=0, atol=1e-15)
    assert worst_b == pytest.approx(worst, rel=1e-12)
    assert isinstance(batched, PiecewisePolynomial) and batched.coefficients.shape == (len(batched), 8, 7)
