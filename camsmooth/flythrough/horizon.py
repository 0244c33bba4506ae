"""Level the horizon: remove each camera's roll about its viewing direction.

Camera axes are OpenCV (x right, y down, z forward); poses are world_from_cam, so the
columns of ``R_wc`` are the camera axes in the world; quaternions are wxyz; angles are
radians unless a name says ``deg``. For a world ``up`` vector (unit), the levelled camera
keeps its viewing direction ``f = R_wc e_z`` and takes::

    x' = normalize(f x up)      (right, horizontal)
    y' = f x x'                 (down, in the vertical plane through f)
    z' = f

i.e. the rotation about ``f`` that makes the camera's x axis horizontal with y pointing
down (:func:`level_orientations`, frame by frame).

Near the poles
--------------
Where ``f`` is parallel to ``up`` the roll is undefined, and close to it the levelled camera
spins about the vertical as fast as ``f`` moves divided by its distance from the pole; a view
that passes over the top (straight up or down) comes out rolled by a half turn within a few
frames. So a path is levelled as a whole (:func:`level_path`, used by :func:`level_horizon`):

* frames farther than ``min_tilt + blend`` (:data:`POLE_TILT` + :data:`POLE_BLEND`, 5 + 10
  degrees) from straight up or down are levelled exactly, frame by frame, as above;
* each run of frames closer than that is a *stretch*: its roll correction (the turn about
  ``f`` applied to the input, :func:`roll_angles` with the sign changed) is carried across in
  time instead, linearly from the levelled frame before the stretch to the one after it, so
  the output follows the input's own motion there plus a steady roll. When the stretch comes
  within ``min_tilt`` of the pole (or passes it between two frames) the correction is
  undefined inside, and it goes the shorter way round (at most half a turn, which a view
  going over the top and on needs: it comes back upside down). A stretch that stays farther
  out is blended: a share ``1 - smoothstep((closest - min_tilt) / blend)`` is carried (along
  the frame-by-frame correction's own unwrapped change across the stretch), the rest
  levelled frame by frame, so the treatment fades in smoothly with how close it comes;
* a stretch at either end of the path carries the correction of its one levelled
  neighbour; when no frame is levelled (the whole path near vertical) there is nothing to
  carry and the roll is left as it is.

Every output keeps its input's viewing direction (only a turn about ``f`` is applied). A
fully carried stretch adds at most ``|turn| * dt / T`` to any frame-to-frame rotation
(triangle inequality; ``turn`` its change of correction, at most half a turn, ``T`` the time
between its levelled neighbours, ``dt`` the frame interval), so it has no flips: a view that
peeks over the top and comes back needs no turn at all and keeps the input's own motion.
Away from the stretches the result is exactly the frame-by-frame one.
:func:`level_horizon` warns once, naming the frames, when a stretch kept any visible roll.

The up vector, when not given, is estimated from the cameras' x axes, which stay horizontal
when a level camera pitches (see :func:`estimate_up`); nerfstudio's
``orientation_method="up"`` takes the mean of the up axes instead, which pitch biases.
Levelling is a smooth map of orientations away from
vertical views, so levelling samples of a smooth path keeps it smooth.
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.trajectory import Trajectory
from camsmooth.wording import count

__all__ = [
    "POLE_TILT",
    "POLE_BLEND",
    "estimate_up",
    "roll_angles",
    "pole_angles",
    "level_orientations",
    "Stretch",
    "LevelledPath",
    "level_path",
    "level_horizon",
]

#: Views closer than this to straight up or down (radians; 5 degrees) have no usable roll: a
#: stretch that comes this close carries its roll correction across in full.
POLE_TILT = math.radians(5.0)
#: Width of the soft zone beyond :data:`POLE_TILT` (radians; 10 degrees): frames within
#: ``POLE_TILT + POLE_BLEND`` (15 degrees) of vertical may be left not quite level.
POLE_BLEND = math.radians(10.0)

_EZ = np.array([0.0, 0.0, 1.0])
# level_horizon warns about the stretches that kept at least this much roll (radians), or
# whose frames are all within min_tilt of vertical (no roll to measure).
_WARN_ROLL = math.radians(0.1)


def estimate_up(quaternions: ArrayLike) -> NDArray[np.float64]:
    """World up from upright-ish cameras (world_from_cam, wxyz).

    People hold cameras level more than they hold them unpitched: a camera pitched up or
    down still has a horizontal x axis. So up is the direction most orthogonal to all the
    cameras' x axes (the eigenvector of ``mean(x x^T)`` with the smallest eigenvalue),
    signed to agree with the mean of their up axes (``-y``). When the x axes do not span the
    horizontal plane (the middle eigenvalue at most ``0.17**2``: an RMS angle error under
    about 10 degrees, e.g. all cameras facing one way), the mean up axis is projected onto
    the plane orthogonal to the dominant x direction instead. This is nerfstudio's
    ``orientation_method="vertical"`` (``camera_utils.auto_orient_and_center_poses``), with
    the same threshold. Raises when the mean up axis is shorter than 0.1 (e.g. a camera
    rolled through every angle).
    """
    R = rt.matrix_from_quat(np.asarray(quaternions, dtype=np.float64).reshape(-1, 4))
    if len(R) == 0:
        raise CamsmoothError("cannot estimate the up direction without cameras")
    m = -R[:, :, 1].mean(axis=0)
    n = float(np.linalg.norm(m))
    if n < 0.1:
        raise CamsmoothError(
            "cannot estimate the up direction: the cameras' up axes point every way "
            f"(mean length {n:.3f}); give it explicitly (`up` x,y,z)"
        )
    m = m / n
    x = R[:, :, 0]
    lam, vec = np.linalg.eigh(x.T @ x / len(x))  # ascending
    if lam[1] > 0.17**2:  # the x axes span a plane: its normal is up
        up = vec[:, 0]
    else:  # one horizontal direction only: the mean up, minus its part along it
        up = m - vec[:, 2] * (vec[:, 2] @ m)
        if np.linalg.norm(up) < 1e-9:
            up = m
    up = up / np.linalg.norm(up)
    return up if up @ m >= 0 else -up


def _unit_up(up: ArrayLike) -> NDArray[np.float64]:
    u = np.asarray(up, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(u))
    if not np.isfinite(u).all() or n == 0:
        raise CamsmoothError(f"up direction must be a finite non-zero vector, got {u.tolist()}")
    return u / n


def roll_angles(quaternions: ArrayLike, up: ArrayLike) -> NDArray[np.float64]:
    """Signed roll (radians) of each camera about its viewing direction relative to ``up``.

    Zero when the camera's x axis is horizontal and its y axis points down; positive when
    the camera is turned clockwise about +z (its view of the horizon turns anticlockwise).
    NaN where the viewing direction is vertical.
    """
    u = _unit_up(up)
    R = rt.matrix_from_quat(np.asarray(quaternions, dtype=np.float64).reshape(-1, 4))
    x, f = R[:, :, 0], R[:, :, 2]
    right = np.cross(f, u)
    s = np.linalg.norm(right, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        right = right / s[:, None]
    down = np.cross(f, right)
    # x = cos(r) right + sin(r) down  (rotation by r about f).
    ang = np.arctan2(np.sum(x * down, axis=1), np.sum(x * right, axis=1))
    return np.where(s > 1e-12, ang, np.nan)


def pole_angles(quaternions: ArrayLike, up: ArrayLike) -> NDArray[np.float64]:
    """Angle (radians, in ``[0, pi/2]``) between each camera's viewing direction (+z) and the
    nearer of ``up`` and ``-up``: 0 looking straight up or down, ``pi/2`` looking level."""
    u = _unit_up(up)
    f = rt.matrix_from_quat(np.asarray(quaternions, dtype=np.float64).reshape(-1, 4))[:, :, 2]
    return _pole_angle(f, u)


def _pole_angle(f: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    # atan2 of sine and cosine: accurate at the pole, where arccos of the cosine loses digits.
    return np.arctan2(np.linalg.norm(np.cross(f, u), axis=-1), np.abs(f @ u))


def _arc_pole_angle(f0: NDArray[np.float64], f1: NDArray[np.float64],
                    u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Closest approach (radians) of each short great-circle arc ``f0 -> f1`` to ``+-u``.

    A fast turn can carry the view over the pole between two frames that are both well away
    from it; the levelled roll still flips between them.
    """
    ends = np.minimum(_pole_angle(f0, u), _pole_angle(f1, u))
    n = np.cross(f0, f1)
    s = np.linalg.norm(n, axis=-1)
    ok = s > 1e-12
    n = n / np.where(ok, s, 1.0)[:, None]
    un = n @ u
    c = u[None, :] - un[:, None] * n  # nearest point of the arc's circle to up (-c: to down)
    a0 = np.sum(np.cross(f0, c) * n, axis=-1)
    a1 = np.sum(np.cross(c, f1) * n, axis=-1)
    inside = ok & (((a0 >= 0) & (a1 >= 0)) | ((a0 <= 0) & (a1 <= 0)))
    return np.where(inside, np.minimum(ends, np.arcsin(np.clip(np.abs(un), 0.0, 1.0))), ends)


def level_orientations(
    quaternions: ArrayLike, up: ArrayLike, *, min_tilt: float = math.radians(1.0)
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """``(levelled quaternions (N, 4), undefined (N,) bool)``; see the module notes.

    ``min_tilt`` (radians): views closer than this to vertical are left unchanged and
    flagged. The sign of each output quaternion follows its input (hemisphere kept).
    """
    u = _unit_up(up)
    q = np.asarray(quaternions, dtype=np.float64).reshape(-1, 4)
    R = rt.matrix_from_quat(q)
    f = R[:, :, 2]
    right = np.cross(f, u)
    s = np.linalg.norm(right, axis=1)  # sin of the angle between f and up
    undefined = s < math.sin(min_tilt)
    safe = np.where(undefined, 1.0, s)
    right = right / safe[:, None]
    down = np.cross(f, right)
    Rn = np.stack([right, down, f], axis=2)
    qn = rt.quat_from_matrix(Rn)
    qn = np.where(undefined[:, None], q / np.linalg.norm(q, axis=1, keepdims=True), qn)
    flip = np.sum(qn * q, axis=1) < 0
    qn[flip] *= -1.0
    return qn, undefined


class Stretch(NamedTuple):
    """A run of frames near vertical whose roll was not levelled exactly (see module notes).

    ``first``, ``last``: frame indices (inclusive). ``closest``: nearest approach of the view
    to straight up or down (radians), between frames included. ``carried``: share of the roll
    correction carried across in time (1: all of it; the rest is levelled frame by frame).
    ``anchors``: how many levelled neighbours it has (0: roll left as it is). ``turn``: the
    change of roll correction across it (radians). ``max_roll``: the largest roll (radians,
    :func:`roll_angles`) left on its frames at least ``min_tilt`` from vertical; NaN if none.
    """

    first: int
    last: int
    closest: float
    carried: float
    anchors: int
    turn: float
    max_roll: float


class LevelledPath(NamedTuple):
    """What :func:`level_path` returns.

    ``quaternions (N, 4)``: the levelled orientations (world_from_cam, wxyz, each on its
    input's hemisphere). ``exact (N,)``: levelled exactly, frame by frame. ``pole_angle
    (N,)``: :func:`pole_angles` of the input. ``stretches``: the relaxed runs, in order.
    """

    quaternions: NDArray[np.float64]
    exact: NDArray[np.bool_]
    pole_angle: NDArray[np.float64]
    stretches: tuple[Stretch, ...]


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(first, last)`` (inclusive) of each run of True in ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), (np.flatnonzero(d == -1) - 1).tolist()))


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def _wrap(a: float) -> float:
    """``a`` moved by whole turns into ``[-pi, pi)``."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def level_path(
    quaternions: ArrayLike,
    up: ArrayLike,
    times: ArrayLike | None = None,
    *,
    min_tilt: float = POLE_TILT,
    blend: float = POLE_BLEND,
) -> LevelledPath:
    """Level a path's orientations (world_from_cam, wxyz, in time order) relative to ``up``,
    keeping the roll continuous through views near straight up or down (module notes).

    ``times`` (seconds, increasing; default: the frame indices) time the carried correction.
    ``min_tilt`` and ``blend`` (radians): stretches are the runs of frames closer than
    ``min_tilt + blend`` to vertical; frames farther out come out exactly as
    :func:`level_orientations` gives them.
    """
    if not (min_tilt >= 0 and blend >= 0 and min_tilt + blend < math.pi / 2):
        raise CamsmoothError(f"level horizon: the pole zone needs 0 <= min_tilt, 0 <= blend and "
                             f"min_tilt + blend < 90 deg, got {math.degrees(min_tilt):g} and "
                             f"{math.degrees(blend):g} deg")
    u = _unit_up(up)
    q_in = np.asarray(quaternions, dtype=np.float64).reshape(-1, 4)
    q = qt.normalize(q_in)
    n = len(q)
    t = np.arange(n, dtype=np.float64) if times is None else np.asarray(times, np.float64).reshape(n)
    # Frame by frame from the arguments as given, so that levelled frames are bit for bit what
    # level_orientations (and level_horizon before the stretches) gives.
    out, _ = level_orientations(q_in, up, min_tilt=min_tilt)
    exact = np.ones(n, dtype=bool)
    f = rt.matrix_from_quat(q)[:, :, 2]
    pole = _pole_angle(f, u)
    between = _arc_pole_angle(f[:-1], f[1:], u)  # (n - 1,): over the pole between frames
    corr = -roll_angles(q, u)  # the frame-by-frame levelling is a turn by corr about +z
    stretches = []
    for first, last in _runs(pole < min_tilt + blend):
        a = first - 1 if first > 0 else None  # the levelled neighbours
        b = last + 1 if last + 1 < n else None
        closest = float(min(pole[first:last + 1].min(),
                            between[max(first - 1, 0):last + 1].min(initial=math.inf)))
        window = slice(first if a is None else a, (last if b is None else b) + 1)
        # Outside the core every frame has a roll, so the correction is continuous and is
        # unwrapped frame to frame; inside it jumps where the view crosses the pole.
        core = closest < min_tilt or not np.isfinite(corr[window]).all()
        carried = 1.0 if core or blend == 0 else 1.0 - _smoothstep((closest - min_tilt) / blend)
        span = slice(first, last + 1)
        turn, anchors = 0.0, (a is not None) + (b is not None)
        if anchors == 0:
            c = np.zeros(last - first + 1)  # nothing levelled to carry from
            carried = 1.0
        else:
            g = None if core else np.unwrap(corr[window])
            if a is not None and b is not None:
                ga = float(corr[a])
                gb = float(g[-1]) if g is not None else ga + _wrap(float(corr[b]) - ga)
                turn = gb - ga
                dt = t[b] - t[a]
                frac = (t[span] - t[a]) / dt if dt > 0 else (np.arange(first, last + 1) - a) / (b - a)
                c = ga + turn * frac
            else:
                k = a if a is not None else b
                if g is not None:  # put the unwrapped correction on the anchor's branch
                    g = g + (corr[k] - (g[0] if a is not None else g[-1]))
                c = np.full(last - first + 1, float(corr[k]))
            if carried < 1.0:
                gs = g[first - window.start:last + 1 - window.start]
                c = carried * c + (1.0 - carried) * gs
        qn = qt.multiply(q[span], rt.quat_from_axis_angle(_EZ, c))
        qn[np.sum(qn * q[span], axis=1) < 0] *= -1.0
        out[span] = qn
        exact[span] = False
        r = roll_angles(qn, u)[pole[span] >= min_tilt]
        max_roll = float(np.abs(r).max()) if len(r) else math.nan
        stretches.append(Stretch(first, last, closest, carried, anchors, turn, max_roll))
    return LevelledPath(out, exact, pole, tuple(stretches))


def level_horizon(
    traj: Trajectory,
    up: ArrayLike | None = None,
    *,
    min_tilt: float = POLE_TILT,
    blend: float = POLE_BLEND,
) -> Trajectory:
    """``traj`` with every camera's roll removed relative to ``up`` (estimated if ``None``).

    :func:`level_path` over the trajectory's times: frames farther than ``min_tilt + blend``
    (radians; 15 degrees by default) from straight up or down are exactly level, the
    stretches nearer to it keep their roll continuous, with one warning naming their frames.
    Positions, times, names and cameras are unchanged; ``metadata["level_horizon"]`` records
    the up vector used, the largest roll removed from an exactly levelled frame (degrees),
    how many views were within ``min_tilt`` of vertical (``undefined``), and the relaxed
    stretches (``relaxed``: ``[first, last]`` frame ranges) and their frame count. The
    warning leaves out stretches that kept less than 0.1 degree of roll.

    Parameters
    ----------
    traj : Trajectory
        The cameras (world_from_cam; camera x right, y down, z forward).
    up : array_like of float, shape (3,), optional
        The world's up direction (any length); ``None``: estimated from the cameras
        (:func:`estimate_up`).
    min_tilt : float, default ``radians(5)``
        Radians from straight up or down within which the horizon is undefined.
    blend : float, default ``radians(10)``
        Radians beyond ``min_tilt`` over which levelling fades in.

    Returns
    -------
    Trajectory
        ``traj`` with new quaternions and ``metadata["level_horizon"]``; everything else as
        it was.

    Raises
    ------
    CamsmoothError
        An ``up`` that is zero or not finite.

    Examples
    --------
    Cameras looking along world x (z up) with 10 degrees of roll about their optical axis:

    >>> import numpy as np
    >>> from camsmooth import Trajectory
    >>> from camsmooth.geometry.aim import look_at
    >>> from camsmooth.flythrough.horizon import level_horizon
    >>> t = np.arange(4) * 0.1
    >>> eye = np.stack([0 * t, t, 0 * t + 1.5], axis=1)
    >>> rolled = Trajectory(t, look_at(eye, eye + [5.0, 0, 0], np.radians(10.0)), eye)
    >>> level = level_horizon(rolled, up=[0, 0, 1])
    >>> round(level.metadata["level_horizon"]["max_roll_removed_deg"], 6)
    10.0

    Levelled, each camera's x axis is horizontal again (it points along world -y):

    >>> (level.rotation_matrices()[0].round(6) + 0.0).tolist()
    [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    >>> bool(np.array_equal(level.positions, rolled.positions))
    True
    """
    if len(traj) == 0:
        return traj
    u = estimate_up(traj.quaternions) if up is None else _unit_up(up)
    res = level_path(traj.quaternions, u, traj.times, min_tilt=min_tilt, blend=blend)
    roll = roll_angles(traj.quaternions, u)[res.exact]
    meta = dict(traj.metadata)
    meta["level_horizon"] = {
        "up": [float(v) for v in u],
        "up_estimated": up is None,
        "max_roll_removed_deg": float(np.degrees(np.abs(roll).max())) if len(roll) else 0.0,
        "undefined": int((res.pole_angle < min_tilt).sum()),
        "relaxed": [[s.first, s.last] for s in res.stretches],
        "relaxed_frames": int((~res.exact).sum()),
    }
    # A stretch that only just touches the zone keeps a sliver of roll nobody could see.
    shown = tuple(s for s in res.stretches if not s.max_roll < _WARN_ROLL)
    if shown:
        warnings.warn(_relaxed_message(shown, traj.times, min_tilt + blend), stacklevel=2)
    return traj.replace(quaternions=res.quaternions, metadata=meta)


def _relaxed_message(stretches: tuple[Stretch, ...], times: NDArray[np.float64], zone: float,
                     shown: int = 3) -> str:
    """One line naming the relaxed stretches (the first ``shown`` of them)."""
    parts = []
    for s in stretches[:shown]:
        frames = f"frame {s.first}" if s.first == s.last else f"frames {s.first}-{s.last}"
        when = (f"t={times[s.first]:.3f} s" if s.first == s.last
                else f"t={times[s.first]:.3f}-{times[s.last]:.3f} s")
        kept = "" if math.isnan(s.max_roll) else f", up to {math.degrees(s.max_roll):.1f} deg of roll kept"
        parts.append(f"{frames} ({when}, nearest {math.degrees(s.closest):.1f} deg{kept})")
    more = f" and {count(len(stretches) - shown, 'more stretch')}" if len(stretches) > shown else ""
    where = (f"the view comes within {math.degrees(zone):g} deg of straight up or down, where the "
             f"horizon is undefined, at {', '.join(parts)}{more}")
    if stretches[0].anchors == 0:
        what = "no frame is farther from vertical, so the roll was left as it is"
    else:
        what = "the roll correction was carried across smoothly there instead of levelled"
    return f"level horizon: {where}; {what}"
