"""Scoring paths against ground truth: association, alignment, APE, RPE, smoothness.

Laid out as evo's ``core`` (github.com/MichaelGrupp/evo), whose definitions it follows and
against which it is cross-checked, one step of the evaluation a module:

``association``  pose pairs by timestamp: nearest (evo's ``sync``), interpolated, on a path
``alignment``    Umeyama's SE(3) / Sim(3) / scale-only alignment (evo's ``geometry.umeyama_alignment``)
``errors``       APE, RPE, evo's ``full_transformation`` error, the key-hit error (evo's ``metrics``)
``statistics``   rmse, mean, median, std, min, max of an error array
``smoothness``   angular and linear velocity, acceleration and jerk of poses and of paths
``report``       :func:`evaluate`: all of the above in one :class:`Report`
``plots``        the figures of ``camsmooth eval --plot`` and the demo (matplotlib)

Radians, metres and seconds in the arrays; reports (``to_dict``) state their units in every key.

Unlike the other front doors this one imports its names eagerly: the function
:func:`smoothness` shares its name with its module, and a lazy name would lose to the module
once anything imports ``camsmooth.evaluation.smoothness``.
"""

from camsmooth.evaluation.alignment import Alignment, align, umeyama
from camsmooth.evaluation.association import Matched, associate
from camsmooth.evaluation.errors import (
    ape,
    full_error,
    key_hit_error,
    key_hit_error_samples,
    rotation_angle,
    rpe,
    rpe_pairs,
)
from camsmooth.evaluation.report import Report, evaluate
from camsmooth.evaluation.smoothness import MotionProfile, motion_profile, path_smoothness, smoothness
from camsmooth.evaluation.statistics import Stats, stats
from camsmooth.vocabulary import POSE_RELATIONS

__all__ = [
    "POSE_RELATIONS", "Alignment", "Matched", "MotionProfile", "Report", "Stats", "align", "ape",
    "associate", "evaluate", "full_error", "key_hit_error", "key_hit_error_samples", "motion_profile",
    "path_smoothness", "rotation_angle", "rpe", "rpe_pairs", "smoothness", "stats", "umeyama",
]
