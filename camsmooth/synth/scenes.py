"""Synthetic ground truth: smooth, physically plausible camera motions with scene geometry.

Every scene is a function of time in seconds (no per-frame state), so any rate and length can
be sampled and the same ``seed`` gives the same scene. The registry :data:`SCENES` maps a name
to a :data:`SceneFunction`; other modules add scenes with :func:`register_scene`.

Conventions (docs/conventions.md): world z is up (gravity along -z), metres; poses are world_from_cam
with OpenCV camera axes (x right, y down, z forward); quaternions wxyz; time in seconds.

The built-in scenes (``orbit``, ``flythrough``, ``handheld``, ``turntable``, ``gimbal``) are
in :mod:`.builtin`, the ``tags`` scene in :mod:`.tags`; their geometry samplers in
:mod:`.clouds`, the body-mounted camera in :mod:`.body`.

Geometry is a coloured point cloud (ground, walls, objects) around the motion; it is what the
COLMAP output observes (:func:`.observations.observations`) and what previews draw.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError, shown
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import lift
from camsmooth.io.points import PointCloud
from camsmooth.trajectory import Camera, Trajectory

__all__ = ["SCENES", "Motion", "Scene", "SceneFunction", "register_scene", "make_scene", "scene_times",
           "SCENE_CAMERA"]

Array = NDArray[np.float64]

#: The camera of every scene pose unless one is given: 1280x720 pixels, 60 degrees vertical
#: field of view, centred principal point.
SCENE_CAMERA = Camera.from_fov(1280, 720, 60.0)


class Motion(NamedTuple):
    """What a scene function returns: poses at the asked times plus geometry.

    ``quaternions (N, 4)`` world_from_cam, ``positions (N, 3)`` metres; ``points (M, 3)``
    and ``colors (M, 3)`` in ``[0, 1]``; ``targets (N, 3)`` the world point each camera looks
    at (used as the pivot of planar-pose flips), or ``None``; ``info`` free facts for
    ``scene.json``.
    """

    quaternions: Array
    positions: Array
    points: Array
    colors: Array
    targets: Array | None
    info: dict[str, Any]


#: ``f(times (N,) seconds, rng, n_points) -> Motion``; must be smooth in time and use only
#: ``rng`` for randomness, drawing the same numbers whatever ``times`` is.
SceneFunction = Callable[[Array, np.random.Generator, int], Motion]

SCENES: dict[str, SceneFunction] = {}

def register_scene(name: str) -> Callable[[SceneFunction], SceneFunction]:
    """Decorator that adds a scene function to :data:`SCENES` under ``name``."""

    def deco(fn: SceneFunction) -> SceneFunction:
        SCENES[name] = fn
        return fn

    return deco


@dataclass(frozen=True, eq=False)
class Scene:
    """A ground-truth trajectory (with cameras) and the geometry it looks at."""

    name: str
    trajectory: Trajectory
    points: Array
    colors: Array
    targets: Array | None
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def cloud(self) -> PointCloud:
        """The geometry as a :class:`~camsmooth.io.points.PointCloud` (colours 0-255)."""
        return PointCloud(self.points, np.rint(np.clip(self.colors, 0, 1) * 255))


MAX_FRAMES = 10_000_000  # a scene's frames: about 2 GB of poses, images and COLMAP records


def random_generator(seed: int) -> np.random.Generator:
    """NumPy's generator for ``seed``, a whole number >= 0 (numpy raises its own ValueError on
    -1 and a TypeError on 1.5; here they are one line naming `seed`)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise CamsmoothError(f"`seed` must be a whole number >= 0, got {shown(seed)}")
    return np.random.default_rng(int(seed))


def scene_times(fps: float, frames: int | None = None, duration: float | None = None) -> Array:
    """Frame times ``i / fps`` in seconds: ``frames`` of them, or enough to span ``duration``.

    With neither given, 10 seconds. Giving both is an error.
    """
    if not (np.isfinite(fps) and fps > 0):
        raise CamsmoothError(f"fps must be a positive number, got {fps}")
    if frames is not None and duration is not None:
        raise CamsmoothError("give the length as frames or as duration, not both")
    if frames is None:
        duration = 10.0 if duration is None else float(duration)
        if not (np.isfinite(duration) and duration > 0):
            raise CamsmoothError(f"duration must be a positive number of seconds, got {duration}")
        frames = round(duration * fps) + 1 if duration * fps < MAX_FRAMES else float(duration * fps)
    if not frames <= MAX_FRAMES:  # before numpy is asked for 1e9 times (or inf of them)
        raise CamsmoothError(f"a scene of {shown(f'{frames:.3g}')} frames is more than {MAX_FRAMES:,}: "
                             "a shorter `duration`, a lower `fps` or fewer `frames`")
    if frames < 2:
        raise CamsmoothError(f"a scene needs at least 2 frames, got {frames}")
    return np.arange(frames, dtype=np.float64) / fps


def make_scene(
    name: str,
    *,
    fps: float = 30.0,
    frames: int | None = None,
    duration: float | None = None,
    seed: int = 0,
    camera: Camera | None = None,
    n_points: int = 20000,
) -> Scene:
    """Build the scene ``name`` at ``fps`` frames per second; deterministic in ``seed``.

    The trajectory's times start at 0 s; every pose carries ``camera`` (default
    :data:`SCENE_CAMERA`). Quaternions are lifted onto one hemisphere.

    Parameters
    ----------
    name : str
        A scene of :data:`SCENES` (``orbit``, ``flythrough``, ``handheld``, ``turntable``,
        ``gimbal``, ``tags``).
    fps : float, default 30.0
        Frames per second.
    frames : int, optional
        The number of frames (at least 2); or give ``duration``.
    duration : float, optional
        Seconds of motion (default 10 s when ``frames`` is not given either).
    seed : int, default 0
        The random draws of the scene (its motion's phases, its points).
    camera : Camera, optional
        The intrinsics of every pose; default :data:`SCENE_CAMERA`.
    n_points : int, default 20000
        Scene points to draw.

    Returns
    -------
    Scene
        The ground truth ``trajectory`` (world_from_cam, z up, metres; poses named
        ``frame_000000.png``, ...), the ``points`` ``(n_points, 3)`` with their ``colors``,
        the ``targets`` looked at, and ``params`` (what ``scene.json`` records).

    Raises
    ------
    CamsmoothError
        An unknown ``name``; both ``frames`` and ``duration``; fewer than 2 frames; a
        ``duration`` or ``n_points`` that is not positive.

    Examples
    --------
    >>> from camsmooth.synth import make_scene
    >>> scene = make_scene("orbit", duration=1.0, n_points=100)
    >>> scene.trajectory
    Trajectory(31 poses, t=[0, 1] s, cameras=yes)
    >>> scene.points.shape, scene.trajectory.names[0]
    ((100, 3), 'frame_000000.png')

    The same seed gives the same scene:

    >>> again = make_scene("orbit", duration=1.0, n_points=100)
    >>> bool((again.trajectory.positions == scene.trajectory.positions).all())
    True
    >>> make_scene("spiral")
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: unknown scene 'spiral'; available: flythrough, gimbal, ...
    """
    if name not in SCENES:
        raise CamsmoothError(f"unknown scene {name!r}; available: {', '.join(sorted(SCENES))}")
    if n_points < 1:
        raise CamsmoothError(f"n_points must be positive, got {n_points}")
    times = scene_times(fps, frames, duration)
    camera = camera or SCENE_CAMERA
    rng = random_generator(seed)
    m = SCENES[name](times, rng, int(n_points))
    q, _ = lift(qt.normalize(m.quaternions))
    params = {
        "scene": name,
        "fps": float(fps),
        "frames": len(times),
        "duration_s": float(times[-1]),
        "seed": int(seed),
        "n_points": len(m.points),
        "camera": camera.to_dict(),
        **m.info,
    }
    traj = Trajectory(
        times,
        q,
        m.positions,
        names=[f"frame_{i:06d}.png" for i in range(len(times))],
        cameras=camera,
        metadata={"source": f"synth:{name}", "seed": int(seed)},
    )
    return Scene(name, traj, m.points, m.colors, m.targets, params)
