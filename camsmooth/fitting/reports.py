"""What a fit did, as frozen reports: :class:`FitReport` and the parts it is made of.

A :class:`~camsmooth.curves.path.PosePath` made by :func:`camsmooth.fit` carries its
:class:`FitReport` (``path.report``). Each report has ``summary()``, the lines ``camsmooth
fit`` prints, and ``to_dict()``, plain JSON types. Frame indices are those of the input
trajectory (0-based); levels are in seconds, rotations in degrees, positions in metres.
The index arrays are read-only.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.geometry.lift import LiftReport
from camsmooth.summaries import summary_repr, summary_str
from camsmooth.vocabulary import LevelChoice, Part, SmoothFrame
from camsmooth.wording import count

IntArray = NDArray[np.intp]
FloatArray = NDArray[np.float64]

SHOWN_FRAMES = 10  # frame indices a summary line lists before "..."


def frozen_array(values: ArrayLike, dtype: Any) -> NDArray[Any]:
    """A read-only copy of ``values``: a report's arrays cannot be changed after the fact."""
    out = np.array(values, dtype=dtype).reshape(-1)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class RelaxReport:
    """Where one part's penalty was relaxed to follow motion the uniform level cut.

    ``rounds``: refits done; ``fraction``: share of penalty rows relaxed; ``min_factor``:
    the smallest factor a row's penalty was scaled by (1: none relaxed);
    ``max_significance``: the largest windowed residual significance left (above 1: the
    residuals still look like motion, not noise).
    """

    rounds: int
    fraction: float
    min_factor: float
    max_significance: float

    def to_dict(self) -> dict[str, Any]:
        return {"rounds": int(self.rounds), "fraction": float(self.fraction),
                "min_factor": float(self.min_factor), "max_significance": float(self.max_significance)}


@dataclass(frozen=True, eq=False)
class NoHarmCheck:
    """The evidence an ``auto`` level of one part showed (see
    :mod:`camsmooth.fitting.smoothing.no_harm`): ``passed``, else the ``reason`` in words;
    ``held_out_ratio``: the smoothed part's held-out error over plain interpolation's (below
    1: smoothing predicts better); ``residual_noise_ratio``: residual RMS over the noise;
    ``residual_autocorrelation``: lag-one, within runs; ``motion_correlation``: rank
    correlation of residual size with the path's bending."""

    passed: bool
    reason: str | None
    held_out_ratio: float
    residual_noise_ratio: float
    residual_autocorrelation: float
    motion_correlation: float

    def to_dict(self) -> dict[str, Any]:
        return {"passed": bool(self.passed), "reason": self.reason,
                "held_out_ratio": _finite(self.held_out_ratio),
                "residual_noise_ratio": _finite(self.residual_noise_ratio),
                "residual_autocorrelation": _finite(self.residual_autocorrelation),
                "motion_correlation": _finite(self.motion_correlation)}


def _finite(x: float) -> float | None:
    """A float for JSON: ``None`` where it is not finite (JSON has no infinity)."""
    return float(x) if np.isfinite(x) else None


@dataclass(frozen=True, eq=False)
class SmoothingReport:
    """How a smoothing fit chose its levels and what it did to the frames.

    Levels (s) per part and ``chosen_by``; the noise per axis the neighbour test estimated
    (deg, m); the knot grid (``knots`` keys every ``knot_step_frames`` frames) and the
    position frame smoothed. ``rejected_frames``, with each one's residual against its
    neighbours (``rejected_rotation_deg``, ``rejected_position_m``); ``kept_runs``: runs
    of frames that disagree with their neighbours but were kept as real motion (first,
    last frame); ``alternatives_chosen``: frames that use their alternative candidate;
    ``gaps``: frames after a large time gap (the lift's); ``split_at``: frames after a gap
    the fit was split at (each side smoothed on its own). ``relaxed`` and ``checks``:
    :class:`RelaxReport` and :class:`NoHarmCheck` (``None`` for a given level) per part;
    ``*_held_back``: ``auto`` found no evidence that smoothing that part does no harm and
    kept its frames (level 0). ``length_unit``: what the positions (and every ``*_m``
    field) are measured in: ``"m"``, or ``"model units"`` for an SfM model without metric
    scale (a COLMAP import), whose noise is then not said in centimetres.
    """

    rotation_level_s: float
    position_level_s: float
    chosen_by: LevelChoice
    rotation_noise_deg: float
    position_noise_m: float
    position_frame: SmoothFrame
    knots: int
    knot_step_frames: int
    rejected_frames: IntArray
    rejected_rotation_deg: FloatArray
    rejected_position_m: FloatArray
    kept_runs: tuple[tuple[int, int], ...]
    alternatives_chosen: IntArray
    gaps: IntArray
    rotation_relaxed: RelaxReport
    position_relaxed: RelaxReport
    rotation_check: NoHarmCheck | None
    position_check: NoHarmCheck | None
    rotation_held_back: bool = False
    position_held_back: bool = False
    split_at: IntArray = field(default_factory=lambda: frozen_array([], np.intp))
    length_unit: str = "m"

    def level(self, part: Part) -> float:
        """The level (s) of ``part``."""
        return self.rotation_level_s if part == "rotation" else self.position_level_s

    def summary_lines(self) -> list[str]:
        lines = [
            f"smoothing ({self.chosen_by}): rotation level {self.rotation_level_s:.3g} s, position level "
            f"{self.position_level_s:.3g} s; residual noise about {self.rotation_noise_deg:.3g} deg and "
            f"{self.length_words(self.position_noise_m)} per axis; {count(self.knots, 'knot')}"
        ]
        rejected = self.rejected_frames
        if len(rejected):
            shown = ", ".join(str(int(i)) for i in rejected[:SHOWN_FRAMES])
            more = ", ..." if len(rejected) > SHOWN_FRAMES else ""
            lines.append(f"outliers: {count(len(rejected), 'frame')} rejected (indices {shown}{more})")
        if len(self.split_at):
            lines.append(f"gaps: split before {count(len(self.split_at), 'frame')} "
                         f"{self.split_at[:SHOWN_FRAMES].tolist()}; each side smoothed on its own")
        held = [(name, check) for name, check, back in
                (("rotation", self.rotation_check, self.rotation_held_back),
                 ("position", self.position_check, self.position_held_back)) if back]
        if held:
            why = "; ".join(f"{name}: {check.reason}" if check is not None and check.reason else name
                            for name, check in held)
            lines.append(f"held back {' and '.join(n for n, _ in held)} smoothing, the input is kept "
                         f"(no evidence it would do no harm: {why})")
        return lines

    def length_words(self, metres: float) -> str:
        """A position noise in words: centimetres, or the model's own units."""
        if self.length_unit == "m":
            return f"{metres * 100:.3g} cm"
        return f"{metres:.3g} {self.length_unit}"

    def summary(self) -> str:
        return "\n".join(self.summary_lines())

    __repr__ = summary_repr  # the summary on one line, never the arrays
    __str__ = summary_str

    def to_dict(self) -> dict[str, Any]:
        return {
            "rotation_level_s": float(self.rotation_level_s),
            "position_level_s": float(self.position_level_s),
            "chosen_by": self.chosen_by,
            "rotation_noise_deg": float(self.rotation_noise_deg),
            "position_noise_m": float(self.position_noise_m),
            "position_frame": self.position_frame,
            "knots": int(self.knots),
            "knot_step_frames": int(self.knot_step_frames),
            "rejected_frames": self.rejected_frames.tolist(),
            "rejected_residuals": {"rotation_deg": self.rejected_rotation_deg.tolist(),
                                   "position_m": self.rejected_position_m.tolist()},
            "kept_runs": [[int(a), int(b)] for a, b in self.kept_runs],
            "alternatives_chosen": self.alternatives_chosen.tolist(),
            "gaps": self.gaps.tolist(),
            "relaxed": {"rotation": self.rotation_relaxed.to_dict(),
                        "position": self.position_relaxed.to_dict()},
            "checks": {"rotation": None if self.rotation_check is None else self.rotation_check.to_dict(),
                       "position": None if self.position_check is None else self.position_check.to_dict()},
            "held_back": {"rotation": bool(self.rotation_held_back),
                          "position": bool(self.position_held_back)},
            "split_at": self.split_at.tolist(),
            "length_unit": self.length_unit,
        }


@dataclass(frozen=True, eq=False)
class KeyframeReport:
    """Keyframe reduction: ``keys`` of ``candidates`` keys keep the path within
    ``tolerance_deg`` degrees and ``tolerance_m`` metres of the smoothed one."""

    keys: int
    candidates: int
    tolerance_deg: float
    tolerance_m: float

    def summary(self) -> str:
        return (f"keyframes: {self.keys} of {self.candidates} keys keep the path within "
                f"{self.tolerance_deg} deg and {self.tolerance_m} m")

    __repr__ = summary_repr  # the summary on one line, never the arrays
    __str__ = summary_str

    def to_dict(self) -> dict[str, Any]:
        return {"keys": int(self.keys), "candidates": int(self.candidates),
                "tolerance_deg": float(self.tolerance_deg), "tolerance_m": float(self.tolerance_m)}


@dataclass(frozen=True, eq=False)
class FitReport:
    """How a :class:`~camsmooth.curves.path.PosePath` was fitted.

    ``lift``: the hemisphere lift of the quaternions (the keys' when interpolating, the
    input frames' when smoothing); ``input_poses`` read and ``keys`` on the path;
    ``closed_loop``: the first pose was appended to close the loop (``end="closed"``);
    ``smoothing`` and ``keyframes``: their reports, ``None`` when not done.
    """

    lift: LiftReport
    input_poses: int
    keys: int
    closed_loop: bool = False
    smoothing: SmoothingReport | None = None
    keyframes: KeyframeReport | None = None

    def with_keyframes(self, keyframes: KeyframeReport) -> FitReport:
        """This report after keyframe reduction to ``keyframes.keys`` keys."""
        return replace(self, keyframes=keyframes, keys=keyframes.keys)

    def summary_lines(self) -> list[str]:
        """The lines ``camsmooth fit`` prints about the fit: lift, smoothing, keyframes."""
        lines = [f"lift: {self.lift.counts()}"]
        if self.smoothing is not None:
            lines += self.smoothing.summary_lines()
        if self.keyframes is not None:
            lines.append(self.keyframes.summary())
        return lines

    def summary(self) -> str:
        return "\n".join(self.summary_lines())

    __repr__ = summary_repr  # the summary on one line, never the arrays
    __str__ = summary_str

    def to_dict(self) -> dict[str, Any]:
        return {
            "input_poses": int(self.input_poses),
            "keys": int(self.keys),
            "closed_loop": bool(self.closed_loop),
            "lift": self.lift.to_dict(),
            "smoothing": None if self.smoothing is None else self.smoothing.to_dict(),
            "keyframes": None if self.keyframes is None else self.keyframes.to_dict(),
        }


__all__ = ["FitReport", "NoHarmCheck", "KeyframeReport", "RelaxReport", "SmoothingReport", "frozen_array"]
