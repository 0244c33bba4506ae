"""Order an unordered photo collection into a short tour, so a fly-through does not zig-zag.

The pose distance mixes where the cameras are and where they look. Each view becomes a point
of R^6, ``e = (c / L, w * v)``, with ``c`` the camera centre, ``v`` the unit viewing direction
(the camera's +z axis in the world), ``L`` a length scale and ``w`` the weight of the viewing
direction; the distance is the Euclidean one between those points::

    d(i, j) = sqrt(|c_i - c_j|^2 / L^2 + w^2 |v_i - v_j|^2),   |v_i - v_j| = 2 sin(theta_ij / 2)

so ``theta`` radians of turn (small) cost as much as ``w * theta * L`` of travel. ``L``
defaults to the median distance from each camera to its nearest neighbour among those
looking the same way (within 30 degrees): scale-free, so the result does not depend on the
model's units. It is a metric, so a k-d tree finds candidate
neighbours.

The tour is an open path (a fly-through has two ends). It is built by nearest neighbour from
an extreme view, then improved by 2-opt moves over each view's nearest candidates; the open
ends are handled by a virtual view at distance 0 from every view, which turns the path into
a cycle so that 2-opt may also move the ends.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.wording import count

__all__ = ["pose_embedding", "pose_distance", "tour", "tour_length"]


def _directions(quaternions: NDArray[np.float64]) -> NDArray[np.float64]:
    return qt.rotate(quaternions, np.array([0.0, 0.0, 1.0]))


def default_length_scale(positions: ArrayLike, quaternions: ArrayLike | None = None,
                         *, max_angle: float = math.radians(30.0), k: int = 16) -> float:
    """The typical spacing between neighbouring views: the median, over the views, of the
    distance to the nearest other view that looks the same way (viewing directions within
    ``max_angle`` radians; any direction when ``quaternions`` is None).

    Requiring a similar viewing direction keeps a capture that passes the same places twice
    in opposite directions from taking the small distance between its two passes as its
    spacing. 1.0 when no such pair exists or all centres coincide.
    """
    from scipy.spatial import cKDTree

    c = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    n = len(c)
    if n < 2:
        return 1.0
    kk = min(k, n - 1)
    d, j = cKDTree(c).query(c, k=kk + 1)
    d, j = np.asarray(d).reshape(n, -1)[:, 1:], np.asarray(j).reshape(n, -1)[:, 1:]
    ok = d > 0
    if quaternions is not None:
        v = _directions(qt.normalize(np.asarray(quaternions, dtype=np.float64).reshape(-1, 4)))
        ok &= np.einsum("ij,ikj->ik", v, v[j]) >= math.cos(max_angle)
    has = ok.any(axis=1)
    if not has.any():
        return 1.0
    first = np.argmax(ok, axis=1)
    return float(np.median(d[has, first[has]]))


def pose_embedding(
    positions: ArrayLike,
    quaternions: ArrayLike,
    *,
    angle_weight: float = 1.0,
    length_scale: float | None = None,
) -> NDArray[np.float64]:
    """The ``(N, 6)`` points ``(c / L, w v)`` whose Euclidean distances are the pose distances.

    ``quaternions`` are world_from_cam (wxyz); ``angle_weight`` is ``w`` (per radian of
    viewing angle, in units of ``L``); ``length_scale`` is ``L`` (default:
    :func:`default_length_scale`).
    """
    c = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    q = qt.normalize(np.asarray(quaternions, dtype=np.float64).reshape(-1, 4))
    if len(c) != len(q):
        raise CamsmoothError(f"{len(c)} positions but {len(q)} orientations")
    if not angle_weight >= 0:
        raise CamsmoothError(f"angle weight must be >= 0, got {angle_weight}")
    L = default_length_scale(c, q) if length_scale is None else float(length_scale)
    if not L > 0:
        raise CamsmoothError(f"length scale must be positive, got {L}")
    return np.hstack([c / L, angle_weight * _directions(q)])


def pose_distance(
    positions_a: ArrayLike, quaternions_a: ArrayLike, positions_b: ArrayLike,
    quaternions_b: ArrayLike, *, angle_weight: float = 1.0, length_scale: float = 1.0,
) -> NDArray[np.float64]:
    """Pose distance (see the module notes) between matching rows of two pose sets."""
    ea = pose_embedding(positions_a, quaternions_a, angle_weight=angle_weight,
                        length_scale=length_scale)
    eb = pose_embedding(positions_b, quaternions_b, angle_weight=angle_weight,
                        length_scale=length_scale)
    return np.linalg.norm(ea - eb, axis=-1)


def tour_length(embedding: ArrayLike, order: ArrayLike) -> float:
    """Length of the open path visiting ``embedding`` rows in ``order``."""
    e = np.asarray(embedding, dtype=np.float64)[np.asarray(order)]
    return float(np.linalg.norm(np.diff(e, axis=0), axis=1).sum())


def _nearest_neighbour(e: NDArray[np.float64], start: int) -> NDArray[np.int64]:
    n = len(e)
    order = np.empty(n, dtype=np.int64)
    free = np.ones(n, dtype=bool)
    cur = start
    d2 = np.empty(n)
    for k in range(n):
        order[k] = cur
        free[cur] = False
        if k == n - 1:
            break
        np.sum((e - e[cur]) ** 2, axis=1, out=d2)
        d2[~free] = np.inf
        cur = int(np.argmin(d2))
    return order


def _two_opt(e: NDArray[np.float64], order: NDArray[np.int64], k: int,
             max_passes: int) -> NDArray[np.int64]:
    """2-opt with neighbour lists on the cycle ``order + [dummy]`` (dummy = index n)."""
    from scipy.spatial import cKDTree

    n = len(e)
    kk = min(k, n - 1)
    _, nbr = cKDTree(e).query(e, k=kk + 1)
    nbr = np.asarray(nbr)[:, 1:].reshape(n, kk)
    # Every real view may also connect to the dummy (becoming an end of the path).
    cand = np.hstack([nbr, np.full((n, 1), n)])
    ez = np.vstack([e, np.zeros((1, e.shape[1]))])

    def dist(a: NDArray[np.int64], b: NDArray[np.int64]) -> NDArray[np.float64]:
        d = np.linalg.norm(ez[a] - ez[b], axis=-1)
        return np.where((a == n) | (b == n), 0.0, d)

    cyc = np.append(order, n)  # length m = n + 1, closed
    m = n + 1
    pos = np.empty(m, dtype=np.int64)
    pos[cyc] = np.arange(m)
    for _ in range(max_passes):
        improved = False
        for t1 in range(n):
            for direction in (1, -1):
                i = pos[t1]
                t2 = cyc[(i + direction) % m]
                d12 = dist(np.array([t1]), np.array([t2]))[0]
                t3 = cand[t1]
                t3 = t3[(t3 != t2) & (t3 != t1)]
                if not len(t3):
                    continue
                j = pos[t3]
                t4 = cyc[(j + direction) % m]
                gain = d12 + dist(t3, t4) - dist(np.full(len(t3), t1), t3) - dist(
                    np.full(len(t3), t2), t4)
                gain[t4 == t1] = -np.inf
                b = int(np.argmax(gain))
                if gain[b] <= 1e-12:
                    continue
                # Replace edges (t1,t2), (t3,t4) by (t1,t3), (t2,t4): reverse the run
                # t2..t3 (forward) or t3..t2 (backward) of the cycle.
                if direction == 1:
                    a, c = int((i + 1) % m), int(j[b])
                else:
                    a, c = int(j[b]), int((i - 1) % m)
                _reverse(cyc, pos, a, c, m)
                improved = True
        if not improved:
            break
    # Cut the cycle at the dummy.
    z = pos[n]
    path = np.concatenate([cyc[z + 1:], cyc[:z]])
    return path


def _reverse(cyc: NDArray[np.int64], pos: NDArray[np.int64], a: int, c: int, m: int) -> None:
    """Reverse the cyclic segment from index ``a`` to index ``c`` (inclusive) in place."""
    length = (c - a) % m + 1
    if length > m // 2:  # reversing the complement gives the same cycle and is shorter
        a, c = (c + 1) % m, (a - 1) % m
        length = m - length
    if length < 2:
        return
    idx = (a + np.arange(length)) % m
    seg = cyc[idx][::-1].copy()
    cyc[idx] = seg
    pos[seg] = idx


def tour(
    positions: ArrayLike,
    quaternions: ArrayLike,
    *,
    angle_weight: float = 1.0,
    length_scale: float | None = None,
    start: int | None = None,
    neighbours: int = 16,
    max_passes: int = 50,
) -> NDArray[np.int64]:
    """A short open tour over the views: the permutation ``order`` (view indices).

    ``start`` (optional) is a view the tour should begin near: the tour is reversed if
    that view sits in its second half (the default is the first view given, so that a
    collection already roughly in order keeps its direction). Deterministic.
    """
    e = pose_embedding(positions, quaternions, angle_weight=angle_weight,
                       length_scale=length_scale)
    n = len(e)
    if n <= 2:
        return np.arange(n, dtype=np.int64)
    # Start from an extreme view: the farthest from the centroid.
    first = int(np.argmax(np.sum((e - e.mean(axis=0)) ** 2, axis=1)))
    order = _nearest_neighbour(e, first)
    order = _two_opt(e, order, neighbours, max_passes)
    ref = 0 if start is None else int(start)
    if not 0 <= ref < n:
        raise CamsmoothError(f"start view {ref} out of range for {count(n, 'view')}")
    p = int(np.flatnonzero(order == ref)[0])
    if p > n - 1 - p:
        order = order[::-1].copy()
    return order
