"""The shortest-path flip disambiguation: exact (brute force), and far fewer flips than the
per-frame choice on small, distant tags (a smaller version of benchmarks/bench_flips.py)."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from camsmooth.apriltag.ambiguity import _triple, choose_path, choose_per_frame, rotation_angle
from camsmooth.apriltag.layouts import Layout
from camsmooth.apriltag.pose import layout_candidates, project
from camsmooth.synth.tags import TAG_CAMERA, tag_trajectory, wall_layout


def _random_candidates(rng, n):
    times = np.cumsum(rng.uniform(0.02, 0.1, n))
    R = Rotation.random(2 * n, random_state=rng.integers(2**31)).as_matrix().reshape(n, 2, 3, 3)
    c = rng.normal(size=(n, 2, 3))
    e = rng.uniform(0.05, 1.0, (n, 2))
    k = [int(x) for x in rng.integers(1, 3, n)]
    return times, [R[f, :k[f]] for f in range(n)], [c[f, :k[f]] for f in range(n)], \
        [e[f, :k[f]] for f in range(n)]


def _brute(times, Rs, cs, es, sigma, order):
    """The cost of every sequence, written out directly from the module docstring."""
    from camsmooth.apriltag import ambiguity as amb

    n = len(times)
    Rp, cp, ep = amb._pad(Rs, cs, es)
    unary = 8 * ep**2 / (2 * sigma**2)
    dt = np.diff(times)
    ang = rotation_angle(Rp[:-1, :, None], Rp[1:, None, :])
    dist = np.linalg.norm(cp[:-1, :, None] - cp[1:, None, :], axis=-1)
    s_ang = np.median(ang.reshape(n - 1, -1).min(1))
    s_pos = np.median(dist.reshape(n - 1, -1).min(1))
    k1 = amb.NOISE_SCALE_1
    sa = np.sqrt(dt**2 + (k1 * s_ang) ** 2)[:, None, None]
    sp = np.sqrt(dt**2 + (k1 * s_pos) ** 2)[:, None, None]
    pair = np.minimum(0.5 * (ang / sa) ** 2 + 0.5 * (dist / sp) ** 2, 200.0)
    tri = _triple(times, Rp, cp, 200.0) if order == 2 and n > 2 else None
    best, best_cost = None, np.inf
    for seq in itertools.product((0, 1), repeat=n):
        cost = sum(unary[f, k] for f, k in enumerate(seq))
        cost += sum(pair[f, seq[f], seq[f + 1]] for f in range(n - 1))
        if tri is not None:
            cost += sum(tri[f, seq[f], seq[f + 1], seq[f + 2]] for f in range(n - 2))
        if cost < best_cost:
            best, best_cost = seq, cost
    return np.array(best), best_cost


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(2, 8), st.sampled_from([1, 2]))
def test_viterbi_is_the_exact_minimum(seed, n, order):
    rng = np.random.default_rng(seed)
    times, Rs, cs, es = _random_candidates(rng, n)
    got = choose_path(times, Rs, cs, es, sigma_px=0.3, order=order)
    want, cost = _brute(times, Rs, cs, es, 0.3, order)
    np.testing.assert_allclose(got.cost, cost, rtol=1e-9)
    assert (got.margin >= 0).all()
    single = np.array([len(e) == 1 for e in es])
    assert (got.margin[single] == 0).all() and (got.chosen[single] == 0).all()


def test_single_frame_and_per_frame_choice():
    es = [np.array([0.5, 0.2]), np.array([0.1])]
    assert choose_per_frame(es).tolist() == [1, 0]
    one = choose_path(np.array([0.0]), [np.tile(np.eye(3), (2, 1, 1))], [np.zeros((2, 3))],
                      [np.array([0.5, 0.2])], sigma_px=1.0)
    assert one.chosen.tolist() == [1] and one.margin[0] > 0


def _flip_counts(seed, n=150, near=2.0, far=4.0, size=0.10, noise=0.2, layout=None):
    """Per-frame and path choices on corner-noise sequences: frames whose chosen candidate is
    more than 1 degree further from the truth than the other one."""
    cam = TAG_CAMERA
    lay: Layout = layout or wall_layout(size)
    tr = tag_trajectory(n, 30.0, seed=seed, near=near, far=far)
    rng = np.random.default_rng(100 + seed)
    M = tr.matrices()
    R_cw = np.swapaxes(M[:, :3, :3], 1, 2)
    t_cw = -np.einsum("nij,nj->ni", R_cw, M[:, :3, 3])
    uv = project(cam.K, R_cw, t_cw, lay.corners())  # (n, tags, 4, 2)
    uv = uv + rng.normal(0, noise, uv.shape)
    cands = [layout_candidates(lay.ids, uv[f], lay, cam) for f in range(n)]
    Rs, cs, es = [c.R_wc for c in cands], [c.c for c in cands], [c.rms for c in cands]

    def flips(chosen):
        err = np.array([rotation_angle(Rs[f][k], M[f, :3, :3]) for f, k in enumerate(chosen)])
        other = np.array([rotation_angle(Rs[f][1 - k] if len(Rs[f]) > 1 else Rs[f][k],
                                         M[f, :3, :3]) for f, k in enumerate(chosen)])
        return int(np.sum(np.degrees(other) + 1.0 < np.degrees(err)))

    return flips(choose_per_frame(es)), flips(choose_path(tr.times, Rs, cs, es).chosen)


def test_path_removes_most_flips_of_small_distant_tags():
    """The issue's target is >= 90 % fewer flipped frames, measured over 10 sequences in
    benchmarks/bench_flips.py; these 3 short ones measured 80 % (50 -> 10): assert >= 75 %."""
    per_frame = path = 0
    for seed in (1, 2, 3):
        a, b = _flip_counts(seed)
        per_frame += a
        path += b
    assert per_frame >= 40  # the regime really is ambiguous
    assert path <= 0.25 * per_frame, (per_frame, path)


def test_small_distant_board_keeps_the_mirror_pose_and_the_path_settles_it():
    """Two coplanar 4 cm tags 6 cm apart at 3-5 m: the joint pose is ambiguous too, so the
    layout solver keeps both planar solutions, and the path removes the flips (measured
    56 -> 0)."""
    board = wall_layout(0.04, ids=(0, 1), spacing=0.06)
    per_frame, path = _flip_counts(1, n=150, near=3.0, far=5.0, layout=board)
    assert per_frame >= 30, per_frame
    assert path <= 0.1 * per_frame, (per_frame, path)
