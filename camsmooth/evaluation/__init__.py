"""Scoring paths against ground truth: association, alignment, APE, RPE, smoothness.

``metrics``  :func:`evaluate` and its parts (evo's definitions, cross-checked against evo)
``plots``    the figures of ``camsmooth eval --plot`` and the demo (matplotlib)
"""

from camsmooth.evaluation.metrics import (
    POSE_RELATIONS,
    Alignment,
    Matched,
    MotionProfile,
    Report,
    Stats,
    align,
    ape,
    associate,
    evaluate,
    full_error,
    key_hit_error,
    key_hit_error_samples,
    motion_profile,
    path_smoothness,
    rotation_angle,
    rpe,
    rpe_pairs,
    smoothness,
    stats,
    umeyama,
)

__all__ = [
    "POSE_RELATIONS", "Alignment", "Matched", "MotionProfile", "Report", "Stats", "align", "ape",
    "associate", "evaluate", "full_error", "key_hit_error", "key_hit_error_samples", "motion_profile",
    "path_smoothness", "rotation_angle", "rpe", "rpe_pairs", "smoothness", "stats", "umeyama",
]
