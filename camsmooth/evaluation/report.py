"""The whole evaluation: associate, align, then APE, RPE and smoothness, in one :class:`Report`.

:func:`evaluate` runs the parts in evo's order (``evo_ape`` / ``evo_rpe``: sync, align, metric);
its report's :meth:`Report.to_dict` is ``camsmooth eval --json``. Radians, metres and seconds in
the per-pose arrays; the dict states its units in every key: degrees, metres, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from camsmooth.curves.path import PosePath
from camsmooth.errors import CamsmoothError
from camsmooth.evaluation.alignment import AlignKind, Alignment, align
from camsmooth.evaluation.association import AssociationMethod, Duplicates, Matched, associate
from camsmooth.evaluation.errors import ape, full_error, key_hit_error_samples, rpe, rpe_pairs
from camsmooth.evaluation.pairs import delta_words
from camsmooth.evaluation.path_estimate import PathSampling, accepts_paths
from camsmooth.evaluation.smoothness import matched_smoothness
from camsmooth.evaluation.statistics import stats
from camsmooth.summaries import summary_repr, summary_str
from camsmooth.trajectory import Trajectory
from camsmooth.vocabulary import POSE_RELATIONS, DeltaUnit

__all__ = ["Report", "evaluate"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Report:
    """Everything :func:`evaluate` found; :meth:`to_dict` is the ``--json`` output.

    The per-pose arrays (``ape_translation`` m, ``ape_rotation`` rad at ``matched.times``;
    ``rpe_translation``, ``rpe_rotation`` at ``rpe_times``, the time of each pair's first pose)
    feed the plots.
    """

    matched: Matched
    alignment: Alignment
    ape_translation: Array
    ape_rotation: Array
    rpe_translation: Array
    rpe_rotation: Array
    rpe_times: Array
    rpe_params: dict[str, Any]
    estimate_aligned: tuple[Array, Array]
    smoothness: dict[str, dict[str, float | int]]
    sources: dict[str, str] = field(default_factory=dict)
    key_hit: dict[str, float | int] | None = None
    sampled_path: PathSampling | None = None  # the estimate was a fitted path, sampled so

    def errors(self, which: Literal["ape", "rpe"], relation: str = "trans_part") -> tuple[Array, str]:
        """``(per-pose values, unit)`` of the APE or RPE for one of :data:`POSE_RELATIONS`:
        ``trans_part`` (m), ``angle_deg`` (deg), ``angle_rad`` (rad), ``full`` (``none``)."""
        if which not in ("ape", "rpe"):
            raise CamsmoothError(f"errors: 'ape' or 'rpe', got {which!r}")
        tr, rot = ((self.ape_translation, self.ape_rotation) if which == "ape"
                   else (self.rpe_translation, self.rpe_rotation))
        if relation == "trans_part":
            return tr, "m"
        if relation == "angle_deg":
            return np.degrees(rot), "deg"
        if relation == "angle_rad":
            return rot, "rad"
        if relation == "full":
            return full_error(tr, rot), "none"
        raise CamsmoothError(f"unknown pose relation {relation!r} ({', '.join(POSE_RELATIONS)})")

    def summary(self) -> str:
        """What was matched and aligned, and the APE and RPE RMSE, in a few lines."""
        lines = [self.sampled_path.summary()] if self.sampled_path is not None else []
        lines += [self.matched.summary(), f"alignment: {self.alignment.summary()}"]
        for name, (tr, rot) in (("APE", (self.ape_translation, self.ape_rotation)),
                                ("RPE", (self.rpe_translation, self.rpe_rotation))):
            lines.append(f"{name} RMSE: translation {stats(tr).rmse:.4g} m, rotation "
                         f"{stats(np.degrees(rot)).rmse:.4g} deg")
        return "\n".join(lines)

    __repr__ = summary_repr
    __str__ = summary_str

    def to_dict(self) -> dict[str, Any]:
        def pair(tr: Array, rot: Array) -> dict[str, Any]:
            return {"translation": {"unit": "m", **stats(tr).to_dict()},
                    "rotation": {"unit": "deg", **stats(np.degrees(rot)).to_dict()},
                    "full": {"unit": "none", **stats(full_error(tr, rot)).to_dict()}}

        return {
            **({"sources": self.sources} if self.sources else {}),
            "matched": len(self.matched),
            "association": self.matched.to_dict(),
            "alignment": self.alignment.to_dict(),
            "ape": pair(self.ape_translation, self.ape_rotation),
            "rpe": {**self.rpe_params, **pair(self.rpe_translation, self.rpe_rotation)},
            "smoothness": self.smoothness,
            **({"key_hit": self.key_hit} if self.key_hit is not None else {}),
            **({"estimate_from_path": self.sampled_path.to_dict()} if self.sampled_path is not None else {}),
        }


@accepts_paths
def evaluate(
    estimate: Trajectory | PosePath,
    reference: Trajectory,
    *,
    association: AssociationMethod = "nearest",
    max_diff: float = 0.01,
    offset: float = 0.0,
    max_gap: float | None = None,
    alignment: AlignKind = "none",
    delta: float = 1,
    delta_unit: DeltaUnit = "frames",
    all_pairs: bool = False,
    delta_tol: float = 0.1,
    with_smoothness: bool = True,
    keys: Trajectory | None = None,
    duplicates: Duplicates = "all",
) -> Report:
    """Associate, align, then APE, RPE and smoothness of ``estimate`` against ``reference``.

    ``estimate`` may be a fitted :class:`~camsmooth.curves.path.PosePath`: it is evaluated at
    the reference's times inside its span (:mod:`camsmooth.evaluation.path_estimate`), and the
    report's ``sampled_path`` says so.

    Smoothness is measured on the estimate's matched poses and on the reference at the same
    times (so both are sampled alike). ``keys``: the keys an interpolating estimate was
    fitted to; their key-hit error (:func:`key_hit_error_samples`, on the estimate as given,
    before alignment) is added to the report.

    RPE pairs are ``delta`` apart in ``delta_unit`` (:data:`camsmooth.vocabulary.DELTA_UNITS`:
    frames, metres travelled, degrees or radians turned as evo's ``f``, ``m``, ``d``, ``r``, or
    seconds), picked on the aligned estimate as evo does; ``delta_tol``: all pairs' tolerance,
    relative to ``delta`` (evo's ``--delta_tol``).

    Parameters
    ----------
    estimate, reference : Trajectory
        The poses to score and the ground truth, each on its own clock.
    association : {"nearest", "interpolate", "path"}, default "nearest"
        How poses are paired (:func:`~camsmooth.evaluation.associate`).
    max_diff, offset, max_gap, duplicates
        As :func:`~camsmooth.evaluation.associate` takes them (seconds).
    alignment : {"none", "se3", "sim3", "scale"}, default "none"
        The Umeyama alignment of the estimate onto the reference before scoring.
    delta : float, default 1
        The RPE step, in ``delta_unit``.
    delta_unit : str, default "frames"
        One of :data:`camsmooth.vocabulary.DELTA_UNITS`.
    all_pairs : bool, default False
        Every pair ``delta`` apart (within ``delta_tol``), not only consecutive ones.
    delta_tol : float, default 0.1
        The pairs' tolerance with ``all_pairs``, relative to ``delta``.
    with_smoothness : bool, default True
        Measure the smoothness of both (at least 4 matched poses).
    keys : Trajectory, optional
        The keys the estimate was fitted to, for the key-hit error.

    Returns
    -------
    Report
        The pairs, the alignment, per-pose APE and RPE (metres and radians) and their
        statistics; :meth:`Report.to_dict` is ``camsmooth eval --json`` (degrees).

    Raises
    ------
    CamsmoothError
        What :func:`~camsmooth.evaluation.associate` refuses; an alignment of degenerate
        positions (one point or a line); no RPE pair ``delta`` apart.

    Examples
    --------
    An estimate 5 cm above a reference circle, with the same orientations:

    >>> import numpy as np
    >>> from camsmooth import Trajectory
    >>> from camsmooth.evaluation import evaluate
    >>> t = np.arange(10) * 0.1
    >>> ref = Trajectory(t, np.tile([1.0, 0, 0, 0], (10, 1)),
    ...                  np.stack([np.cos(t), np.sin(t), 0 * t], axis=1))
    >>> est = Trajectory(t, ref.quaternions, ref.positions + [0.0, 0.0, 0.05])
    >>> report = evaluate(est, ref)
    >>> ape = report.to_dict()["ape"]["translation"]
    >>> ape["unit"], round(ape["rmse"], 6), round(ape["max"], 6)
    ('m', 0.05, 0.05)
    >>> round(report.to_dict()["rpe"]["translation"]["rmse"], 6)  # a constant offset
    0.0

    Aligned (rigidly, as ``evo_ape --align``), the offset is gone:

    >>> aligned = evaluate(est, ref, alignment="se3")
    >>> round(aligned.to_dict()["ape"]["translation"]["rmse"], 6)
    0.0
    >>> (aligned.alignment.translation.round(6) + 0.0).tolist()  # + 0.0: no -0.0
    [0.0, 0.0, -0.05]
    """
    m = associate(estimate, reference, method=association, max_diff=max_diff, offset=offset,
                  max_gap=max_gap, duplicates=duplicates)
    al = align(m, alignment)
    eq, ep = al.apply(m.est_quaternions, m.est_positions)
    at, ar = ape(eq, ep, m.ref_quaternions, m.ref_positions)
    # the pairs from the aligned estimate, as evo's RPE picks them (metres scale with Sim(3))
    i, j = rpe_pairs(m.times, delta, delta_unit, all_pairs=all_pairs, rel_tol=delta_tol,
                     quaternions=eq, positions=ep)
    if len(i) == 0:
        raise CamsmoothError(
            f"RPE: no pose pairs {delta_words(delta, delta_unit)} apart among {len(m)} matched "
            "poses; use a smaller `delta`" + (" or a larger `delta_tol`" if all_pairs else "")
        )
    rt_, rr = rpe((eq, m.ref_quaternions), (ep, m.ref_positions), i, j)
    smooth: dict[str, dict[str, float | int]] = {}
    if with_smoothness and len(m) >= 4:
        smooth["estimate"] = matched_smoothness(m.times, eq, ep)
        # the reference at the matched times (nearest matches may repeat a reference pose)
        smooth["reference"] = matched_smoothness(m.times, m.ref_quaternions, m.ref_positions)
    hits = key_hit_error_samples(estimate, keys) if keys is not None else None
    return Report(m, al, at, ar, rt_, rr, m.times[i],
                  {"delta": delta, "delta_unit": delta_unit,
                   "pairs": "all" if all_pairs else "consecutive", "count": int(len(i))},
                  (eq, ep), smooth,
                  {k: str(v) for k, v in (("estimate", estimate.metadata.get("source")),
                                          ("reference", reference.metadata.get("source")))
                   if v is not None}, hits)
