"""AprilTag trajectories: images or video -> tag corners -> camera poses -> Trajectory.

Modules, one job each:

=================  ===================================================================
``detect``         detectors (OpenCV aruco default, OpenCV AprilTag refinement,
                   pupil-apriltags) with one corner order and pixel convention
``edges``          sub-pixel corners from lines fitted to the tag edges (the default polish)
``layouts``        tag id -> pose: WPILib field JSON (both schemas), camsmooth JSON, grid
                   boards; camsmooth's tag frame
``intrinsics``     OpenCV YAML/JSON and COLMAP ``cameras.txt`` -> :class:`camsmooth.Camera`
``pose``           both IPPE solutions per tag; layout PnP with rejection of disagreeing tags
``ambiguity``      the shortest path (Viterbi) over the IPPE candidates of every frame
``sources``        image folders, globs and videos, with frame times
``pipeline``       :func:`detect_trajectory`, the whole chain, with per-frame diagnostics
=================  ===================================================================

Poses are world_from_cam with OpenCV camera axes (x right, y down, z forward), metres,
seconds. Import the submodules directly (they load OpenCV). Rendered tag sequences and the
``tags`` scene are in :mod:`camsmooth.synth`; the ordered parallel map in
:mod:`camsmooth.parallel`.
"""

from __future__ import annotations

from camsmooth.lazy import lazy_attributes

__all__ = ["detect_trajectory"]


# lazy: importing camsmooth must not load OpenCV
__getattr__ = lazy_attributes(__name__, {"detect_trajectory": "pipeline"})
