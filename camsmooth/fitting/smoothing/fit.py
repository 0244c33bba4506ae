"""``smooth_fit``: screening, the robust start, levels, the no-harm checks, final fits, report."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from camsmooth.curves.gaps import gap_segments
from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.kinds import DEFAULT_TANGENTS, orientation_curve
from camsmooth.curves.path import PosePath
from camsmooth.errors import CamsmoothError
from camsmooth.fitting.outliers import NeighbourTest, test_positions, test_rotations
from camsmooth.fitting.reports import FitReport, NoHarmCheck, RelaxReport, SmoothingReport, frozen_array
from camsmooth.fitting.smoothing import no_harm
from camsmooth.fitting.smoothing.levels import (
    as_level,
    level_by_discrepancy,
    pick_tau,
    refine_grid,
    relaxed_fit,
)
from camsmooth.fitting.smoothing.parts import POSITION, ROTATION, PartModel
from camsmooth.fitting.smoothing.robust import INCONSISTENT_DEG, running_median
from camsmooth.fitting.smoothing.screening import (
    BridgedData,
    bridged_data,
    choose_alternatives,
    reject_missed,
    report_rejections,
)
from camsmooth.fitting.smoothing.smoother import AUTO_GRID, CrossValidation, FitResult, Smoother, frame_knots
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import lift
from camsmooth.trajectory import Camera, Trajectory
from camsmooth.vocabulary import (
    GAP_MODES,
    SMOOTH_FRAMES,
    Curve,
    EndCondition,
    GapMode,
    Part,
    PositionTangents,
    SmoothEnd,
    SmoothFrame,
)

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]

DEFAULT_KNOT_STEP = 1  # a knot on every frame: level 0 interpolates them, a held-back part is its input
START_LEVEL = 0.5  # level (s) of the pilot fits when the level is to be chosen
DEFAULT_TOLERANCE = (0.1, 0.005)  # keys="auto" without a tolerance: degrees, metres


@dataclass(frozen=True)
class SmoothOptions:
    """The options of :func:`smooth_fit`, checked.

    ``fixed``: the level (s) of both parts, ``None`` for ``"auto"``; ``rotation_level`` and
    ``position_level`` override it per part. Knots on every ``knot_step``-th frame
    (``knot_step_fixed`` when the caller chose it). ``tolerance`` (deg, m): thin the keys to
    it (``keys="auto"``), else ``None``. ``gaps``: ``split`` (each side of a long gap is
    smoothed on its own, the path crosses on the geodesic) or ``bridge`` (one fit across).
    """

    end: SmoothEnd
    fixed: float | None
    rotation_level: float | None
    position_level: float | None
    knot_step: int
    knot_step_fixed: bool
    tolerance: tuple[float, float] | None
    position_frame: SmoothFrame
    gaps: GapMode = "split"

    @classmethod
    def parse(cls, *, level: float | str, keys: Any, end: str, position: str, knot_step: int | None,
              rotation_level: float | None, position_level: float | None,
              tolerance: tuple[float, float] | None, position_frame: str,
              gaps: str = "split") -> SmoothOptions:
        if end == "closed":
            raise CamsmoothError("smoothing supports end='natural' or 'clamped', not 'closed'")
        if position not in ("bessel", "spline"):
            raise CamsmoothError(
                f"smoothing fits Bessel-tangent positions; position={position!r} applies to interpolation"
            )
        step = DEFAULT_KNOT_STEP if knot_step is None else int(knot_step)
        every = False
        if isinstance(keys, str) and keys.startswith("every:"):
            every = True
            try:
                step = int(keys.split(":", 1)[1])
            except ValueError:
                raise CamsmoothError(f"keys {keys!r}: expected every:K with an integer K") from None
        elif isinstance(keys, str) and keys == "auto":
            tolerance = DEFAULT_TOLERANCE if tolerance is None else tolerance
        elif not (isinstance(keys, str) and keys == "all"):
            raise CamsmoothError("with smoothing, keys must be 'all', 'every:K' or 'auto'")
        if step < 1:
            raise CamsmoothError("the knot step must be at least 1 frame")
        if gaps not in GAP_MODES:
            raise CamsmoothError(f"gaps must be one of {', '.join(GAP_MODES)}, got {gaps!r}")
        for name, own in (("rotation_level", rotation_level), ("position_level", position_level)):
            if own is not None:
                as_level(own, name)
        if position_frame not in SMOOTH_FRAMES:
            raise CamsmoothError(f"position_frame must be 'world' or 'camera', got {position_frame!r}")
        return cls(
            end=cast(SmoothEnd, end),
            fixed=None if level == "auto" else as_level(level),
            rotation_level=rotation_level,
            position_level=position_level,
            knot_step=step,
            knot_step_fixed=knot_step is not None or every,
            tolerance=tolerance if isinstance(keys, str) and keys == "auto" else None,
            position_frame=cast(SmoothFrame, position_frame),
            gaps=cast(GapMode, gaps),
        )

    def given(self, part: Part) -> float | None:
        """The level (s) the caller gave ``part``; ``None``: chosen by cross-validation."""
        own = self.rotation_level if part == "rotation" else self.position_level
        return own if own is not None else self.fixed

    def auto(self, part: Part) -> bool:
        return self.given(part) is None

    def start(self, part: Part) -> float:
        """The level (s) of ``part``'s pilot fit: the given one, else ``START_LEVEL``."""
        given = self.given(part)
        return START_LEVEL if given is None else given

    def alternatives_level(self, part: Part) -> float:
        """The level (s) alternatives are chosen at (a given level of 0 counts as none)."""
        own = self.rotation_level if part == "rotation" else self.position_level
        return own or self.fixed or START_LEVEL


@dataclass(frozen=True, eq=False)
class Screening:
    """The input frames as the fits see them, with the neighbour tests' verdicts: lifted
    quaternions ``q``, positions ``p`` (in the smoothed frame), each frame's chosen candidate
    (``swapped``: the alternative), ``outlier`` frames, and the tests themselves."""

    t: Array
    q: Array
    p: Array
    dt: float
    rot_test: NeighbourTest
    pos_test: NeighbourTest
    outlier: NDArray[np.bool_]
    swapped: NDArray[np.bool_]
    gaps: IntArray  # steps (frame i to i + 1) the fit is split at

    @property
    def tests(self) -> tuple[NeighbourTest, NeighbourTest]:
        return self.rot_test, self.pos_test

    @property
    def frames(self) -> tuple[Array, Array, Array, float]:
        return self.t, self.q, self.p, self.dt


@dataclass(frozen=True, eq=False)
class FitState:
    """Where the robust loop stands: the outliers so far, the data they leave (bridged), the
    smoother on those data, and its latest rotation and position fits."""

    outlier: NDArray[np.bool_]
    data: BridgedData
    sm: Smoother
    rot: FitResult
    pos: FitResult


def _screen(traj: Trajectory, alternatives: Trajectory | None, t: Array, q: Array, p: Array,
            opts: SmoothOptions, gaps: IntArray, centre: Array) -> Screening:
    """Outliers: each frame against its neighbours alone (:mod:`camsmooth.fitting.outliers`),
    before any fit, so that fast turns, stops and the ends are not mistaken for bad frames;
    with ``alternatives``, each frame's candidate first."""
    dt = float(np.median(np.diff(t)))
    rot_test, pos_test = test_rotations(t, q), test_positions(t, p)
    outlier = rot_test.outlier | pos_test.outlier
    swapped = np.zeros(len(t), bool)
    if alternatives is not None:
        idx, breaks = frame_knots(t, max(opts.knot_step, 2), gaps)
        q, p, swapped = choose_alternatives(traj, alternatives, t, q, p, outlier, t[idx],
                                            opts.end, opts.position_frame == "camera",
                                            opts.alternatives_level("rotation"),
                                            opts.alternatives_level("position"), breaks, centre)
        rot_test, pos_test = test_rotations(t, q), test_positions(t, p)
        outlier = rot_test.outlier | pos_test.outlier
    if (~outlier).sum() < 4:
        raise CamsmoothError("almost every pose is an outlier: nothing consistent to smooth")
    return Screening(t, q, p, dt, rot_test, pos_test, outlier, swapped, gaps)


def _smoother(data: BridgedData, screen: Screening, step: int, end: SmoothEnd) -> Smoother:
    """The smoother of ``data`` on knots every ``step`` frames of the input, split at its gaps."""
    idx, breaks = frame_knots(screen.t, step, screen.gaps)
    return Smoother(data.t, data.q, data.p, screen.t[idx], end, breaks=breaks)


def _robust_start(screen: Screening, opts: SmoothOptions) -> FitState:
    """Bridge the rejected frames (the curve through the kept frames, at a small weight, so
    no stretch of the fit is ever free), fit pilots at the start levels, and reject the
    outliers a cluster hid from the neighbour test before they can sway the choice of level."""
    if np.degrees(screen.rot_test.sigma) > INCONSISTENT_DEG:
        raise CamsmoothError(
            f"the poses do not form a consistent motion: even their neighbours leave rotation residuals "
            f"of {np.degrees(screen.rot_test.sigma):.0f} deg per axis (median); is every pose an outlier?"
        )
    data = bridged_data(screen.t, screen.q, screen.p, screen.outlier)
    sm = _smoother(data, screen, opts.knot_step, opts.end)
    keys0 = sm.initial_keys(qt.normalize(running_median(data.q, 5)))
    tau_r0, tau_p0 = opts.start("rotation"), opts.start("position")
    first = ROTATION.fit(sm, tau_r0, data.w, keys0)
    pilot_p = POSITION.fit(sm, tau_p0, data.w)
    return FitState(*reject_missed(sm, data, first, pilot_p, screen.tests, screen.outlier, screen.frames,
                                   (tau_r0, tau_p0)))


def _cross_validated_level(score: CrossValidation, taus: Array) -> float:
    """The level :func:`pick_tau` picks from ``taus`` and a finer grid around their best."""
    scores = score(taus)
    scores.update(score(refine_grid(scores)))
    return pick_tau(scores)


@dataclass(frozen=True, eq=False)
class PartFit:
    """One part's outcome: its level (s), the final fit, how it was relaxed, the no-harm
    evidence (``None`` for a level the caller gave) and whether ``auto`` held it back."""

    level: float
    fit: FitResult
    relax: RelaxReport
    check: NoHarmCheck | None
    held_back: bool


def _fit_one_part(model: PartModel, state: FitState, screen: Screening, opts: SmoothOptions,
                  test: NeighbourTest) -> PartFit:
    """One part: the given level as given; ``auto``: cross-validated, lowered while the
    residuals exceed the noise, relaxed where they look like motion, then checked for harm
    (:mod:`.no_harm`) and held back (its frames interpolated) when it cannot show none."""
    sm, data, t, dt = state.sm, state.data, screen.t, screen.dt
    start = state.rot if model is ROTATION else state.pos
    given = opts.given(model.name)
    if given is not None:
        fit, relax = relaxed_fit(sm, model, given, data, start.keys, test.sigma, relax=False)
        if given > 0:
            _warn_if_cutting_motion(model, given, no_harm.check(sm, model, fit, fit, given, data, test.sigma,
                                                                 screen.gaps))
        return PartFit(float(given), fit, relax, None, False)
    span = float(np.max(np.diff(np.r_[t[0], t[screen.gaps + 1], t[-1]])))  # the longest run
    taus = np.geomspace(2.0 * dt, max(min(span, 20.0), 4.0 * dt), AUTO_GRID)
    tau = _cross_validated_level(model.cross_validation(sm, start, data.w, data.scored), taus)
    tau, uniform = level_by_discrepancy(sm, model, tau, data, start.keys, test.sigma, dt)
    fit, relax = relaxed_fit(sm, model, tau, data, uniform.keys, test.sigma, True, uniform)
    if tau > 0:
        evidence = no_harm.check(sm, model, fit, uniform, tau, data, test.sigma, screen.gaps)
    else:
        evidence = no_harm.NO_LEVEL
    if evidence.passed:
        return PartFit(tau, fit, relax, evidence, False)
    held = FitResult(held_back_keys(model, sm, data), data.w, test.sigma, 0.0)
    return PartFit(0.0, held, relax, evidence, True)


def _warn_if_cutting_motion(model: PartModel, level: float, evidence: NoHarmCheck) -> None:
    """One warning when a level the caller gave leaves residuals that are motion, not noise
    (larger than the noise, correlated in time, or growing with the motion). That it gains
    nothing over interpolation is no warning: the caller asked for this level."""
    import warnings

    reason = no_harm.motion_reason(evidence)
    if reason is not None:
        warnings.warn(f"the {model.name} level {level:.3g} s cuts real motion: {reason}; "
                      "a smaller level (or 'auto') keeps it", stacklevel=5)


def held_back_keys(model: PartModel, sm: Smoother, data: BridgedData) -> Array:
    """The keys of a part held back: its frames themselves (knots on every frame), rejected
    frames at the curve through the kept ones; else the fit at level 0."""
    if len(sm.knots) == len(sm.t):
        return model.data(sm).copy()
    return model.fit(sm, 0.0, data.w, sm.initial_keys(sm.q) if model is ROTATION else None).keys


def smooth_fit(
    traj: Trajectory,
    *,
    level: float | str = "auto",
    keys: Any = "all",
    end: EndCondition = "natural",
    position: PositionTangents | None = None,
    camera: Camera | None = None,
    curve: Curve = "bezier",
    knot_step: int | None = None,
    rotation_level: float | None = None,
    position_level: float | None = None,
    tolerance: tuple[float, float] | None = None,
    alternatives: Trajectory | None = None,
    position_frame: SmoothFrame = "world",
    gaps: GapMode = "split",
) -> PosePath:
    """An approximating :class:`PosePath` through noisy poses (see the package docstring).

    ``level``: smoothing time scale in seconds for both parts, or ``"auto"`` (per part, by
    cross-validation, kept only with evidence of no harm); ``rotation_level`` /
    ``position_level`` override it per part. Knots sit on every ``knot_step``-th frame
    (default 1; ``keys="every:K"`` sets it to K), and always on both sides of a gap. With
    ``keys="auto"`` and ``tolerance=(deg, m)`` the result is then thinned to the fewest keys
    whose curve stays within the tolerance of the smoothed path.

    ``gaps``: ``"split"`` (default): a step longer than
    :data:`~camsmooth.curves.gaps.GAP_FACTOR` median steps splits the fit, each side is
    smoothed on its own and the path crosses the gap on the geodesic between its ends;
    ``"bridge"``: one fit and one C1 curve across every gap.

    ``alternatives``: a second candidate pose per frame (same times), as a single AprilTag's
    two planar (IPPE) solutions give; each frame then uses whichever candidate agrees with
    the smooth fit (listed in ``path.report.smoothing.alternatives_chosen``).

    ``position_frame``: ``"world"`` smooths the camera centres; ``"camera"`` smooths the
    translation in the camera frame (``t = -R_cw c``, COLMAP's) and rebuilds the centres from
    the smoothed rotation (for poses measured relative to one tag at the world origin).

    ``curve``: the path through the smoothed keys, ``bezier`` (Shoemake's) or ``c2``; the keys
    are fitted on Shoemake's basis either way, and ``c2`` gives spline positions unless
    ``position="bessel"``. Positions are centred on their mean before fitting, so that
    coordinates far from the origin (UTM) smooth as those near it do.

    The path's :class:`~camsmooth.fitting.reports.FitReport` says what was done.
    """
    position = DEFAULT_TANGENTS[curve] if position is None else position
    opts = SmoothOptions.parse(level=level, keys=keys, end=end, position=position, knot_step=knot_step,
                               rotation_level=rotation_level, position_level=position_level,
                               tolerance=tolerance, position_frame=position_frame, gaps=gaps)
    n = len(traj)
    if n < 4:
        raise CamsmoothError(f"smoothing needs at least 4 poses, got {n}")
    with np.errstate(all="ignore"):  # what overflows here is guarded; numpy's words would only alarm
        return _smooth(traj, opts, camera, curve, position, alternatives)


def _smooth(traj: Trajectory, opts: SmoothOptions, camera: Camera | None, curve: Curve,
            position: PositionTangents, alternatives: Trajectory | None) -> PosePath:
    t = traj.times
    q, lifted = lift(traj.quaternions, t)
    in_camera = opts.position_frame == "camera"
    p = -qt.rotate(qt.conjugate(q), traj.positions) if in_camera else traj.positions
    # Centred: every threshold and tolerance then sees the motion, not the coordinates' size.
    centre = np.mean(p, axis=0)
    p = p - centre
    gap_steps = gap_segments(t) if opts.gaps == "split" else np.zeros(0, np.intp)

    screen = _screen(traj, alternatives, t, q, p, opts, gap_steps, centre)
    state = _robust_start(screen, opts)
    rot = _fit_one_part(ROTATION, state, screen, opts, screen.rot_test)
    pos = _fit_one_part(POSITION, state, screen, opts, screen.pos_test)
    # frames the fits miss by far more than noise and their own bending: outliers a cluster hid
    final_state = FitState(*reject_missed(state.sm, state.data, rot.fit, pos.fit, screen.tests, state.outlier,
                                          screen.frames, (rot.level, pos.level)))
    if final_state.sm is not state.sm:
        rot, pos = _refit(final_state, rot, pos)
    if int(final_state.outlier.sum()) > n_max_rejected(len(t)):
        raise CamsmoothError("almost every pose is an outlier: nothing consistent to smooth")
    report_rejections(final_state.outlier, t)

    sm = final_state.sm
    orientation = orientation_curve(sm.knots, rot.fit.keys, opts.end, curve, sm.breaks)
    centres = -qt.rotate(orientation.keys, pos.fit.keys + centre) if in_camera else pos.fit.keys + centre
    positions = HermiteCurve(sm.knots, centres, opts.end, position, breaks=sm.breaks)
    smoothing = _smoothing_report(final_state, screen, opts, (rot, pos), lifted.gaps)
    if traj.import_report is not None:  # an SfM model (COLMAP): positions have no metric scale
        smoothing = replace(smoothing, length_unit="model units")
    report = FitReport(lift=lifted, input_poses=len(t), keys=len(sm.knots), smoothing=smoothing)
    path = PosePath(orientation, positions, camera, report)
    if opts.tolerance is not None:
        from camsmooth.fitting.keyframes import reduce_keys

        path = reduce_keys(path, opts.tolerance[0], opts.tolerance[1])
    return path


def n_max_rejected(n: int) -> int:
    """The most frames a fit may reject and still smooth (four must remain)."""
    return n - 4


def _refit(state: FitState, rot: PartFit, pos: PartFit) -> tuple[PartFit, PartFit]:
    """Both parts again on the data left after rejecting more frames, at their levels."""
    sm, data = state.sm, state.data
    out = []
    for model, part in ((ROTATION, rot), (POSITION, pos)):
        if part.held_back:
            fit = FitResult(held_back_keys(model, sm, data), data.w, part.fit.sigma, 0.0)
        else:
            fit = model.fit(sm, part.level, data.w, part.fit.keys)
        out.append(PartFit(part.level, fit, part.relax, part.check, part.held_back))
    return out[0], out[1]


def _smoothing_report(state: FitState, screen: Screening, opts: SmoothOptions, parts: tuple[PartFit, PartFit],
                      gaps: Array) -> SmoothingReport:
    """The report of a finished smoothing fit (indices are input frames)."""
    rejected = np.flatnonzero(state.outlier)
    rot_test, pos_test = screen.tests
    rot, pos = parts
    kept_runs = sorted(set(rot_test.kept_runs) | set(pos_test.kept_runs))
    return SmoothingReport(
        rotation_level_s=rot.level,
        position_level_s=pos.level,
        chosen_by="cross-validation" if (opts.auto("rotation") or opts.auto("position")) else "given",
        rotation_noise_deg=float(np.degrees(rot_test.sigma)),
        position_noise_m=pos_test.sigma,
        position_frame=opts.position_frame,
        knots=len(state.sm.knots),
        knot_step_frames=opts.knot_step,
        rejected_frames=frozen_array(rejected, np.intp),
        rejected_rotation_deg=frozen_array(np.degrees(rot_test.residual[rejected]).round(4), np.float64),
        rejected_position_m=frozen_array(pos_test.residual[rejected].round(6), np.float64),
        kept_runs=tuple((int(a), int(b)) for a, b in kept_runs),
        alternatives_chosen=frozen_array(np.flatnonzero(screen.swapped), np.intp),
        gaps=frozen_array(gaps, np.intp),
        rotation_relaxed=rot.relax,
        position_relaxed=pos.relax,
        rotation_check=rot.check,
        position_check=pos.check,
        rotation_held_back=rot.held_back,
        position_held_back=pos.held_back,
        split_at=frozen_array(screen.gaps + 1, np.intp),
    )
