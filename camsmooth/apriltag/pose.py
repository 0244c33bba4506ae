"""Camera poses from tag corners: both IPPE solutions of one tag, and layout PnP by a weighted
consensus of the tags (each weighted by how well it alone fixes the camera) with rejection.

Conventions: corners are in camsmooth's order and pixel convention
(:mod:`camsmooth.apriltag.detect`); tag frames are camsmooth's (:mod:`.layouts`); results are
**world_from_cam** poses as rotation matrices ``R_wc`` and camera centres ``c`` (metres),
with OpenCV camera axes (x right, y down, z forward). Reprojection errors are RMS over the
corners, in pixels of the undistorted (pinhole) image.

Lens distortion is removed from the corners first (``cv2.undistortPoints`` back onto the
pixel grid of ``K``), so every PnP below is pinhole.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from camsmooth.apriltag.layouts import TAG_CORNERS, Layout
from camsmooth.errors import CamsmoothError
from camsmooth.lazy import optional_import
from camsmooth.trajectory import Camera

cv2 = optional_import("cv2", "AprilTag detection")

#: IPPE solutions that polish to within this (matrix entries; relative translation) are one
MERGE_TOL = 0.01
#: a tag's own RMS corner error counts as at least this (pixels) in its weight: with 2
#: residual degrees of freedom a tiny RMS is luck, not a better tag
NOISE_FLOOR_PX = 0.3
#: layout consensus: this many hypotheses (distinct agreeing sets) are refined and compared
CONSENSUS_TRIES = 4

__all__ = ["undistort_corners", "tag_candidates", "project", "layout_candidates", "Candidates",
           "tag_weights"]


def undistort_corners(corners: NDArray[np.float64], camera: Camera) -> NDArray[np.float64]:
    """Corners ``(..., 2)`` moved from the distorted image onto the pinhole image of ``K``."""
    c = np.asarray(corners, dtype=np.float64)
    if not camera.distortion or len(c) == 0:
        return c
    pts = c.reshape(-1, 1, 2)
    out = cv2.undistortPoints(pts, camera.K, np.asarray(camera.distortion), P=camera.K)
    return out.reshape(c.shape)


def project(K: NDArray[np.float64], R_cw: NDArray[np.float64], t_cw: NDArray[np.float64],
            points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pinhole projection of world ``points (..., 3)`` for poses ``R_cw (H, 3, 3)``, ``t (H, 3)``.

    Returns ``(H, ..., 2)`` pixels; points behind the camera come out at infinity.
    """
    p = np.einsum("hij,...j->h...i", R_cw, points)
    p += t_cw.reshape((len(t_cw),) + (1,) * (points.ndim - 1) + (3,))
    return _pixels(K, p)


def _pixels(K: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Camera-frame points ``(..., 3)`` to pixels ``(..., 2)``; behind the camera: infinity."""
    z = p[..., 2:3]
    front = np.broadcast_to(z > 1e-9, p[..., :2].shape)
    uv = np.divide(p[..., :2], z, out=np.full(p[..., :2].shape, np.inf), where=front)
    uv *= (K[0, 0], K[1, 1])
    uv += (K[0, 2], K[1, 2])
    return uv


def tag_candidates(corners: NDArray[np.float64], sizes: NDArray[np.float64],
                   K: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
    """Both IPPE solutions for each tag: ``R_ct (M, 2, 3, 3)``, ``t_ct (M, 2, 3)``, ``rms (M, 2)``.

    Each IPPE solution is polished by Levenberg-Marquardt on the reprojection error.

    ``corners (M, 4, 2)`` undistorted pixels, ``sizes (M,)`` tag edges in metres. ``R_ct, t_ct``
    map tag-frame points into the camera (cam_from_tag). Solution 0 has the lower error.
    Where OpenCV returns a single solution, or both polish into the same minimum, the
    second repeats the first with an infinite error.
    """
    m = len(corners)
    R = np.zeros((m, 2, 3, 3))
    R[..., [0, 1, 2], [0, 1, 2]] = 1.0
    t = np.zeros((m, 2, 3))
    found = np.zeros((m, 2), bool)
    obj = TAG_CORNERS[None] * (0.5 * np.asarray(sizes, np.float64))[:, None, None]  # (M, 4, 3)
    for k in range(m):  # one OpenCV call per tag: no batched IPPE in OpenCV
        pix = corners[k].reshape(4, 1, 2)
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj[k], pix, K, None,
                                                 flags=cv2.SOLVEPNP_IPPE_SQUARE)
        for j in range(min(n, 2)):
            # IPPE is exact for the homography, not the reprojection error: polish each
            # solution to its own least-squares minimum (the two stay distinct)
            rv, tv = cv2.solvePnPRefineLM(obj[k], pix, K, None, rvecs[j].copy(), tvecs[j].copy())
            R[k, j] = cv2.Rodrigues(rv)[0]
            t[k, j] = tv.reshape(3)
            found[k, j] = True
    # RMS corner error of every solution, all tags at once
    uv = _pixels(K, np.einsum("mkij,mcj->mkci", R, obj) + t[:, :, None, :])  # (M, 2, 4, 2)
    err = np.sqrt(np.mean(np.sum((uv - corners[:, None]) ** 2, axis=-1), axis=-1))
    # both polished into one minimum: the tag is not ambiguous (or OpenCV gave one solution)
    same = (np.abs(R[:, 0] - R[:, 1]).max(axis=(-1, -2)) < MERGE_TOL) & (
        np.linalg.norm(t[:, 0] - t[:, 1], axis=-1) < MERGE_TOL * np.linalg.norm(t[:, 0], axis=-1))
    single = ~found[:, 1] | same
    R[single, 1], t[single, 1] = R[single, 0], t[single, 0]
    found[:, 1] &= ~single
    err = np.where(found, err, np.inf)
    order = np.argsort(err, axis=1)
    take = np.arange(m)[:, None]
    return R[take, order], t[take, order], err[take, order]


@dataclass(frozen=True)
class Candidates:
    """Pose candidates of one frame, world_from_cam: ``R_wc (K, 3, 3)``, ``c (K, 3)``, ``rms (K,)``.

    ``used`` / ``rejected``: the tag ids that entered the final pose / were rejected as
    disagreeing with the others; ``unknown``: ids seen but not in the layout.
    """

    R_wc: NDArray[np.float64]
    c: NDArray[np.float64]
    rms: NDArray[np.float64]
    used: NDArray[np.int64]
    rejected: NDArray[np.int64]
    unknown: NDArray[np.int64]

    @classmethod
    def empty(cls, unknown: NDArray[np.int64] | None = None) -> Candidates:
        z = np.zeros(0, np.int64)
        return cls(np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros(0), z, z,
                   z if unknown is None else unknown)


def _invert(R: NDArray, t: NDArray) -> tuple[NDArray, NDArray]:
    Rt = np.swapaxes(R, -1, -2)
    return Rt, -np.einsum("...ij,...j->...i", Rt, t)


def _per_tag_rms(K: NDArray, R_cw: NDArray, t_cw: NDArray, world: NDArray,
                 pix: NDArray) -> NDArray:
    """RMS error ``(H, M)`` of each tag under each hypothesis."""
    uv = project(K, R_cw, t_cw, world)  # (H, M, 4, 2)
    with np.errstate(invalid="ignore"):
        e = np.sqrt(np.mean(np.sum((uv - pix[None]) ** 2, axis=-1), axis=-1))
    return np.where(np.isfinite(e), e, np.inf)


@dataclass(frozen=True, eq=False)
class TagHypotheses:
    """The camera poses each known tag of a frame gives on its own (both IPPE solutions)."""

    ids: NDArray[np.int64]  # (M,) known tags seen
    rows: NDArray[np.intp]  # their rows in the layout
    unknown: NDArray[np.int64]  # tags seen that the layout does not have
    pixels: NDArray[np.float64]  # (M, 4, 2) undistorted corners
    K: NDArray[np.float64]
    R_cw: NDArray[np.float64]  # (M, 2, 3, 3) cam_from_world per tag and solution
    t_cw: NDArray[np.float64]  # (M, 2, 3)
    t_ct: NDArray[np.float64]  # (M, 2, 3) cam_from_tag translations (the tags' distances)
    errors: NDArray[np.float64]  # (M, 2) per-tag RMS of each solution, px (inf: none)
    world: NDArray[np.float64]  # (M, 4, 3) the tags' corners in the world


def tag_hypotheses(ids: NDArray[np.int64], corners: NDArray[np.float64], layout: Layout,
                   camera: Camera) -> TagHypotheses | Candidates:
    """Every known tag's two IPPE poses of the camera (``cam_from_world = cam_from_tag @
    tag_from_world``); with no known tag or one, the final :class:`Candidates` directly."""
    rows = layout.index(ids)
    known = rows >= 0
    unknown = ids[~known]
    if not known.any():
        return Candidates.empty(unknown)
    ids, rows = ids[known], rows[known]
    pix = undistort_corners(corners[known], camera)
    K = camera.K
    R_ct, t_ct, err = tag_candidates(pix, layout.sizes[rows], K)
    T_wt = layout.world_from_tag[rows]
    R_tw, t_tw = _invert(T_wt[:, :3, :3], T_wt[:, :3, 3])
    R_cw = np.einsum("mkij,mjl->mkil", R_ct, R_tw)
    t_cw = np.einsum("mkij,mj->mki", R_ct, t_tw) + t_ct
    if len(ids) == 1:
        R_wc, c = _invert(R_cw[0], t_cw[0])
        ok = np.isfinite(err[0])
        return Candidates(R_wc[ok], c[ok], err[0][ok], ids, np.zeros(0, np.int64), unknown)
    return TagHypotheses(ids, rows, unknown, pix, K, R_cw, t_cw, t_ct, err, layout.corners(rows))


def layout_candidates(ids: NDArray[np.int64], corners: NDArray[np.float64], layout: Layout,
                      camera: Camera, *, reject_px: float = 4.0) -> Candidates:
    """World_from_cam candidates of one frame from the layout tags it sees.

    ``ids (M,)`` and ``corners (M, 4, 2)`` as the detector returns them (distorted pixels);
    ``reject_px``: the per-tag RMS corner error (pixels) above which a tag disagrees with a
    pose. One known tag: both IPPE solutions (the ambiguity is settled over time later).

    Several: a weighted consensus (:func:`_consensus`). Every tag's two IPPE poses are
    hypotheses for the camera, each scored by all tags with a truncated-quadratic (MSAC) cost
    ``sum_m w_m min((e_m / reject_px)^2, 1)`` over the per-tag RMS errors ``e_m``, where the
    weight ``w_m`` is how well tag ``m`` alone fixes the camera (:func:`tag_weights`): a near,
    large, face-on, cleanly detected tag weighs far more than a distant or grazing one (about
    as ``1 / d^2``), so two far tags cannot outvote it, while tags seen alike still count as
    votes (three agreeing tags reject a fourth). The best hypotheses seed a joint PnP over
    the tags that agree with them, refined with Levenberg-Marquardt (``cv2.solvePnPRefineLM``)
    and re-checked; the refined pose of lowest cost wins and the tags that disagree with it
    are rejected. When the agreeing tags also fit a mirrored pose (a small, distant board),
    that pose is the second candidate, for the path to settle. Bad shapes or non-finite
    input: :class:`CamsmoothError`.
    """
    ids, corners = _check_input(ids, corners, reject_px)
    h = tag_hypotheses(ids, corners, layout, camera)
    if isinstance(h, Candidates):  # no known tag, or one
        return h
    ids, unknown, pix, K, R_cw, t_cw, t_ct, err, world = (h.ids, h.unknown, h.pixels, h.K, h.R_cw, h.t_cw,
                                                          h.t_ct, h.errors, h.world)
    weights = tag_weights(pix, np.linalg.norm(t_ct[:, 0], axis=-1), err[:, 0])
    found = _consensus(K, R_cw.reshape(-1, 3, 3), t_cw.reshape(-1, 3), np.isfinite(err).reshape(-1),
                       world, pix, weights, reject_px)
    if found is None:  # no tag gave a pose at all
        return Candidates.empty(unknown)
    Rj, tvec, ej, inl = found
    used_rms = float(np.sqrt(np.mean(ej[inl] ** 2)))
    Rs, ts, rms = [Rj], [tvec], [used_rms]
    alt = _alternative(K, Rj, world[inl], pix[inl], reject_px) if inl.sum() >= 2 else None
    if alt is not None:
        Rs.append(alt[0])
        ts.append(alt[1])
        rms.append(alt[2])
    order = np.argsort(rms)
    R_wc, c = _invert(np.array(Rs)[order], np.array(ts)[order])
    return Candidates(R_wc, c, np.array(rms)[order], ids[inl], ids[~inl], unknown)


def _check_input(ids: NDArray, corners: NDArray, reject_px: float) -> tuple[NDArray, NDArray]:
    """``ids (M,)`` int64 and ``corners (M, 4, 2)`` float64, or a one-line CamsmoothError."""
    ids = np.asarray(ids)
    c = np.asarray(corners, dtype=np.float64)
    if ids.ndim != 1 or (len(ids) and not np.issubdtype(ids.dtype, np.integer)):
        raise CamsmoothError(f"tag ids must be a 1-D array of integers, got shape {ids.shape} "
                             f"({ids.dtype})")
    if c.shape != (len(ids), 4, 2):
        raise CamsmoothError(f"tag corners must have shape ({len(ids)}, 4, 2) for {len(ids)} ids, "
                             f"got {c.shape}")
    if not np.isfinite(c).all():
        raise CamsmoothError("tag corners must be finite pixel coordinates")
    if not (np.isfinite(reject_px) and reject_px > 0):
        raise CamsmoothError(f"reject_px must be a positive number of pixels, got {reject_px}")
    return ids.astype(np.int64), c


def tag_weights(corners: NDArray[np.float64], distance: NDArray[np.float64],
                rms: NDArray[np.float64]) -> NDArray[np.float64]:
    """How well each tag alone fixes the camera: ``w (M,)``, largest 1 (0: no information).

    ``w_m = L_m / (sigma_m d_m)``: the inverse of the camera-position error a tag gives,
    about ``sigma d / L`` metres (its rotation is known to ``sigma / L`` radians, which the
    distance turns into position). ``L_m``: the square root of the tag's apparent area in
    pixels (``corners (M, 4, 2)``, undistorted); ``d_m``: its distance from the camera
    (metres, ``distance (M,)`` from its own pose); ``sigma_m = max(rms_m, NOISE_FLOOR_PX)``
    its own RMS corner error in pixels. So the weight falls as ``1 / d^2`` for tags of one
    size (as the apparent area), with the foreshortening of a tag seen at an angle, and for
    tags that fit their own pose badly; tags seen alike weigh alike, so among them the
    consensus is a vote.

    Not the corner-Jacobian covariance: with the same noise on every corner it rates a
    face-on tag lowest (its tilt is second order there: the planar ambiguity, which both
    IPPE hypotheses already cover) and a grazing sliver highest, the reverse of how reliably
    a detector locates such corners.
    """
    c = np.asarray(corners, np.float64)
    x, y = c[..., 0], c[..., 1]
    area = 0.5 * np.abs(np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1))
    sigma = np.maximum(np.where(np.isfinite(rms), rms, np.inf), NOISE_FLOOR_PX)
    d = np.asarray(distance, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.sqrt(area) / (sigma * d)
    w = np.where(np.isfinite(w) & (d > 0), w, 0.0)
    top = w.max(initial=0.0)
    return w / top if top > 0 else w


def _msac(e: NDArray, weights: NDArray, reject_px: float) -> NDArray:
    """Weighted truncated-quadratic cost ``(H,)`` of per-tag errors ``e (H, M)``; lower is better.

    A tag within ``reject_px`` costs ``w (e / reject_px)^2``, one outside costs ``w``: a
    disagreeing tag costs its full weight however far off it is (robust), an agreeing one
    less the better it fits. A 1e-6 unweighted term breaks ties between zero-weight tags.
    """
    u = np.minimum((e / reject_px) ** 2, 1.0)
    return u @ weights + 1e-6 * u.sum(axis=-1)


def _consensus(K: NDArray, hyp_R: NDArray, hyp_t: NDArray, valid: NDArray, world: NDArray,
               pix: NDArray, weights: NDArray, reject_px: float
               ) -> tuple[NDArray, NDArray, NDArray, NDArray] | None:
    """The weighted consensus pose of several tags (see :func:`layout_candidates`).

    ``hyp_R (2M, 3, 3)``, ``hyp_t (2M, 3)``: cam_from_world of each tag's IPPE solutions
    (``valid``: those OpenCV returned). Up to ``CONSENSUS_TRIES`` hypotheses of lowest cost,
    each with a different set of agreeing tags, are refined jointly over that set; the
    refined pose of lowest cost wins. Returns cam_from_world ``(R (3, 3), t (3,))``, the
    per-tag RMS errors under it ``(M,)`` and the agreeing tags ``(M,)`` bool; None when no
    hypothesis is valid.
    """
    e = _per_tag_rms(K, hyp_R, hyp_t, world, pix)  # (2M, M)
    cost = np.where(valid, _msac(e, weights, reject_px), np.inf)
    best = None
    seen: list[NDArray] = []
    for h in np.argsort(cost, kind="stable"):
        if not np.isfinite(cost[h]) or len(seen) >= CONSENSUS_TRIES:
            break
        inl = e[h] < reject_px
        if not inl.any():  # not even its own tag fits it: start from that tag alone
            inl = np.zeros(len(world), bool)
            inl[h // 2] = True
        if any((inl == s).all() for s in seen):
            continue
        seen.append(inl)
        R, t, ej, inl = _refine(K, hyp_R[h], hyp_t[h], inl, world, pix, reject_px)
        c = float(_msac(ej[None], weights, reject_px)[0])
        if best is None or c < best[0]:
            best = (c, R, t, ej, inl)
    return None if best is None else best[1:]


def _refine(K: NDArray, R0: NDArray, t0: NDArray, inl: NDArray, world: NDArray, pix: NDArray,
            reject_px: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Joint LM pose over the tags ``inl``, re-checked: tags within ``reject_px`` of the refined
    pose join, the others leave (three rounds at most; an empty set keeps the previous one).
    Returns cam_from_world ``R (3, 3)``, ``t (3,)``, the per-tag RMS errors and the set."""
    rvec = cv2.Rodrigues(R0)[0]
    tvec = np.asarray(t0, np.float64).reshape(3, 1).copy()
    for _ in range(3):
        if inl.sum() >= 2:  # one tag: its IPPE pose is already its own LM optimum
            rvec, tvec = cv2.solvePnPRefineLM(world[inl].reshape(-1, 1, 3),
                                              pix[inl].reshape(-1, 1, 2), K, None, rvec, tvec)
        R = cv2.Rodrigues(rvec)[0]
        ej = _per_tag_rms(K, R[None], tvec.reshape(1, 3), world, pix)[0]
        new = ej < reject_px
        if not new.any():
            new = inl
        if (new == inl).all():
            break
        inl = new
    return R, tvec.reshape(3), ej, inl


def _alternative(K: NDArray, R_best: NDArray, world: NDArray, pix: NDArray,
                 reject_px: float) -> tuple[NDArray, NDArray, float] | None:
    """The mirror pose of a small, distant set of coplanar tags, when it also fits.

    Coplanar corners have two planar-pose solutions (``SOLVEPNP_IPPE`` over all of them); the
    one further from ``R_best`` is polished jointly and kept when every tag fits it within
    ``reject_px`` and it is more than 1 degree from ``R_best``. Tags off one plane: none.
    """
    from camsmooth.apriltag.ambiguity import rotation_angle

    pts = world.reshape(-1, 3)
    sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    if sv[2] > 1e-6 * sv[0]:
        return None
    n, rvecs, tvecs, _ = cv2.solvePnPGeneric(pts.reshape(-1, 1, 3), pix.reshape(-1, 1, 2), K,
                                             None, flags=cv2.SOLVEPNP_IPPE)
    best = None
    for j in range(n):
        rvec, tvec = cv2.solvePnPRefineLM(pts.reshape(-1, 1, 3), pix.reshape(-1, 1, 2), K, None,
                                          rvecs[j].copy(), tvecs[j].copy())
        R = cv2.Rodrigues(rvec)[0]
        if rotation_angle(R, R_best) < np.radians(1.0):
            continue
        ej = _per_tag_rms(K, R[None], tvec.reshape(1, 3), world, pix)[0]
        if (ej < reject_px).all():
            rms = float(np.sqrt(np.mean(ej**2)))
            if best is None or rms < best[2]:
                best = (R, tvec.reshape(3), rms)
    return best
