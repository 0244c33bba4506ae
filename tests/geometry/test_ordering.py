"""Tour ordering of unordered photo collections: known true orders, invariances, metric."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from camsmooth.geometry.ordering import (
    _nearest_neighbour,
    pose_distance,
    pose_embedding,
    tour,
    tour_length,
)


def look_along(forward: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """wxyz world_from_cam quaternions of upright OpenCV cameras looking along ``forward``."""
    f = forward / np.linalg.norm(forward, axis=1, keepdims=True)
    right = np.cross(f, up)
    right /= np.linalg.norm(right, axis=1, keepdims=True)
    down = np.cross(f, right)
    R = np.stack([right, down, f], axis=2)
    return Rotation.from_matrix(R).as_quat()[:, [3, 0, 1, 2]]


def orbit(n: int, seed: int, noise: float = 0.0):
    """Cameras on a rising spiral around an object, looking at it: a video's true order."""
    rng = np.random.default_rng(seed)
    a = np.linspace(0, 1.5 * np.pi, n)
    pos = np.column_stack([4 * np.cos(a), 4 * np.sin(a), 0.5 * a])
    pos += noise * rng.normal(size=pos.shape)
    q = look_along(-pos * np.array([1, 1, 0]) + np.array([0, 0, 0.3]))
    return pos, q


def is_true_order(order: np.ndarray, truth: np.ndarray) -> bool:
    return bool(np.array_equal(order, truth) or np.array_equal(order, truth[::-1]))


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("n", [12, 60, 250])
def test_shuffled_orbit_recovered(seed, n):
    pos, q = orbit(n, seed, noise=1.0 / n)  # noise well below the spacing (about 19 / n)
    perm = np.random.default_rng(seed + 100).permutation(n)
    order = tour(pos[perm], q[perm])
    assert is_true_order(perm[order], np.arange(n))


def test_there_and_back_needs_the_viewing_angle():
    """A walk along a line looking ahead, then back looking the other way, at the same
    places: centres alone zig-zag between the two passes; the viewing angle keeps each pass
    in one piece. (The distance is symmetric, so either pass may be walked backwards.)"""
    n = 30
    x = np.linspace(0, 10, n)
    pos = np.concatenate([np.column_stack([x, np.zeros(n), np.zeros(n)]),
                          np.column_stack([x[::-1] + 0.01, 0.05 * np.ones(n), np.zeros(n)])])
    fwd = np.concatenate([np.tile([1.0, 0, 0], (n, 1)), np.tile([-1.0, 0, 0], (n, 1))])
    q = look_along(fwd)
    perm = np.random.default_rng(0).permutation(2 * n)

    def passes_whole(order):
        first = np.sort(perm[order][:n])
        runs = [np.abs(np.diff(perm[order][k * n:(k + 1) * n])) for k in (0, 1)]
        return (np.array_equal(first, np.arange(n)) or np.array_equal(first, np.arange(n, 2 * n))
                ) and all((r == 1).all() for r in runs)

    assert passes_whole(tour(pos[perm], q[perm]))
    assert not passes_whole(tour(pos[perm], q[perm], angle_weight=0.0))


@settings(max_examples=30, deadline=None)
@given(st.integers(3, 40), st.integers(0, 10**6))
def test_tour_is_a_short_permutation(n, seed):
    rng = np.random.default_rng(seed)
    pos = rng.normal(size=(n, 3))
    q = Rotation.random(n, random_state=seed).as_quat()[:, [3, 0, 1, 2]]
    order = tour(pos, q)
    assert sorted(order.tolist()) == list(range(n))
    e = pose_embedding(pos, q)
    length = tour_length(e, order)
    first = int(np.argmax(np.sum((e - e.mean(0)) ** 2, 1)))
    assert length <= tour_length(e, _nearest_neighbour(e, first)) + 1e-9
    # a local-search tour is no optimum: a lucky permutation of a few views can beat it a
    # little (n=4, seed=345: by 3 %), never by much; for a few views, check the optimum itself
    for _ in range(5):
        assert length <= 1.1 * tour_length(e, rng.permutation(n)) + 1e-9
    if n <= 7:
        from itertools import permutations

        best = min(tour_length(e, np.array(p)) for p in permutations(range(n)) if p[0] < p[-1])
        assert length <= 1.1 * best + 1e-9


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10**6), st.floats(1e-3, 1e3))
def test_tour_invariant_to_units_and_rigid_motion(seed, scale):
    pos, q = orbit(40, seed % 50, noise=0.05)
    perm = np.random.default_rng(seed).permutation(40)
    pos, q = pos[perm], q[perm]
    base = tour(pos, q)
    G = Rotation.random(random_state=seed)
    pos2 = G.apply(pos) * scale + np.array([5.0, -2.0, 1.0])
    q2 = (G * Rotation.from_quat(q[:, [1, 2, 3, 0]])).as_quat()[:, [3, 0, 1, 2]]
    assert np.array_equal(tour(pos2, q2), base)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 10**6), st.floats(0.0, 5.0), st.floats(0.1, 10.0))
def test_pose_distance_formula_and_metric(seed, w, L):
    rng = np.random.default_rng(seed)
    c = rng.normal(size=(3, 3))
    q = Rotation.random(3, random_state=seed).as_quat()[:, [3, 0, 1, 2]]
    d = pose_distance(c[[0, 0, 1]], q[[0, 0, 1]], c[[1, 2, 2]], q[[1, 2, 2]],
                      angle_weight=w, length_scale=L)
    z = Rotation.from_quat(q[:, [1, 2, 3, 0]]).apply([0.0, 0.0, 1.0])
    theta = np.arccos(np.clip(z[0] @ z[1], -1, 1))
    expect = np.sqrt(np.sum((c[0] - c[1]) ** 2) / L**2 + (w * 2 * np.sin(theta / 2)) ** 2)
    assert d[0] == pytest.approx(expect, rel=1e-9, abs=1e-12)
    assert d[1] <= d[0] + d[2] + 1e-12  # triangle inequality: d(0,2) <= d(0,1) + d(1,2)
    back = pose_distance(c[[1]], q[[1]], c[[0]], q[[0]], angle_weight=w, length_scale=L)
    assert back[0] == pytest.approx(d[0], rel=1e-12)


def test_start_sets_direction_and_tiny_inputs():
    pos, q = orbit(20, 0)
    perm = np.random.default_rng(3).permutation(20)
    order = tour(pos[perm], q[perm], start=int(np.flatnonzero(perm == 19)[0]))
    assert perm[order][0] == 19
    assert tour(pos[:1], q[:1]).tolist() == [0]
    assert tour(pos[:2], q[:2]).tolist() == [0, 1]
    same = tour(np.zeros((5, 3)), np.tile([1.0, 0, 0, 0], (5, 1)))
    assert sorted(same.tolist()) == list(range(5))
