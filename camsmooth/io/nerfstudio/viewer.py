"""The keyframes of nerfstudio's viewer, written beside a camera path.

nerfstudio's viewer rebuilds a path from ``keyframes`` alone on "Load Path" (ns-render reads
only ``camera_path``). :func:`viewer_keys` times a fitted path's keys where its samples pass
them, on the output clock; :func:`viewer_keyframes` writes them as the viewer writes its own
(nerfstudio/viewer/render_panel.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.io.nerfstudio.world import gl_camera_to_world
from camsmooth.trajectory import Trajectory

__all__ = ["VIEWER_DEFAULT_FOV_DEG", "viewer_keys", "viewer_keyframes"]


VIEWER_DEFAULT_FOV_DEG = 75.0
"""The viewer's "Default FOV" slider at start (nerfstudio/viewer/render_panel.py)."""


def viewer_keys(
    path: Any,
    *,
    duration: float | None = None,
    constant_speed: str | None = None,
    length_scale: float | None = None,
    ease: float = 0.0,
    exact: bool = False,
) -> Trajectory:
    """The key poses of a fitted ``path`` (a :class:`~camsmooth.curves.path.PosePath`, or a
    fly-through wrapping one), at the times the samples of ``path.sample(...)`` with the same
    ``duration`` / ``constant_speed`` / ``length_scale`` / ``ease`` pass them (seconds, on
    that output clock): what :func:`camera_path_dict` writes as the viewer's keyframes.

    A key the re-timed clock passes at the same instant as the one before (a rest under
    constant speed) is left out. ``exact`` is accepted for the same options and unused (the
    keys are evaluated exactly).
    """
    del exact
    keys = path.sample(np.asarray(path.knots, dtype=np.float64))
    if constant_speed is None and not ease > 0 and duration is None:
        return keys
    from camsmooth.curves.arclength import ease_profile

    local = np.asarray(path.orientation_curve.times, dtype=np.float64)
    if constant_speed is not None:
        table = path.arc_length(constant_speed, length_scale)
        if table.length <= 0:
            raise CamsmoothError(f"the path does not move in {constant_speed}: constant speed is undefined")
        done = np.interp(local, table.t, table.s) / table.length  # knots are cell boundaries
    else:
        done = (local - local[0]) / (local[-1] - local[0])
    # the time fraction whose eased progress is `done` (ease_profile is increasing)
    grid = np.linspace(0.0, 1.0, 20001)
    frac = np.interp(done, ease_profile(grid, ease), grid) if ease > 0 else done
    t = frac * float(duration) if duration is not None else path.t_start + frac * path.duration
    keep = np.flatnonzero(np.diff(t, prepend=-np.inf) > 0)
    return keys.select(keep).replace(times=t[keep])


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
