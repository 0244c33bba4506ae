"""The camera list ``ns-export cameras`` writes (``transforms_train.json``,
``transforms_eval.json``): OpenGL camera_to_world in nerfstudio's dataparser world, no times."""

from __future__ import annotations

import math
import os

import numpy as np
from numpy.typing import ArrayLike

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.io.nerfstudio.world import _as4, _from_gl
from camsmooth.trajectory import Trajectory

__all__ = ["read_ns_cameras"]


def read_ns_cameras(path: str | os.PathLike[str], *, fps: float = 30.0,
                    world: ArrayLike | None = None) -> Trajectory:
    """Read the camera list ``ns-export cameras`` writes (``transforms_train.json``,
    ``transforms_eval.json``): a JSON list of ``{"file_path": ..., "transform": 3x4}``.

    ``transform`` is nerfstudio's OpenGL camera_to_world in its dataparser world (oriented,
    centred, scaled); ``world`` is that world's 4x4 from COLMAP's (default identity: poses
    stay in nerfstudio's world). The list has no times: frame ``i`` is at ``i / fps``.
    Names are the image file names.
    """
    from camsmooth.io.text import parse_json, read_text

    d = parse_json(read_text(path, "JSON file"), path)
    if not isinstance(d, list) or not d:
        raise InputError("an ns-export camera list must be a non-empty JSON list", path)
    mats, names = [], []
    for i, f in enumerate(d):
        if not isinstance(f, dict) or "transform" not in f:
            raise InputError(f"camera {i}: expected an object with 'file_path' and 'transform'", path)
        m = _as4(f["transform"], f"camera {i}: transform", path)
        mats.append(m)
        names.append(str(f.get("file_path", f"{i:05d}")))
    if not (math.isfinite(fps) and fps > 0):
        raise CamsmoothError(f"fps must be positive, got {fps}")
    W = None if world is None else np.asarray(world, dtype=np.float64)
    try:
        return _from_gl(np.arange(len(mats)) / float(fps), np.array(mats), W, names=names,
                        metadata={"source": str(path), "format": "ns-cameras"})
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None
