"""Write a synthetic scene folder: ground truth, noisy observations, geometry, COLMAP model.

Layout of ``DIR`` (written whole or not at all: built in a temporary folder, then renamed)::

    gt.tum        ground truth, world_from_cam, every frame
    noisy.tum     the noisy observations (the frames that survived dropping)
    points.ply    the scene geometry, binary PLY with colours
    scene.json    every parameter used (scene, rate, length, seed, camera, noise, counts)
    sparse/0/     COLMAP model (pycolmap): cameras, images with the *noisy* poses, and 3D
                  points with tracks: the pixels where each camera really (at its true pose)
                  sees them; so the model's reprojection error measures the pose noise
    images/ ...   optional AprilTag renders of the ground truth (camsmooth.apriltag)
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from camsmooth.io.atomic import atomic_dir, check_dir_target
from camsmooth.io.points import write_ply
from camsmooth.io.tum import write_tum
from camsmooth.synth.noise import NoisyTrajectory
from camsmooth.synth.observations import observations
from camsmooth.synth.scenes import Scene

__all__ = ["write_scene_dir", "SCENE_FILES"]

SCENE_FILES = ("gt.tum", "noisy.tum", "points.ply", "scene.json")


def write_scene_dir(
    out_dir: str | os.PathLike[str],
    scene: Scene,
    noisy: NoisyTrajectory,
    *,
    colmap: bool = True,
    max_observations: int = 800,
    pixel_noise_px: float = 0.0,
    images: dict[str, Any] | None = None,
    params: dict[str, Any] | None = None,
    force: bool = False,
    progress: bool = False,
) -> dict[str, Any]:
    """Write ``scene`` and its ``noisy`` observations into ``out_dir`` (see the module doc).

    ``pixel_noise_px``: Gaussian noise (pixels, per axis) added to the COLMAP observations.
    ``images``: options for :func:`camsmooth.synth.tag_images.write_tag_sequence`
    (``layout_path``, ``blur_px``, ``noise_std``), or ``None`` for no images. An existing
    folder is replaced only when every file in it is one camsmooth wrote and that has not
    changed since (:func:`camsmooth.io.atomic.check_dir_target`; a ``scene.json`` proves
    nothing), or ``force`` is set. ``progress``: a progress bar while computing the
    observations.
    Returns what was written (the ``scene.json`` content).
    """
    out = Path(out_dir)
    check_dir_target(out, force)  # before any work; atomic_dir checks again at the swap
    info: dict[str, Any] = {
        "format": "camsmooth-synth",
        "version": 1,
        "conventions": {"quaternion": "wxyz (TUM files: xyzw)", "pose": "world_from_cam",
                        "camera_axes": "opencv (x right, y down, z forward)",
                        "time": "seconds", "world": "z up, metres"},
        **scene.params,
        "noise": {**noisy.trajectory.metadata.get("noise", {}),
                  "seed": noisy.trajectory.metadata.get("noise_seed")},
        "counts": noisy.summary(),
        "labels": {
            "dropped_frames": np.flatnonzero(noisy.dropped).tolist(),
            "outlier_frames": np.flatnonzero(noisy.outliers).tolist(),
            "planar_flip_frames": np.flatnonzero(noisy.planar_flips).tolist(),
            "sign_flip_frames": np.flatnonzero(noisy.sign_flips).tolist(),
        },
        "files": list(SCENE_FILES),
        **(params or {}),
    }
    with atomic_dir(out, force=force) as tmp:
        if images is not None:
            from camsmooth.synth.tag_images import write_tag_sequence

            res = write_tag_sequence(scene.trajectory, tmp, camera=scene.trajectory.camera,
                                     seed=int(scene.params.get("seed", 0)), **images)
            info["images"] = {k: (str(Path(v).relative_to(tmp)) if isinstance(v, (str, Path))
                                  and str(v).startswith(str(tmp)) else v)
                              for k, v in res.items()}
            info["files"].append("images/")
        header = f"camsmooth synth {scene.name}: ground truth (seed {scene.params.get('seed')})"
        write_tum(scene.trajectory, tmp / "gt.tum", header=header)
        write_tum(noisy.trajectory, tmp / "noisy.tum",
                  header=f"camsmooth synth {scene.name}: noisy observations")
        write_ply(scene.cloud, tmp / "points.ply")
        if colmap:
            from camsmooth.io.colmap import write_colmap

            obs = observations(scene.trajectory, scene.points, max_per_image=max_observations,
                               seed=int(scene.params.get("seed", 0)), progress=progress)
            obs = [obs[i] for i in noisy.kept]
            if pixel_noise_px > 0:
                rng = np.random.default_rng(int(scene.params.get("seed", 0)) + 7)
                obs = [(idx, xy + rng.normal(0, pixel_noise_px, xy.shape)) for idx, xy in obs]
            (tmp / "sparse").mkdir()
            write_colmap(noisy.trajectory, tmp / "sparse" / "0", points=scene.points,
                         colors=scene.cloud.rgb, observations=obs)
            info["colmap"] = {"path": "sparse/0", "images": len(noisy.kept),
                              "points": len(scene.points),
                              "observations": int(sum(len(o[0]) for o in obs)),
                              "max_observations_per_image": max_observations,
                              "pixel_noise_px": pixel_noise_px,
                              "note": "tracks from the true poses; approximate occlusion"}
            info["files"].append("sparse/0/")
        (tmp / "scene.json").write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
        _default_permissions(tmp)
    return info


def _default_permissions(root: Path) -> None:
    """Temporary files and folders are private (0600/0700); give the finished folder the
    permissions a plain ``mkdir``/``open`` would have had under the current umask."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(root, 0o777 & ~umask)
    for p in root.rglob("*"):
        os.chmod(p, (0o777 if p.is_dir() else 0o666) & ~umask)

