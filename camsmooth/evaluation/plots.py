"""Matplotlib figures (PNG) of errors and motion over time.

Each function draws one figure and writes it atomically to ``path`` (PNG; the suffix decides
the format matplotlib uses, so ``.svg`` and ``.pdf`` work too). Figures are built with the
object API on an Agg canvas: no global pyplot state, no display needed.

Units on the axes: seconds, metres, degrees (the report convention). The roles ``raw``,
``reference`` and ``estimate`` take the colours of the previews
(:data:`camsmooth.preview.scene.COLORS`), so that a plot, a video and the report's 3D view
read alike under one legend.

* :func:`plot_errors`      APE translation and rotation over time, from a
                           :class:`camsmooth.evaluation.Report`.
* :func:`plot_motion`      angular speed, angular acceleration and linear speed over time of
                           several motions side by side (e.g. ``{"raw": noisy, "reference":
                           gt, "estimate": smoothed}``); each is a Trajectory (divided
                           differences) or a fitted path (analytic derivatives).
* :func:`plot_poses`       position (x, y, z) and orientation (three Euler angles) over time
                           of the same kinds of motions, with rejected frames marked.
* :func:`plot_evaluation`  the first figure of ``camsmooth eval --plot``: the APE panels and
                           the angular speed of estimate against reference.
* :func:`plot_map`         evo's trajectory map: reference (grey dashes) and aligned estimate
                           in one plane (``plot_mode`` xy, xz, yz, ... or xyz in 3D), the
                           estimate coloured by its APE per pose (evo's ``traj_colormap``).
* :func:`plot_stats`       evo's statistics bars: rmse, mean, median, std, min, max of the APE
                           and the RPE, one panel per pose relation.

``camsmooth eval --plot FILE.png`` writes the three: ``FILE.png``, ``FILE.map.png`` and
``FILE.stats.png`` (:func:`evaluation_plot_paths`). :func:`map_figure` and
:func:`stats_figure` return the figures without writing them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.evaluation.report import Report
from camsmooth.evaluation.smoothness import motion_profile
from camsmooth.evaluation.statistics import stats
from camsmooth.io.atomic import atomic_path
from camsmooth.lazy import optional_import
from camsmooth.preview.scene import hex_color
from camsmooth.trajectory import Trajectory
from camsmooth.vocabulary import PLOT_MODES, POSE_RELATIONS

__all__ = ["plot_errors", "plot_motion", "plot_poses", "pose_series", "STYLES", "POSE_PANELS",
           "plot_evaluation", "plot_map", "plot_stats", "map_figure",
           "stats_figure", "evaluation_plot_paths", "motion_series", "QUANTITIES"]

Array = NDArray[np.float64]

#: quantity name -> (axis label, unit conversion from radians/metres)
QUANTITIES: dict[str, tuple[str, float]] = {
    "angular_speed": ("angular speed (deg/s)", np.degrees(1.0)),
    "angular_acceleration": ("angular acceleration (deg/s²)", np.degrees(1.0)),
    "angular_jerk": ("angular jerk (deg/s³)", np.degrees(1.0)),
    "speed": ("speed (m/s)", 1.0),
    "acceleration": ("acceleration (m/s²)", 1.0),
    "jerk": ("jerk (m/s³)", 1.0),
}

_RAW = dict(color=hex_color("raw"), lw=0.6, marker=".", ms=3.0, alpha=0.7, zorder=1)
_REFERENCE = dict(color=hex_color("reference"), lw=1.6, ls="--", zorder=3)
#: label -> matplotlib line style: the previews' colours for the same roles
STYLES: dict[str, dict[str, Any]] = {
    "raw": _RAW,
    "noisy": _RAW,
    "reference": _REFERENCE,
    "ground truth": _REFERENCE,
    "estimate": dict(color=hex_color("estimate"), lw=2.2, zorder=2),
    "raw input": _RAW,  # the page's and previews' own words for the same roles
    "camsmooth path": dict(color=hex_color("estimate"), lw=2.2, zorder=2),
    "fly-through": dict(color=hex_color("flythrough"), lw=1.2, zorder=4),
}
LOG_DECADES = 4  # a log axis shows at most this many decades below its largest value


def _blank(figsize: tuple[float, float]) -> Any:
    """A constrained-layout Figure on its own Agg canvas (no pyplot state)."""
    FigureCanvasAgg = optional_import("matplotlib.backends.backend_agg", "plotting").FigureCanvasAgg
    Figure = optional_import("matplotlib.figure", "plotting").Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _figure(rows: int, title: str | None) -> tuple[Any, Sequence[Any]]:
    fig = _blank((10, 2.6 * rows + 0.6))
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    if title:
        fig.suptitle(title)
    return fig, axes


PLOT_FORMATS = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def check_plot_path(path: str | os.PathLike[str]) -> None:
    """Refuse, before any work, a plot file whose extension is not an image format."""
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in PLOT_FORMATS:
        raise CamsmoothError(f"{path}: a plot is written as {', '.join(PLOT_FORMATS)}, "
                             f"not {suffix or 'no extension'!r}")


def _save(fig: Any, path: str | os.PathLike[str]) -> None:
    check_plot_path(path)
    suffix = os.path.splitext(os.fspath(path))[1] or ".png"
    with atomic_path(path, suffix=suffix) as tmp:
        fig.savefig(tmp, dpi=110)


def motion_series(motion: Any, quantity: str, *, samples: int = 2000) -> tuple[Array, Array]:
    """``(times, values)`` of ``quantity`` (a :data:`QUANTITIES` key, report units) for a
    :class:`Trajectory` (divided differences) or a fitted path (anything with
    ``angular_velocity(t)``, ``t_start``, ``t_end``: analytic, on ``samples`` times)."""
    if quantity not in QUANTITIES:
        raise CamsmoothError(f"unknown quantity {quantity!r}; one of {', '.join(QUANTITIES)}")
    scale = QUANTITIES[quantity][1]
    if isinstance(motion, Trajectory):
        if len(motion) < 4:
            raise CamsmoothError(f"plotting motion needs at least 4 poses, got {len(motion)}")
        m = motion_profile(motion.times, motion.quaternions, motion.positions)
        t, v = {
            "angular_speed": (m.t_mid, m.angular_velocity),
            "angular_acceleration": (m.t_acc, m.angular_acceleration),
            "angular_jerk": (m.t_jerk, m.angular_jerk),
            "speed": (m.t_mid, m.velocity),
            "acceleration": (m.t_acc, m.acceleration),
            "jerk": (m.t_jerk, m.jerk),
        }[quantity]
        return t, scale * np.linalg.norm(v, axis=1)
    if not hasattr(motion, "angular_velocity"):
        raise CamsmoothError(f"cannot plot the motion of a {type(motion).__name__}")
    t = np.linspace(motion.t_start, motion.t_end, samples)
    fn = {"speed": "velocity"}.get(quantity, quantity.replace("angular_speed", "angular_velocity"))
    return t, scale * np.linalg.norm(getattr(motion, fn)(t), axis=1)


def plot_motion(
    motions: Mapping[str, Any],
    path: str | os.PathLike[str],
    *,
    quantities: Sequence[str] = ("angular_speed", "angular_acceleration", "speed"),
    title: str | None = None,
    log_scale: bool = False,
    styles: Mapping[str, Mapping[str, Any]] | None = None,
) -> None:
    """Plot ``quantities`` over time for each labelled motion in ``motions``.

    ``motions``: label -> :class:`Trajectory` or fitted path, drawn in order; the labels of
    :data:`STYLES` (``raw`` blue dots, ``reference`` green dashes, ``estimate`` a thick
    orange line) get their fixed styles, ``styles`` (label -> matplotlib keywords) others,
    and the rest the colour cycle. ``log_scale`` puts the values on a log axis (useful when
    raw noise dwarfs the smooth curves), showing :data:`LOG_DECADES` decades below the
    largest value: a natural end's acceleration falls to 1e-10 and would stretch it to 12.
    """
    if not motions:
        raise CamsmoothError("plot_motion: nothing to plot")
    fig, axes = _figure(len(quantities), title)
    look = {**STYLES, **(styles or {})}
    for ax, qty in zip(axes, quantities, strict=True):
        top = 0.0
        for k, (label, motion) in enumerate(motions.items()):
            t, v = motion_series(motion, qty)
            ax.plot(t, v, label=label, **look.get(label, dict(color=f"C{k + 1}", lw=1.2)))
            top = max(top, float(np.nanmax(v, initial=0.0)))
        ax.set_ylabel(QUANTITIES[qty][0])
        if log_scale:
            ax.set_yscale("log")
            if top > 0:
                ax.set_ylim(top * 10.0 ** -LOG_DECADES, top * 2.0)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("time (s)")
    _save(fig, path)


#: the panels of :func:`plot_poses`: (axis label, column of :func:`pose_series`' values)
POSE_PANELS = (("x (m)", 0), ("y (m)", 1), ("z (m)", 2),
               ("yaw (deg)", 3), ("pitch (deg)", 4), ("roll (deg)", 5))


def pose_series(motion: Any, *, samples: int = 2000) -> tuple[Array, Array]:
    """``(times (N,), values (N, 6))``: position x, y, z (m) and the ZYX Euler angles of
    world_from_cam, yaw, pitch, roll (deg, unwrapped along time so that a turn through 180
    deg stays a line), of a :class:`Trajectory` at its frames or of a fitted path (anything
    with ``sample`` and ``t_start``/``t_end``) at ``samples`` times. Euler angles are not a
    good description of a rotation, but a familiar picture of how it changes; near pitch
    +-90 deg yaw and roll trade places."""
    if not isinstance(motion, Trajectory):
        if not hasattr(motion, "sample"):
            raise CamsmoothError(f"cannot plot the poses of a {type(motion).__name__}")
        motion = motion.sample(np.linspace(motion.t_start, motion.t_end, samples))
    R = motion.matrices()[:, :3, :3]
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    pitch = -np.arcsin(np.clip(R[:, 2, 0], -1.0, 1.0))
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    angles = np.degrees(np.unwrap(np.stack([yaw, pitch, roll], axis=1), axis=0))
    return motion.times, np.concatenate([motion.positions, angles], axis=1)


def plot_poses(
    motions: Mapping[str, Any],
    path: str | os.PathLike[str],
    *,
    rejected: Trajectory | None = None,
    title: str | None = None,
) -> None:
    """Position and orientation over time (:data:`POSE_PANELS`, two columns) of each
    labelled motion (as :func:`plot_motion`'s ``motions``), and the ``rejected`` frames (the
    input poses a fit left out) as red crosses at their own values, each with a faint
    vertical line so that it is found in every panel."""
    if not motions:
        raise CamsmoothError("plot_poses: nothing to plot")
    fig = _blank((11, 7.2))
    axes = fig.subplots(3, 2, sharex=True).T.reshape(-1)  # x, y, z left; yaw, pitch, roll right
    if title:
        fig.suptitle(title)
    series = {label: pose_series(m) for label, m in motions.items()}
    bad = pose_series(rejected) if rejected is not None and len(rejected) else None
    # each series is unwrapped from its own start: near +-180 deg one starts at 179, another
    # at -179; whole turns put them on the first one's
    first = np.median(next(iter(series.values()))[1][:, 3:], axis=0)
    for _, v in [*series.values(), *([bad] if bad is not None else [])]:
        v[:, 3:] += 360.0 * np.round((first - np.median(v[:, 3:], axis=0)) / 360.0)
    for ax, (ylabel, col) in zip(axes, POSE_PANELS, strict=True):
        for k, (label, (t, v)) in enumerate(series.items()):
            ax.plot(t, v[:, col], label=label, **STYLES.get(label, dict(color=f"C{k + 1}", lw=1.2)))
        if bad is not None:
            for tb in bad[0]:
                ax.axvline(tb, color="C3", lw=0.6, alpha=0.25, zorder=0)
            ax.plot(bad[0], bad[1][:, col], "x", color="C3", ms=6, mew=1.6, zorder=5,
                    label=f"rejected frames ({len(bad[0])})")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    for ax in (axes[2], axes[5]):
        ax.set_xlabel("time (s)")
    _save(fig, path)


def plot_errors(report: Report, path: str | os.PathLike[str], *, title: str | None = None) -> None:
    """APE translation (m) and rotation (deg) over time, with their RMSE as a line."""
    fig, axes = _figure(2, title or _title(report))
    _error_panels(axes, report)
    axes[-1].set_xlabel("time (s)")
    _save(fig, path)


def plot_evaluation(
    report: Report,
    path: str | os.PathLike[str],
    *,
    title: str | None = None,
) -> None:
    """APE over time and angular speed over time, estimate (aligned) against reference at
    the matched times: the figure of ``camsmooth eval --plot``."""
    fig, axes = _figure(3, title or _title(report))
    _error_panels(axes[:2], report)
    m = report.matched
    eq, ep = report.estimate_aligned
    t, first = np.unique(m.times, return_index=True)  # nearest matching may repeat a pose
    for label, q, p in (("reference", m.ref_quaternions, m.ref_positions),
                        ("estimate", eq, ep)):
        if len(t) >= 4:
            mp = motion_profile(t, q[first], p[first])
            axes[2].plot(mp.t_mid, np.degrees(mp.angular_speed), label=label, **STYLES[label])
    axes[2].set_ylabel(QUANTITIES["angular_speed"][0])
    axes[2].legend(loc="upper right", fontsize="small")
    axes[2].grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    _save(fig, path)


def _title(report: Report) -> str:
    d = report.to_dict()
    return (f"{d['matched']} poses matched ({d['association']['method']}), alignment "
            f"{d['alignment']['kind']}: APE {d['ape']['translation']['rmse']:.4g} m, "
            f"{d['ape']['rotation']['rmse']:.4g} deg RMSE")


def _break_gaps(t: Array, v: Array, factor: float = 3.0) -> tuple[Array, Array]:
    """Insert NaN where the time step exceeds ``factor`` times the median, so lines break."""
    if len(t) < 3:
        return t, v
    dt = np.diff(t)
    gaps = np.flatnonzero(dt > factor * np.median(dt)) + 1
    return np.insert(t, gaps, np.nan), np.insert(v.astype(float), gaps, np.nan)


def _error_panels(axes: Sequence[Any], report: Report) -> None:
    t = report.matched.times
    for ax, err, label in ((axes[0], report.ape_translation, "APE translation (m)"),
                           (axes[1], np.degrees(report.ape_rotation), "APE rotation (deg)")):
        ax.plot(*_break_gaps(t, err), color="C3", lw=1.0)
        rmse = float(np.sqrt(np.mean(err**2)))
        ax.axhline(rmse, color="C3", ls=":", lw=1.0, label=f"RMSE {rmse:.4g}")
        ax.set_ylabel(label)
        ax.legend(loc="upper right", fontsize="small")
        ax.grid(alpha=0.3)


# -- evo's trajectory map and statistics ---------------------------------------------------

#: the statistics evo draws (``plot_statistics``), in its order
STATISTICS = ("rmse", "mean", "median", "std", "min", "max")
_RELATION_LABEL = {"trans_part": "translation", "angle_deg": "rotation", "angle_rad": "rotation",
                   "full": "full transformation |E - I|"}
_REFERENCE_STYLE = dict(color="#444444", ls="--", lw=1.2, alpha=0.5)  # evo's reference style
_CMAP = "jet"  # evo's plot_trajectory_cmap


def evaluation_plot_paths(path: str | os.PathLike[str]) -> dict[str, Path]:
    """The files of ``eval --plot FILE.png``: ``errors`` (FILE.png, :func:`plot_evaluation`),
    ``map`` (FILE.map.png, :func:`plot_map`) and ``stats`` (FILE.stats.png,
    :func:`plot_stats`); the suffix of ``path`` decides the format of all three."""
    p = Path(path)
    return {"errors": p, "map": p.with_name(f"{p.stem}.map{p.suffix}"),
            "stats": p.with_name(f"{p.stem}.stats{p.suffix}")}


def _check_relation(relation: str) -> None:
    if relation not in POSE_RELATIONS:
        raise CamsmoothError(f"unknown pose relation {relation!r} ({', '.join(POSE_RELATIONS)})")


def _unit_label(unit: str) -> str:
    return "" if unit == "none" else f" ({unit})"


def map_figure(
    report: Report,
    *,
    plot_mode: str = "xyz",
    relation: str = "trans_part",
    title: str | None = None,
) -> Any:
    """evo's APE map (``evo_ape --plot``, figure "map") as a matplotlib ``Figure``.

    The reference at the matched poses (grey dashes) and the aligned estimate, whose segment
    from pose ``k`` to ``k + 1`` and whose marker at pose ``k`` take the colour of the APE of
    pose ``k`` for ``relation`` (one of :data:`camsmooth.evaluation.POSE_RELATIONS`),
    on evo's ``jet`` map from the APE's min to its max. ``plot_mode``: one of
    :data:`PLOT_MODES`; axes in metres, equal scale. The pose markers (a ``PathCollection``
    labelled ``estimate``) hold the APE per pose as their colour data (``get_array()``).
    """
    LineCollection = optional_import("matplotlib.collections", "plotting").LineCollection
    Normalize = optional_import("matplotlib.colors", "plotting").Normalize

    if plot_mode not in PLOT_MODES:
        raise CamsmoothError(f"unknown `plot_mode` {plot_mode!r} ({', '.join(PLOT_MODES)})")
    _check_relation(relation)
    err, unit = report.errors("ape", relation)
    ref = report.matched.ref_positions
    est = report.estimate_aligned[1]
    fig = _blank((8.5, 7.0))
    three_d = plot_mode == "xyz"
    axes_idx = [0, 1, 2] if three_d else ["xyz".index(c) for c in plot_mode]
    ax = fig.add_subplot(projection="3d") if three_d else fig.add_subplot()
    lo, hi = float(np.min(err)), float(np.max(err))
    norm = Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1e-12, clip=True)
    ax.plot(*(ref[:, i] for i in axes_idx), label="reference", **_REFERENCE_STYLE)
    segments = np.stack([est[:-1][:, axes_idx], est[1:][:, axes_idx]], axis=1)
    if three_d:
        from mpl_toolkits.mplot3d.art3d import Line3DCollection

        lines: Any = Line3DCollection(segments, cmap=_CMAP, norm=norm, lw=1.8)
    else:
        lines = LineCollection(segments, cmap=_CMAP, norm=norm, lw=1.8)
    lines.set_array(err[:-1])
    ax.add_collection(lines)
    dots = ax.scatter(*(est[:, i] for i in axes_idx), c=err, cmap=_CMAP, norm=norm, s=7,
                      label="estimate", zorder=3, **({"depthshade": False} if three_d else {}))
    ax.plot(*(est[:1, i] for i in axes_idx), "o", mfc="none", mec="k", ms=9, label="start")
    names = [("x", "y", "z")[i] for i in axes_idx]
    ax.set_xlabel(f"${names[0]}$ (m)")
    ax.set_ylabel(f"${names[1]}$ (m)")
    both = np.vstack([ref[:, axes_idx], est[:, axes_idx]])
    if three_d:
        ax.set_zlabel("$z$ (m)")
        lo_xyz, hi_xyz = both.min(axis=0), both.max(axis=0)
        mid, half = 0.5 * (lo_xyz + hi_xyz), 0.5 * max(float((hi_xyz - lo_xyz).max()), 1e-9)
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, strict=True):
            setter(c - half, c + half)  # equal scale on the three axes, as evo's realistic xyz
        ax.set_box_aspect((1, 1, 1))
    else:
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
        ax.grid(alpha=0.3)
    cbar = fig.colorbar(dots, ax=ax, shrink=0.8, ticks=[lo, 0.5 * (lo + hi), hi])
    cbar.set_label(f"APE {_RELATION_LABEL[relation]}{_unit_label(unit)}")
    ax.legend(loc="upper left", fontsize="small")
    ax.set_title(title or (f"APE w.r.t. {_RELATION_LABEL[relation]}{_unit_label(unit)}, "
                           f"alignment {report.alignment.kind}, {len(err)} poses"))
    return fig


def plot_map(report: Report, path: str | os.PathLike[str], **kwargs: Any) -> Any:
    """:func:`map_figure` written atomically to ``path``; returns the figure."""
    fig = map_figure(report, **kwargs)
    _save(fig, path)
    return fig


def stats_figure(report: Report, *, relation: str = "trans_part", title: str | None = None) -> Any:
    """evo's statistics bars (rmse, mean, median, std, min, max): the APE in the top row, the
    RPE below, one column per pose relation.

    Columns: ``relation`` first, then translation (m) and rotation (deg, or rad when
    ``relation`` is ``angle_rad``); ``full`` gets a column only when asked for. Each axis
    holds one bar container, labelled ``APE`` or ``RPE``, with the values of
    :data:`STATISTICS` in that order (:func:`camsmooth.evaluation.stats`).
    """
    _check_relation(relation)
    rotation = "angle_rad" if relation == "angle_rad" else "angle_deg"
    panels = [relation] + [r for r in ("trans_part", rotation) if r != relation]
    fig = _blank((4.4 * len(panels) + 0.8, 6.6))
    axes = fig.subplots(2, len(panels), squeeze=False)
    x = np.arange(len(STATISTICS))
    for row, (which, color) in enumerate((("ape", "C0"), ("rpe", "C1"))):
        for ax, rel in zip(axes[row], panels, strict=True):
            err, unit = report.errors(which, rel)  # type: ignore[arg-type]
            st = stats(err).to_dict()
            bars = ax.bar(x, [st[s] for s in STATISTICS], 0.6, color=color, label=which.upper())
            ax.bar_label(bars, fmt="%.4g", fontsize="small", padding=2)
            ax.set_xticks(x, STATISTICS)
            ax.margins(y=0.15)
            ax.grid(axis="y", alpha=0.3)
            ax.set_title(f"{which.upper()} {_RELATION_LABEL[rel]}{_unit_label(unit)}",
                         fontsize="medium")
    delta = f"{report.rpe_params.get('delta')} {report.rpe_params.get('delta_unit')}"
    fig.suptitle(title or f"APE and RPE (delta {delta}) statistics, alignment {report.alignment.kind}")
    return fig


def plot_stats(report: Report, path: str | os.PathLike[str], **kwargs: Any) -> Any:
    """:func:`stats_figure` written atomically to ``path``; returns the figure."""
    fig = stats_figure(report, **kwargs)
    _save(fig, path)
    return fig
