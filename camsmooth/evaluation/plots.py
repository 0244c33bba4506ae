"""Matplotlib figures (PNG) of errors and motion over time.

Each function draws one figure and writes it atomically to ``path`` (PNG; the suffix decides
the format matplotlib uses, so ``.svg`` and ``.pdf`` work too). Figures are built with the
object API on an Agg canvas: no global pyplot state, no display needed.

Units on the axes: seconds, metres, degrees (the report convention).

* :func:`plot_errors`      APE translation and rotation over time, from a
                           :class:`camsmooth.evaluation.Report`.
* :func:`plot_motion`      angular speed, angular acceleration and linear speed over time of
                           several motions side by side (e.g. ``{"raw": noisy, "reference":
                           gt, "estimate": smoothed}``); each is a Trajectory (divided
                           differences) or a fitted path (analytic derivatives).
* :func:`plot_evaluation`  what ``camsmooth eval --plot`` draws: the APE panels and the
                           angular speed of estimate against reference.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.evaluation.metrics import Report, motion_profile
from camsmooth.io.atomic import atomic_path
from camsmooth.trajectory import Trajectory

__all__ = ["plot_errors", "plot_motion", "plot_evaluation", "motion_series", "QUANTITIES"]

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

_STYLE = {
    "raw": dict(color="0.6", lw=0.8, marker=".", ms=2.5, alpha=0.8, zorder=1),
    "noisy": dict(color="0.6", lw=0.8, marker=".", ms=2.5, alpha=0.8, zorder=1),
    "reference": dict(color="k", lw=1.4, ls="--", zorder=3),
    "ground truth": dict(color="k", lw=1.4, ls="--", zorder=3),
    "estimate": dict(color="C0", lw=1.6, zorder=2),
}


def _figure(rows: int, title: str | None) -> tuple[Any, Sequence[Any]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 2.6 * rows + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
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
) -> None:
    """Plot ``quantities`` over time for each labelled motion in ``motions``.

    ``motions``: label -> :class:`Trajectory` or fitted path, drawn in order; the labels
    ``raw``/``noisy`` (grey dots), ``reference``/``ground truth`` (black dashes) and
    ``estimate`` (blue) get fixed styles, others the colour cycle. ``log_scale`` puts the
    values on a log axis (useful when raw noise dwarfs the smooth curves).
    """
    if not motions:
        raise CamsmoothError("plot_motion: nothing to plot")
    fig, axes = _figure(len(quantities), title)
    for ax, qty in zip(axes, quantities, strict=True):
        for k, (label, motion) in enumerate(motions.items()):
            t, v = motion_series(motion, qty)
            ax.plot(t, v, label=label, **_STYLE.get(label, dict(color=f"C{k + 1}", lw=1.2)))
        ax.set_ylabel(QUANTITIES[qty][0])
        if log_scale:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("time (s)")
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
            axes[2].plot(mp.t_mid, np.degrees(mp.angular_speed), label=label, **_STYLE[label])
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
