"""Layout-mode accuracy on rendered FRC-like frames: the weighted consensus vs the old vote.

    .venv/bin/python benchmarks/bench_layout_consensus.py [--frames 40] [--seed 0]

Scenes are the tests' (``tests/apriltag/test_apriltag_layout_consensus.py``): 6.5 in tag36h11 tags,
1280x720, f = 1000 px, rendered from the true tag poses (blur 0.5 px, noise 2 grey levels),
detected with the default detector and solved with the surveyed layout, ``reject_px = 4``:

* *far pair mis-surveyed*: a camera 0.55-1 m high, a near tag at 0.8-1.3 m and two tags
  6-8 m away whose survey is off together (10-15 cm, 2-3 degrees);
* *survey correct*: the same placements with a correct survey (the control);
* *1 of 4 mis-surveyed*: four tags at 2.2-3.6 m, one (in turn) surveyed 12-15 cm off.

``--frames`` random frames per scene. Methods: ``consensus``, today's
:func:`camsmooth.apriltag.pose.layout_candidates` (weighted MSAC over each tag's IPPE poses,
then joint refinement); ``old vote``, the previous rule kept below as the baseline
(:func:`vote_layout_candidates`: the tag pose most tags agree with, ties by lower error).
Errors are of the best candidate against the true world_from_cam: camera position (cm) and
rotation (degrees), median and 90th percentile; "right tags" counts frames whose used set is
the expected one (mis-surveyed tags rejected, all others used). Prints a markdown table.

Machine: the project's 2-core CPU machine (AMD EPYC; no GPU: nothing here uses one); the
solve time is the median per frame, rendering and detection excluded. Measured there with the
defaults (40 frames, seed 0): far pair mis-surveyed, position error median / p90 0.03 / 0.09 cm
with the consensus against 32 / 51 cm with the old vote (rotation 0.02 / 0.05 against 2.8 /
4.2 degrees; right tags 40/40 against 0/40); survey correct and 1 of 4 mis-surveyed: the two
agree (0.01-0.03 cm, 40/40); solve 3.0-3.2 ms against 2.0-2.4 ms.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "apriltag"))  # where the tests' scenes live

from test_apriltag_layout_consensus import (  # noqa: E402  (the tests' scenes)
    CAM,
    FAR,
    NEAR,
    field_frame,
    four_tag_frame,
    observe,
    pose_error,
)

from camsmooth.apriltag.layouts import Layout  # noqa: E402
from camsmooth.apriltag.pose import (  # noqa: E402
    Candidates,
    _alternative,
    _invert,
    _per_tag_rms,
    layout_candidates,
    tag_hypotheses,
)
from camsmooth.trajectory import Camera  # noqa: E402


def vote_layout_candidates(ids: np.ndarray, corners: np.ndarray, layout: Layout, camera: Camera, *,
                           reject_px: float = 4.0) -> Candidates:
    """BASELINE, the rule before the weighted consensus (verbatim, kept for comparison only).

    Every tag's two IPPE poses are hypotheses; the one that most tags agree with (per-tag RMS
    below ``reject_px``; ties: lower error) seeds a joint PnP over the agreeing tags,
    refined with LM and re-checked. A vote count: two far tags outvote one near tag.
    """
    h = tag_hypotheses(np.asarray(ids, dtype=np.int64), corners, layout, camera)
    if isinstance(h, Candidates):  # no known tag, or one: as today
        return h
    ids, unknown, pix, K, world = h.ids, h.unknown, h.pixels, h.K, h.world
    R_cw, t_cw = h.R_cw, h.t_cw
    hyp_R = R_cw.reshape(-1, 3, 3)
    hyp_t = t_cw.reshape(-1, 3)
    e = _per_tag_rms(K, hyp_R, hyp_t, world, pix)
    agree = e < reject_px
    score = agree.sum(axis=1) - 1e-6 * np.where(agree, e, 0).sum(axis=1)
    best = int(np.argmax(score))
    inl = agree[best]
    if inl.sum() < 1:
        inl = np.zeros(len(ids), bool)
        inl[best // 2] = True
    rvec = cv2.Rodrigues(hyp_R[best])[0]
    tvec = hyp_t[best].reshape(3, 1).copy()
    for _ in range(2):
        if inl.sum() >= 2:
            rvec, tvec = cv2.solvePnPRefineLM(world[inl].reshape(-1, 1, 3),
                                              pix[inl].reshape(-1, 1, 2), K, None, rvec, tvec)
        Rj = cv2.Rodrigues(rvec)[0][None]
        ej = _per_tag_rms(K, Rj, tvec.reshape(1, 3), world, pix)[0]
        new = ej < reject_px
        if not new.any():
            new = inl
        if (new == inl).all():
            break
        inl = new
    used_rms = float(np.sqrt(np.mean(ej[inl] ** 2)))
    Rs, ts, rms = [Rj[0]], [tvec.reshape(3)], [used_rms]
    alt = _alternative(K, Rj[0], world[inl], pix[inl], reject_px) if inl.sum() >= 2 else None
    if alt is not None:
        Rs.append(alt[0])
        ts.append(alt[1])
        rms.append(alt[2])
    order = np.argsort(rms)
    R_wc, c = _invert(np.array(Rs)[order], np.array(ts)[order])
    return Candidates(R_wc, c, np.array(rms)[order], ids[inl], ids[~inl], unknown)


METHODS = {"consensus": layout_candidates, "old vote": vote_layout_candidates}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    scenes = {  # name -> list of (scene, expected used ids)
        "far pair mis-surveyed": [(field_frame(np.random.default_rng([a.seed, 0, f])), [NEAR])
                                  for f in range(a.frames)],
        "survey correct": [(field_frame(np.random.default_rng([a.seed, 0, f]), mis_surveyed=False),
                            [NEAR, *FAR]) for f in range(a.frames)],
        "1 of 4 mis-surveyed": [(four_tag_frame(np.random.default_rng([a.seed, 1, f]), f % 4),
                                 sorted({10, 11, 12, 13} - {10 + f % 4})) for f in range(a.frames)],
    }
    print(f"{a.frames} rendered 1280x720 frames per scene (f = 1000 px, 6.5 in tag36h11), "
          f"seed {a.seed}, reject_px 4\n")
    print("| scene | method | position error cm: median | p90 | rotation error deg: median | p90 "
          "| right tags | solve ms |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name, frames in scenes.items():
        obs = [(sc, want, observe(sc, seed=f)) for f, (sc, want) in enumerate(frames)]
        for method, fn in METHODS.items():
            pos, rot, right, ms = [], [], 0, []
            for sc, want, r in obs:
                t0 = time.perf_counter()
                cand = fn(r.ids, r.corners, sc.surveyed, CAM)
                ms.append(1000 * (time.perf_counter() - t0))
                if not len(cand.rms):
                    pos.append(np.inf)
                    rot.append(np.inf)
                    continue
                dp, dr = pose_error(cand, sc.world_from_cam)
                pos.append(100 * dp)
                rot.append(dr)
                right += sorted(cand.used.tolist()) == want
            p, q = np.percentile(pos, [50, 90]), np.percentile(rot, [50, 90])
            print(f"| {name} | {method} | {p[0]:.2f} | {p[1]:.2f} | {q[0]:.2f} | {q[1]:.2f} "
                  f"| {right}/{len(obs)} | {np.median(ms):.2f} |")


if __name__ == "__main__":
    main()
