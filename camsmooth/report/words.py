"""What a smoothing fit did, in sentences for the report page.

Read from the typed fields of :class:`~camsmooth.fitting.reports.SmoothingReport` (levels,
noise, rejected frames, the no-harm checks and what ``auto`` held back), not from its
summary strings, so that the page can say each thing once and in its own words. Levels in
seconds, noise in degrees and centimetres (an SfM model without scale: its own
units), frames by their index in the input (0-based).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camsmooth.wording import count

if TYPE_CHECKING:
    from camsmooth.fitting.reports import FitReport, NoHarmCheck, SmoothingReport

__all__ = ["smoothing_sentences", "fit_sentences", "SHOWN_FRAMES"]

SHOWN_FRAMES = 12  # frame indices listed before "and N more"


def _frames(idx: object) -> str:
    ids = [int(i) for i in idx]  # type: ignore[attr-defined]
    more = f" and {len(ids) - SHOWN_FRAMES} more" if len(ids) > SHOWN_FRAMES else ""
    return ", ".join(str(i) for i in ids[:SHOWN_FRAMES]) + more


def _part(name: str, level: float, held: bool, check: NoHarmCheck | None) -> str:
    if held:
        why = f": {check.reason}" if check is not None and check.reason else ""
        return (f"{name}: held back, the input's own {name}s are kept (auto found no evidence "
                f"that smoothing them does no harm{why})")
    if level == 0:
        return f"{name}: not smoothed (level 0: the path passes through every kept frame)"
    said = f"{name}: smoothed at level {level:.3g} s"
    if check is not None and check.passed and check.held_out_ratio == check.held_out_ratio:
        said += (f"; it predicts held-out frames with {check.held_out_ratio:.2f} of plain "
                 f"interpolation's squared error")
    return said


def smoothing_sentences(s: SmoothingReport) -> list[str]:
    """One sentence per fact: the levels and how they were chosen, the noise, the frames
    rejected as outliers, the gaps split at, and each part held back with its reason."""
    out = [f"Levels chosen by {s.chosen_by}. The noise the neighbour test measured: about "
           f"{s.rotation_noise_deg:.3g} deg and {s.length_words(s.position_noise_m)} per axis."]
    out.append(_part("rotation", s.rotation_level_s, s.rotation_held_back, s.rotation_check))
    out.append(_part("position", s.position_level_s, s.position_held_back, s.position_check))
    n = len(s.rejected_frames)
    if n:
        worst = max(float(s.rejected_rotation_deg.max(initial=0.0)), 0.0)
        worst_m = max(float(s.rejected_position_m.max(initial=0.0)), 0.0)
        out.append(f"{count(n, 'frame')} rejected as outliers (frames "
                   f"{_frames(s.rejected_frames)}; up to {worst:.3g} deg and {s.length_words(worst_m)} "
                   "from what their neighbours predict); the path follows the other frames there, "
                   "marked with red crosses in the plots.")
    else:
        out.append("No frame was rejected as an outlier.")
    if s.kept_runs:
        out.append(f"{len(s.kept_runs)} run(s) of frames disagreed with their neighbours but were "
                   "kept as real motion (frames " + ", ".join(f"{a}-{b}" for a, b in s.kept_runs[:6])
                   + ").")
    if len(s.split_at):
        out.append(f"The fit was split at {len(s.split_at)} time gap(s) (before frames "
                   f"{_frames(s.split_at)}); each side was smoothed on its own and the path bridges "
                   "the gap on the shortest arc.")
    return out


def fit_sentences(report: FitReport | None) -> list[str]:
    """The fit in words: poses read, keys, and the smoothing (when it was smoothed)."""
    if report is None:
        return []
    out = [f"{count(report.input_poses, 'input pose')}, {count(report.keys, 'key')} on the path."]
    if report.smoothing is not None:
        out += smoothing_sentences(report.smoothing)
    return out
