"""The keyframes of nerfstudio's viewer, written beside a camera path.

nerfstudio's viewer rebuilds a path from ``keyframes`` alone on "Load Path" (ns-render reads
only ``camera_path``). :func:`viewer_keyframes` writes key poses as the viewer writes its own
(nerfstudio/viewer/render_panel.py); the keys, timed where the output passes them, come from
:meth:`camsmooth.curves.path.PosePath.retimed_keys` (io knows nothing of curves).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.io.nerfstudio.world import gl_camera_to_world
from camsmooth.trajectory import Trajectory

__all__ = ["VIEWER_DEFAULT_FOV_DEG", "viewer_keyframes"]


VIEWER_DEFAULT_FOV_DEG = 75.0
"""The viewer's "Default FOV" slider at start (nerfstudio/viewer/render_panel.py)."""


def viewer_keyframes(
    keys: Trajectory,
    frames_t: NDArray[np.float64],
    world: ArrayLike | None,
    fov: float | None,
    aspect: float,
    seconds: float,
    is_cycle: bool,
) -> list[dict[str, Any]]:
    """The ``keyframes`` list of nerfstudio's viewer (render_panel.py) for ``keys``.

    Each key is placed in the video where the frames pass it (``frames_t``: the frames'
    times, on the keys' clock; ns-render plays frame ``i`` of ``N`` at ``i seconds / N``):
    at fraction ``j / (N - 1)`` of ``seconds`` for an open path (the keys span the video),
    ``j / N`` for a lap. Key ``i > 0`` carries the transition from key ``i - 1`` as an
    override; in a lap key 0 carries the one from the last key back to it.
    """
    n = len(frames_t)
    if n < 2 or len(keys) < 2:
        return []
    grid_t, grid_j = frames_t, np.arange(n, dtype=np.float64)
    if is_cycle:  # the lap ends one frame step after the last frame, at the first pose again
        grid_t = np.append(frames_t, 2 * frames_t[-1] - frames_t[-2])
        grid_j = np.arange(n + 1, dtype=np.float64)
    j = np.interp(keys.times, grid_t, grid_j)
    frac = j / (n if is_cycle else n - 1)
    keep = np.flatnonzero(np.diff(frac, prepend=-np.inf) > 1e-9)
    if is_cycle:
        keep = keep[frac[keep] < 1.0 - 1e-9]
    if len(keep) < 2:
        return []
    frac = frac[keep]
    c2w = gl_camera_to_world(keys.select(keep), world)
    if fov is not None:
        fovs = np.full(len(keep), float(fov))
    elif keys.cameras is not None:
        fovs = np.array([keys.cameras[i].vertical_fov_deg for i in keep])
    else:
        raise CamsmoothError("viewer keyframes need a field of view: give `fov`")
    out = []
    for k in range(len(keep)):
        if k > 0:
            sec: float | None = float(seconds * (frac[k] - frac[k - 1]))
        elif is_cycle:
            sec = float(seconds * (1.0 - frac[-1] + frac[0]))
        else:
            sec = None  # the viewer ignores the first key's transition on an open path
        out.append({"matrix": [float(v) for v in c2w[k].reshape(-1)], "fov": float(fovs[k]),
                    "aspect": float(aspect), "override_transition_enabled": sec is not None,
                    "override_transition_sec": sec})
    return out
