"""PosePath: orientation and position curves on the same knots, sampled into trajectories.

A :class:`PosePath` is immutable: its curves, camera, clock and report are fixed when it
is made (``with_curves`` and ``with_report`` give new paths); what it caches (the fast
table, arc-length tables) is derived from those and never changes what it answers.
Times are seconds, rotations radians, positions in the keys' units (metres).

One module of about 550 lines, on purpose: :class:`PosePath` is the core object, and its
evaluators, fast table, arc length and sampling share its private state and caches, so the
class is kept whole; what stands alone lives beside it (:mod:`.retiming`, :mod:`.speed`,
:mod:`.arclength`, :mod:`.polyfast`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.curves.arclength import ArcLengthTable
from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.kinds import curve_name
from camsmooth.curves.polyfast import DEFAULT_TOL_RAD, PiecewisePolynomial, ToleranceNotReached, fit_pieces
from camsmooth.curves.retiming import Retiming
from camsmooth.curves.sbezier import LocatedEvaluator, SphericalBezier, check_range
from camsmooth.curves.segment_data import SegmentOrientations, SegmentVelocities
from camsmooth.curves.speed import PathSpeed
from camsmooth.errors import CamsmoothError
from camsmooth.geometry.quaternion import angle, angle_rows, conjugate, multiply
from camsmooth.timebase import TimeOrigin
from camsmooth.trajectory import Camera, Trajectory, check_times
from camsmooth.vocabulary import SPEED_MODES

Array = NDArray[np.float64]


class PathReport(Protocol):
    """What a path says about how it was made (``PosePath.report``).

    :func:`camsmooth.fit` puts a :class:`~camsmooth.fitting.reports.FitReport` there (keys,
    lift, smoothing, keyframes); the path itself only carries it. Declared here, by what
    every report offers, so that curves need nothing from the layers that fit them.
    """

    def summary_lines(self) -> list[str]:
        """The lines that say what was done, for a terminal."""
        ...

    def summary(self) -> str:
        ...

    def to_dict(self) -> dict[str, Any]:
        """The report in plain JSON types."""
        ...

# Building the polynomial table costs about as much as 150 to 750 exact evaluations per key
# segment (more pieces on fast-turning paths: 0.44 ms a segment on 5-40 deg steps); until a
# path has been asked for this many samples per segment in all, sampling evaluates De
# Casteljau directly (blocked: 0.6 us a pose, faster than scipy's RotationSpline), so a
# one-shot sample never pays for a table it does not use, and repeated sampling gets one.
TABLE_SAMPLES_PER_SEGMENT = 1024
EXACT_CHUNK = 1 << 14  # samples per exact evaluation: bounds De Casteljau's temporaries


class PosePath:
    """A smooth camera path: a :class:`SphericalBezier` for orientation (world_from_cam) and
    a :class:`HermiteCurve` for the camera centre, on the same key times (seconds).

    Evaluate it at any times inside ``[t_start, t_end]``; outside, a clear error unless
    ``clamp=True`` (which holds the end poses). :meth:`sample` returns a :class:`Trajectory`.
    ``report`` (a :class:`PathReport`: the frozen :class:`~camsmooth.fitting.reports.FitReport`
    of :func:`camsmooth.fit`, ``None`` for a path made by hand) records how the path was
    fitted: keys used, lift, smoothing, outliers.

    Two clocks (see :mod:`camsmooth.timebase`): the path is evaluated at times on its
    trajectory's clock (seconds from ``time_origin``, which samples carry on to writers);
    the curves themselves run on local times ``t - clock_offset`` that start near zero, so
    that a trajectory given in Unix seconds is fitted and sampled as accurately as one that
    starts at 0. ``clock_offset`` is the first key time when that round trip is exact, else 0.
    Both are given when the path is made (``fit`` passes the trajectory's).

    Immutable: every attribute is read-only.
    """

    def __init__(
        self,
        orientation: SphericalBezier,
        position: HermiteCurve,
        camera: Camera | None = None,
        report: PathReport | None = None,
        *,
        time_origin: TimeOrigin | None = None,
        clock_offset: float = 0.0,
    ) -> None:
        if not np.array_equal(np.asarray(orientation.times), np.asarray(position.times)):
            raise ValueError("orientation and position curves must share their knots")
        self._orientation = orientation
        self._position = position
        self._camera = camera
        self._report = report
        self._time_origin = time_origin or TimeOrigin()
        self._clock_offset = float(clock_offset)
        self._table: PiecewisePolynomial | None = None
        self._table_failed = False
        self._table_error: float | None = None  # the table's largest error (rad), once built
        self._dtable: PiecewisePolynomial | None = None
        self._finite: bool | None = None
        self._arc: dict[tuple[str, float], ArcLengthTable] = {}
        self._asked = 0  # samples asked of _poses so far: the table is built once they pay for it
        self._evaluator: LocatedEvaluator | None = None  # its O(keys) copies, made once asked for

    # -- basic facts --------------------------------------------------------------------

    @property
    def orientation_curve(self) -> SphericalBezier:
        """The orientation curve (world_from_cam), on the local clock."""
        return self._orientation

    @property
    def position_curve(self) -> HermiteCurve:
        """The camera-centre curve, on the local clock."""
        return self._position

    @property
    def camera(self) -> Camera | None:
        """The camera every sample carries (``None``: none)."""
        return self._camera

    @property
    def time_origin(self) -> TimeOrigin:
        """The absolute time of ``t = 0`` on the trajectory's clock; samples carry it on."""
        return self._time_origin

    @property
    def clock_offset(self) -> float:
        """Trajectory clock minus the curves' local clock (s)."""
        return self._clock_offset

    @property
    def report(self) -> PathReport | None:
        """How the path was fitted (:meth:`with_report` gives a copy with another)."""
        return self._report

    @property
    def fast_table_error(self) -> float | None:
        """The largest error of the fast-sampling table, in radians (positions count in units
        of the largest key coordinate), measured when it was built; ``None`` before that or
        when it could not meet its tolerance."""
        return self._table_error

    @property
    def knots(self) -> Array:
        """Key times on the trajectory's clock (seconds)."""
        return self._clock(np.asarray(self.orientation_curve.times))

    @property
    def t_start(self) -> float:
        return self.orientation_curve.t_start + self.clock_offset

    @property
    def t_end(self) -> float:
        return self.orientation_curve.t_end + self.clock_offset

    @property
    def duration(self) -> float:
        return self.orientation_curve.t_end - self.orientation_curve.t_start

    @property
    def keys(self) -> Trajectory:
        """The keys the path interpolates (lifted quaternions)."""
        return Trajectory(
            self.knots, self.orientation_curve.keys, self.position_curve.keys, cameras=self.camera,
            time_origin=self.time_origin,
        )

    def with_curves(self, orientation: SphericalBezier, position: HermiteCurve,
                    report: PathReport | None = None) -> PosePath:
        """A path with other curves (on the same local clock), camera and clock kept; the
        report too, unless ``report`` is given."""
        return PosePath(orientation, position, self.camera, self.report if report is None else report,
                        time_origin=self.time_origin, clock_offset=self.clock_offset)

    def with_report(self, report: PathReport | None) -> PosePath:
        """The same path (curves, camera, clock and what was cached from them) with ``report``."""
        return self._same_curves(report, self.time_origin, self.clock_offset)

    def with_clock(self, time_origin: TimeOrigin, clock_offset: float) -> PosePath:
        """The same curves, camera, report and caches (all on the curves' local clock),
        answering on another trajectory clock: ``time_origin`` and ``clock_offset``."""
        return self._same_curves(self.report, time_origin, clock_offset)

    def _same_curves(self, report: PathReport | None, time_origin: TimeOrigin,
                     clock_offset: float) -> PosePath:
        """A new path on these curves, with what was cached from them."""
        out = PosePath(self.orientation_curve, self.position_curve, self.camera, report,
                       time_origin=time_origin, clock_offset=clock_offset)
        out._table, out._table_failed, out._table_error = self._table, self._table_failed, self._table_error
        out._dtable, out._finite, out._arc = self._dtable, self._finite, dict(self._arc)
        out._asked, out._evaluator = self._asked, self._evaluator
        return out

    def _local(self, t: ArrayLike) -> Array:
        """Times on the trajectory's clock -> the curves' local times."""
        t = np.asarray(t, dtype=np.float64)
        return t - self.clock_offset if self.clock_offset else t

    def _clock(self, t: Array) -> Array:
        return t + self.clock_offset if self.clock_offset else t

    def __repr__(self) -> str:
        """The curve (``bezier`` or ``c2``), end condition, position tangents, keys and span."""
        return (
            f"PosePath(curve={curve_name(self.orientation_curve)!r}, end={self.orientation_curve.end!r}, "
            f"positions={self.position_curve.kind!r}, {len(self.knots)} keys, "
            f"t=[{self.t_start:.6g}, {self.t_end:.6g}] s)"
        )

    # -- evaluation ---------------------------------------------------------------------

    def _at(self, quantity: Callable[[Array, bool], Array], t: ArrayLike, clamp: bool) -> Array:
        """``quantity`` (a method of one of the curves, on local times) at times ``t`` on the
        trajectory's clock: the one evaluator behind the methods below."""
        return quantity(self._local(t), clamp)

    def orientation(self, t: ArrayLike, clamp: bool = False, exact: bool = True) -> Array:
        """Unit quaternions ``(M, 4)`` (world_from_cam) at times ``t``; ``exact=False`` from
        the polynomial table."""
        if exact:
            return self._at(self.orientation_curve.evaluate, t, clamp)
        return self.evaluate_fast(t, clamp)[:, :4]

    def position(self, t: ArrayLike, clamp: bool = False) -> Array:
        """Camera centres ``(M, 3)`` at times ``t``."""
        return self._at(self.position_curve.evaluate, t, clamp)

    def angular_velocity(self, t: ArrayLike, clamp: bool = False) -> Array:
        """World-frame angular velocity ``(M, 3)`` (rad/s), exact."""
        return self._at(self.orientation_curve.angular_velocity, t, clamp)

    def angular_acceleration(self, t: ArrayLike, clamp: bool = False) -> Array:
        """World-frame angular acceleration ``(M, 3)`` (rad/s^2), exact."""
        return self._at(self.orientation_curve.angular_acceleration, t, clamp)

    def angular_jerk(self, t: ArrayLike, clamp: bool = False) -> Array:
        """World-frame angular jerk ``(M, 3)`` (rad/s^3), exact."""
        return self._at(self.orientation_curve.angular_jerk, t, clamp)

    def velocity(self, t: ArrayLike, clamp: bool = False) -> Array:
        """Camera-centre velocity ``(M, 3)`` (m/s)."""
        return self._at(self.position_curve.velocity, t, clamp)

    def acceleration(self, t: ArrayLike, clamp: bool = False) -> Array:
        """Camera-centre acceleration ``(M, 3)`` (m/s^2)."""
        return self._at(self.position_curve.acceleration, t, clamp)

    def jerk(self, t: ArrayLike, clamp: bool = False) -> Array:
        """Camera-centre jerk ``(M, 3)`` (m/s^3)."""
        return self._at(self.position_curve.jerk, t, clamp)

    def fast_table(self, tol_rad: float = DEFAULT_TOL_RAD) -> PiecewisePolynomial | None:
        """The polynomial table behind fast sampling (built once, then cached); ``None``
        when it cannot meet ``tol_rad`` within its size limits (then sampling is exact)."""
        if self._table is None and not self._table_failed:

            def exact(t: Array) -> Array:
                return np.concatenate(
                    [self.orientation_curve.evaluate(t, True), self.position_curve.evaluate(t, True)],
                    axis=1,
                )

            scale = max(1.0, float(np.abs(self.position_curve.keys).max()))

            def err(a: Array, e: Array) -> Array:
                rot = angle(a[:, :4], e[:, :4])
                return np.maximum(rot, np.abs(a[:, 4:] - e[:, 4:]).max(axis=1) / scale)

            try:
                self._table, worst = fit_pieces(np.asarray(self.orientation_curve.times), exact,
                                                tol=tol_rad, error=err, normalize=slice(0, 4))
            except ToleranceNotReached as exc:
                self._table_failed = True
                warnings.warn(f"fast sampling: {exc}; evaluating the curve exactly instead (slower, "
                              "same poses)", stacklevel=3)
                return None
            self._table_error = float(worst)
        return self._table

    def evaluate_fast(self, t: ArrayLike, clamp: bool = False) -> Array:
        """``(M, 7)``: quaternion and position, from the polynomial table (error < 1e-10 rad)."""
        return self._evaluate_fast_local(self._local(t).reshape(-1), clamp)

    def _evaluate_fast_local(self, t: Array, clamp: bool = False) -> Array:
        check_range(t, self.orientation_curve.t_start, self.orientation_curve.t_end, clamp)
        out = np.empty((len(t), 7))
        table = self.fast_table()
        if table is None:
            self._exact_into(t, out[:, :4], out[:, 4:])
        else:
            table.evaluate_into(t, out, clamp=True)
        return out

    def _poses(self, t: Array, exact: bool) -> tuple[Array, Array]:
        """New contiguous quaternions ``(M, 4)`` and positions ``(M, 3)`` at local times ``t``
        (held at the ends): from the polynomial table once the samples asked of this path
        (this call's included) pay for building it, else by De Casteljau directly."""
        q, p = np.empty((len(t), 4)), np.empty((len(t), 3))
        self._asked += len(t)
        few = self._asked < TABLE_SAMPLES_PER_SEGMENT * (len(self.orientation_curve) - 1)
        table = None if exact or (few and self._table is None) else self.fast_table()
        if table is None:
            self._exact_into(t, q, p)
        else:
            table.evaluate_into(t, q, p, clamp=True)
        return q, p

    def _exact_into(self, t: Array, q: Array, p: Array) -> None:
        """Exact orientations into ``q`` and positions into ``p`` at local times ``t``, held
        at the ends, a chunk at a time."""
        oc = self.orientation_curve
        # The blocked evaluator gives the same values about twice as fast, once its O(keys)
        # copies are made: worth it unless the samples are few against the keys.
        blocked = self._located() if 4 * len(t) >= len(oc) or self._evaluator is not None else None
        for a in range(0, len(t), EXACT_CHUNK):
            b = min(a + EXACT_CHUNK, len(t))
            if blocked is None:
                q[a:b] = oc.evaluate(t[a:b], clamp=True)
                p[a:b] = self.position_curve.evaluate(t[a:b], clamp=True)
            else:  # the curves share their knots: the samples are located once
                located = oc.locate(t[a:b], clamp=True)
                blocked(*located, out=q[a:b])
                p[a:b] = self.position_curve.evaluate_located(*located)

    def _sampled(self, times: Array, q: Array, p: Array, meta: dict[str, Any], origin: TimeOrigin | None,
                 copy: bool) -> Trajectory:
        """The samples as a :class:`Trajectory`, without checking or copying again what this
        path computed. ``copy``: ``times`` may be the caller's array. The times are still
        checked (they may be the caller's, or a linspace too fine for float64); a path with
        non-finite coefficients goes through the checking constructor, which reports them."""
        times = np.array(times, dtype=np.float64) if copy else times
        check_times(times)
        if self._finite is None:
            oc, pc = self.orientation_curve, self.position_curve
            self._finite = all(bool(np.isfinite(np.asarray(x)).all())
                               for x in (oc.keys, oc.a, oc.b, pc.coefficients))
        if not self._finite:
            return Trajectory(times, q, p, cameras=self.camera, metadata=meta, time_origin=origin)
        return Trajectory._trusted(times, q, p, camera=self.camera, metadata=meta, time_origin=origin)

    # -- arc length ---------------------------------------------------------------------

    def _angular_speed_fast_local(self, t: Array) -> Array:
        """``|omega|`` (rad/s) at path-local times from the polynomial table:
        ``2 |vec(P' P*)| / |P|^2``; agrees with the exact jets to about 1e-8 relative, at a
        hundred times the speed (what the arc-length tables integrate; users ask
        :meth:`speed`)."""
        t = np.clip(t, self.orientation_curve.t_start, self.orientation_curve.t_end)
        table = self.fast_table()
        if table is None:
            return np.linalg.norm(self.orientation_curve.angular_velocity(t, True), axis=1)
        if self._dtable is None:
            self._dtable = table.derivative()
        P = table.raw(t)[:, :4]
        D = self._dtable(t)[:, :4]
        w = multiply(D, conjugate(P))[:, 1:]
        return 2.0 * np.linalg.norm(w, axis=1) / np.einsum("ij,ij->i", P, P)

    def speed(
        self,
        t: ArrayLike,
        mode: str = "both",
        length_scale: float | None = None,
        exact: bool = False,
    ) -> Array:
        """Speed along the path: rad/s (rotation), m/s (position) or combined (m/s).

        ``exact=False`` takes the angular speed from the polynomial table (relative error
        about 1e-8); ``exact=True`` from the exact jets.
        """
        return self._speed_local(self._local(t), mode, length_scale, exact)

    def _speed_local(self, t: Array, mode: str, length_scale: float | None, exact: bool = False) -> Array:
        if mode not in SPEED_MODES:
            raise CamsmoothError(f"unknown speed mode {mode!r}; choose one of {', '.join(SPEED_MODES)}")
        ocurve, pcurve = self.orientation_curve, self.position_curve

        def angular() -> Array:
            if exact:
                return np.linalg.norm(ocurve.angular_velocity(t, clamp=True), axis=1)
            return self._angular_speed_fast_local(t.reshape(-1))

        if mode == "rotation":
            return angular()
        v = np.linalg.norm(pcurve.velocity(t, clamp=True), axis=1)
        if mode == "position":
            return v
        L = self.length_scale() if length_scale is None else float(length_scale)
        return np.sqrt(v * v + (L * angular()) ** 2)

    def length_scale(self) -> float:
        """Metres per radian that weighs rotation like translation in ``both`` mode.

        The ratio of the path's translation length to its rotation length (keys' chords), so
        both contribute equally; 1.0 when either is zero.
        """
        q = np.ascontiguousarray(np.asarray(self.orientation_curve.keys, dtype=np.float64).T)  # rows
        p = np.asarray(self.position_curve.keys)
        lp = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        lr = float(angle_rows(q[:, 1:], q[:, :-1]).sum())
        return lp / lr if lp > 0 and lr > 0 else 1.0

    def _located(self) -> LocatedEvaluator:
        """The orientation curve's blocked evaluator (its component-first copies made once)."""
        if self._evaluator is None:
            oc = self.orientation_curve
            self._evaluator = LocatedEvaluator(oc.keys, oc.a, oc.b)
        return self._evaluator

    def arc_length(self, mode: str = "both", length_scale: float | None = None) -> ArcLengthTable:
        """The arc-length table of ``mode``, on the curves' local clock (``t - clock_offset``)."""
        key = (mode, -1.0 if length_scale is None else float(length_scale))
        if key not in self._arc:
            ocurve, pcurve = self.orientation_curve, self.position_curve
            L = self.length_scale() if length_scale is None and mode == "both" else length_scale

            def orientation(t: Array) -> Array:  # the exact curve, by the blocked evaluator
                return self._located()(*ocurve.locate(t, True))

            # what the curves give per segment without evaluating them (see PathSpeed)
            segments = None if mode == "position" else SegmentOrientations(ocurve)
            velocities = None if mode == "rotation" else SegmentVelocities(pcurve)
            speed = PathSpeed(mode, np.asarray(ocurve.times), orientation,
                              lambda t: pcurve.velocity(t, clamp=True), 1.0 if L is None else L,
                              segments=segments, velocities=velocities)
            self._arc[key] = ArcLengthTable(np.asarray(ocurve.times), speed)
        return self._arc[key]

    # -- sampling -----------------------------------------------------------------------

    def sample(
        self,
        times: ArrayLike | None = None,
        *,
        n: int | None = None,
        fps: float | None = None,
        duration: float | None = None,
        constant_speed: str | None = None,
        length_scale: float | None = None,
        ease: float = 0.0,
        clamp: bool = False,
        exact: bool = False,
    ) -> Trajectory:
        """Sample the path into a :class:`Trajectory`.

        Which times: ``times`` (seconds on the path's clock), or ``n`` frames evenly from
        ``t_start`` to ``t_end`` (both included), or every ``1/fps`` seconds from
        ``t_start``; with none of them, the key times. With ``duration`` (seconds) the output
        clock runs from 0 to ``duration`` instead, mapped onto the whole path (``n`` or
        ``fps`` then count frames of that clock).

        ``constant_speed`` (``rotation``, ``position`` or ``both``, with ``length_scale`` in
        metres per radian for ``both``) re-times the path so that equal output steps cover
        equal arc length; ``ease`` (fraction of the duration at each end, up to 0.5) ramps
        the speed up from and down to rest. ``exact=True`` evaluates De Casteljau directly
        instead of the polynomial table (same result within 1e-10 rad); so does sampling
        until the path has been asked for ``TABLE_SAMPLES_PER_SEGMENT`` (1024) samples per
        key segment in all, where building the table would cost more than it saves (a
        one-shot sample is then no slower than scipy's ``RotationSpline``).

        Parameters
        ----------
        times : array_like of float, optional
            Sample times (seconds on the path's clock, within ``[t_start, t_end]``).
        n : int, optional
            Frames evenly over the path (or over ``duration``), both ends included.
        fps : float, optional
            Frames per second, from the path's start (or from 0 with ``duration``).
        duration : float, optional
            Seconds of the output clock, which then runs from 0 over the whole path.
        constant_speed : {"rotation", "position", "both"}, optional
            Re-time for equal arc length per output step; ``None``: the speed as fitted.
        length_scale : float, optional
            Metres per radian weighing rotation against translation for ``both``; default
            :meth:`length_scale`.
        ease : float, default 0.0
            Fraction of the output clock (0 to 0.5) at each end spent speeding up from rest
            and slowing down to it.
        clamp : bool, default False
            Hold the end poses for ``times`` outside the path instead of refusing them.
        exact : bool, default False
            Evaluate De Casteljau directly instead of the polynomial table.

        Returns
        -------
        Trajectory
            The sampled poses with the path's camera; on the path's clock (its
            ``time_origin``), or with ``duration`` on the output clock from 0 s.

        Raises
        ------
        CamsmoothError
            More than one of ``times``, ``n`` and ``fps``; a ``duration`` or ``fps`` that
            is not positive; ``times`` outside the path without ``clamp``; a path that does
            not move in the ``constant_speed`` mode.

        Examples
        --------
        A camera accelerating along x (``x = t**2`` metres at the keys, no rotation):

        >>> import numpy as np
        >>> import camsmooth
        >>> t = np.linspace(0.0, 2.0, 5)
        >>> q = np.tile([1.0, 0.0, 0.0, 0.0], (5, 1))
        >>> p = np.stack([t**2, 0 * t, 0 * t], axis=1)
        >>> path = camsmooth.fit(camsmooth.Trajectory(t, q, p))
        >>> frames = path.sample(n=5)
        >>> frames.times.tolist()
        [0.0, 0.5, 1.0, 1.5, 2.0]
        >>> frames.positions[:, 0].round(6).tolist()
        [0.0, 0.25, 1.0, 2.25, 4.0]

        At constant speed the same five frames are evenly spaced along the 4 m:

        >>> frames = path.sample(n=5, constant_speed="position")
        >>> frames.positions[:, 0].round(6).tolist()
        [0.0, 1.0, 2.0, 3.0, 4.0]

        A 4 s output clock at 2 frames per second, as a fly-through is written:

        >>> video = path.sample(fps=2, duration=4.0, constant_speed="position")
        >>> len(video), video.times[-1].item()
        (9, 4.0)
        >>> path.sample([2.5])
        Traceback (most recent call last):
        ...
        camsmooth.errors.CamsmoothError: time 2.5 s is outside the path [0, 2] s (pass clamp=True ...)
        >>> path.sample([2.5], clamp=True).positions[0, 0].round(6).item()
        4.0
        """
        given = sum(x is not None for x in (times, n, fps))
        if given > 1:
            raise CamsmoothError("give at most one of times, n and fps")
        span = self.duration if duration is None else float(duration)
        if duration is not None and not (np.isfinite(span) and span > 0):
            raise CamsmoothError(f"duration must be a positive number of seconds, got {duration}")
        # Everything below runs on local times (the curves' clock); the output times are
        # the given ones, or local times moved back to the trajectory's clock.
        lo = self.orientation_curve.t_start
        out_t, given_t = self._output_times(times, n, fps, duration, span)
        # Which path time each output time maps to (only when re-timing: otherwise the path
        # time is the output time). The re-timing counts output time from the output's start.
        if duration is not None:
            check_range(out_t, 0.0, span, clamp)
        elif times is not None:
            check_range(given_t, self.t_start, self.t_end, clamp)
        timing = self.retiming(duration=duration, constant_speed=constant_speed, length_scale=length_scale,
                               ease=ease)
        if timing.identity:
            path_t = out_t
        else:
            path_t = timing.path_time(out_t if duration is not None else out_t - lo)
        q, p = self._poses(path_t, exact)
        meta = {"source": "camsmooth path", "end": self.orientation_curve.end}
        if constant_speed is not None:
            meta["constant_speed"] = constant_speed
        if duration is not None:  # a new clock, from 0 to duration
            return self._sampled(out_t, q, p, meta, None, copy=times is not None)
        clock_t = given_t if times is not None else self._clock(out_t)
        return self._sampled(clock_t, q, p, meta, self.time_origin, copy=times is not None)

    def _output_times(self, times: ArrayLike | None, n: int | None, fps: float | None,
                      duration: float | None, span: float) -> tuple[Array, Array | None]:
        """The output times of :meth:`sample`, checked: on the curves' local clock, or with
        ``duration`` on the output's own (0 to ``span``); and ``times`` as an array (``None``
        when not given)."""
        lo = self.orientation_curve.t_start
        given_t = None
        origin = lo if duration is None else 0.0
        if times is not None:
            given_t = np.asarray(times, dtype=np.float64).reshape(-1)
            out_t = given_t if duration is not None else self._local(given_t)
        elif n is not None:
            if int(n) < 1:
                raise CamsmoothError(f"the number of frames must be at least 1, got {n}")
            _check_count(int(n))
            out_t = origin + np.linspace(0.0, span, int(n)) if n > 1 else np.array([origin])
        elif fps is not None:
            if not (np.isfinite(fps) and fps > 0):
                raise CamsmoothError(f"fps must be positive, got {fps}")
            frames = span * fps
            _check_count(frames + 1 if np.isfinite(frames) else float("inf"))
            count = int(np.floor(frames * (1 + 1e-12))) + 1
            out_t = origin + np.arange(count) / fps
        else:
            out_t = (np.asarray(self.orientation_curve.times).copy() if duration is None
                     else np.linspace(0.0, span, len(self.knots)))
        if len(out_t) == 0:
            raise CamsmoothError("no sample times")
        return out_t, given_t

    def retiming(
        self,
        *,
        duration: float | None = None,
        constant_speed: str | None = None,
        length_scale: float | None = None,
        ease: float = 0.0,
    ) -> Retiming:
        """How the output clock of :meth:`sample` with these options runs along this path.

        See :class:`~camsmooth.curves.retiming.Retiming`: ``duration`` (seconds; ``None``:
        the path's own clock), ``constant_speed`` with ``length_scale``, ``ease``.

        Parameters
        ----------
        duration : float, optional
            Seconds of the output clock; ``None``: the path's own clock.
        constant_speed : {"rotation", "position", "both"}, optional
            Equal arc length per output step; ``None``: the speed as fitted.
        length_scale : float, optional
            Metres per radian for ``both``; default :meth:`length_scale`.
        ease : float, default 0.0
            Fraction of the output clock (0 to 0.5) at each end spent speeding up from rest
            and slowing down to it.

        Returns
        -------
        Retiming
            Maps output time (seconds from the output's start) to path time (the curves'
            local clock, seconds, ``t - clock_offset``) with :meth:`Retiming.path_time`, and
            back with :meth:`Retiming.output_time`.

        Raises
        ------
        CamsmoothError
            A ``duration`` that is not positive; a path that does not move in the
            ``constant_speed`` mode.

        Examples
        --------
        A path moving ``x = t**2`` metres: at constant speed over a 4 s output, the camera
        is at ``x`` metres after ``x`` seconds, at path time ``sqrt(x)``:

        >>> import numpy as np
        >>> import camsmooth
        >>> t = np.linspace(0.0, 2.0, 5)
        >>> q = np.tile([1.0, 0.0, 0.0, 0.0], (5, 1))
        >>> p = np.stack([t**2, 0 * t, 0 * t], axis=1)
        >>> path = camsmooth.fit(camsmooth.Trajectory(t, q, p))
        >>> timing = path.retiming(duration=4.0, constant_speed="position")
        >>> timing.path_time([0.0, 1.0, 2.0]).round(6).tolist()
        [0.0, 1.0, 1.414214]
        >>> timing.output_time([0.0, 1.0]).round(6).tolist()
        [0.0, 1.0]

        Without options the output runs on the path's own clock:

        >>> path.retiming().identity
        True
        """
        if duration is not None:
            duration = float(duration)
            if not (np.isfinite(duration) and duration > 0):
                raise CamsmoothError(f"duration must be a positive number of seconds, got {duration}")
        table = None
        if constant_speed is not None:
            table = self.arc_length(constant_speed, length_scale)
            if table.length <= 0:
                raise CamsmoothError(
                    f"the path does not move in {constant_speed}: constant speed is undefined"
                )
        return Retiming(self.orientation_curve.t_start, self.duration, duration, ease, table)

    def retimed_keys(self, timing: Retiming, keys: Trajectory | None = None) -> Trajectory:
        """The key poses at the times the output re-timed by ``timing`` passes them (seconds
        on the output clock: from 0 with a duration, else on the path's clock).

        ``keys``: one pose per knot, by default this path sampled at its knots (give what a
        later step made of those samples, a levelled horizon say, to keep it). A key the
        output passes at the same instant as the one before (a rest under constant speed) is
        left out.
        """
        keys = self.sample(np.asarray(self.knots, dtype=np.float64)) if keys is None else keys
        if timing.identity:
            return keys
        elapsed = timing.output_time(np.asarray(self.orientation_curve.times, dtype=np.float64))
        t = elapsed if timing.duration is not None else self.t_start + elapsed
        keep = np.flatnonzero(np.diff(t, prepend=-np.inf) > 0)
        return keys.select(keep).replace(times=t[keep])


# About 2 GB of samples and temporaries (200 bytes a frame): beyond it, refuse up front. The
# same 10 million as a synthetic scene's frames; 5e7 frames (10 GB) failed in numpy instead.
MAX_SAMPLES = 10_000_000


def _check_count(count: float) -> None:
    """Refuse, before allocating, a sample count that would not fit in memory."""
    try:
        count = float(count)
    except OverflowError:  # an int of 30 digits is past float64 too
        count = float("inf")
    if not count <= MAX_SAMPLES:
        gb = 200.0 * count / 1e9 if np.isfinite(count) else float("inf")
        raise CamsmoothError(
            f"{count:.3g} frames would need about {gb:.3g} GB; ask for at most {MAX_SAMPLES:,} "
            "(fewer `n`, a lower `fps` or a shorter `duration`)"
        )
