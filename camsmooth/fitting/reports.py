"""What a fit did, as frozen reports: :class:`FitReport` and the parts it is made of.

A :class:`~camsmooth.curves.path.PosePath` made by :func:`camsmooth.fit` carries its
:class:`FitReport` (``path.report``). Each report has ``summary()``, the lines ``camsmooth
fit`` prints, and ``to_dict()``, plain JSON types. Frame indices are those of the input
trajectory (0-based); levels are in seconds, rotations in degrees, positions in metres.
The index arrays are read-only.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.fitting.options import LevelChoice, Part, SmoothFrame
from camsmooth.geometry.lift import LiftReport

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
class HarmCheck:
    """The do-no-harm check of one part: ``added_jerk_frames`` (the first 50 kept frames
    where the fit bends more than the input did) and whether the residuals look like motion
    (the fit may cut real motion)."""

    added_jerk_frames: IntArray
    residuals_look_like_motion: bool

    def to_dict(self) -> dict[str, Any]:
        return {"added_jerk_frames": self.added_jerk_frames.tolist(),
                "residuals_look_like_motion": bool(self.residuals_look_like_motion)}


@dataclass(frozen=True, eq=False)
class SmoothingReport:
    """How a smoothing fit chose its levels and what it did to the frames.

    Levels (s) per part and ``chosen_by``; the noise per axis the neighbour test estimated
    (deg, m); the knot grid (``knots`` keys every ``knot_step_frames`` frames) and the
    position frame smoothed. ``rejected_frames``, with each one's residual against its
    neighbours (``rejected_rotation_deg``, ``rejected_position_m``); ``kept_runs``: runs
    of frames that disagree with their neighbours but were kept as real motion (first,
    last frame); ``alternatives_chosen``: frames that use their alternative candidate;
    ``gaps``: frames after a large time gap (the lift's), bridged by the curve. ``relaxed``
    and ``checks``: :class:`RelaxReport` and :class:`HarmCheck` per part.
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
    rotation_check: HarmCheck
    position_check: HarmCheck

    def level(self, part: Part) -> float:
        """The level (s) of ``part``."""
        return self.rotation_level_s if part == "rotation" else self.position_level_s

    def summary_lines(self) -> list[str]:
        lines = [
            f"smoothing ({self.chosen_by}): rotation level {self.rotation_level_s:.3g} s, position level "
            f"{self.position_level_s:.3g} s; residual noise about {self.rotation_noise_deg:.3g} deg and "
            f"{self.position_noise_m * 100:.3g} cm per axis; {self.knots} knots"
        ]
        rejected = self.rejected_frames
        if len(rejected):
            shown = ", ".join(str(int(i)) for i in rejected[:SHOWN_FRAMES])
            more = ", ..." if len(rejected) > SHOWN_FRAMES else ""
            lines.append(f"outliers: {len(rejected)} frames rejected (indices {shown}{more})")
        if len(self.gaps):
            lines.append(f"gaps: {len(self.gaps)} bridged, before frames {self.gaps[:SHOWN_FRAMES].tolist()}")
        return lines

    def summary(self) -> str:
        return "\n".join(self.summary_lines())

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
            "checks": {"rotation": self.rotation_check.to_dict(), "position": self.position_check.to_dict()},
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

    def to_dict(self) -> dict[str, Any]:
        return {
            "input_poses": int(self.input_poses),
            "keys": int(self.keys),
            "closed_loop": bool(self.closed_loop),
            "lift": self.lift.to_dict(),
            "smoothing": None if self.smoothing is None else self.smoothing.to_dict(),
            "keyframes": None if self.keyframes is None else self.keyframes.to_dict(),
        }


__all__ = ["FitReport", "HarmCheck", "KeyframeReport", "RelaxReport", "SmoothingReport", "frozen_array"]
