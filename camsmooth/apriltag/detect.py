"""AprilTag detectors with one corner convention, whatever the backend.

Every detector here returns, per image, the tag ids ``(M,)`` and their corners ``(M, 4, 2)``
in pixels, in **camsmooth's corner convention**:

* order: the official tag image's top-left, top-right, bottom-right, bottom-left corner
  (clockwise in the image when the tag is seen upright) -- the order OpenCV documents and
  ``SOLVEPNP_IPPE_SQUARE`` expects;
* pixel coordinates with the centre of the top-left pixel at ``(0, 0)`` (OpenCV's).

Backends and what is converted:

``opencv`` (default)
    ``cv2.aruco.ArucoDetector`` with an AprilTag dictionary. OpenCV 5.1.0's AprilTag
    dictionaries are the official codes rotated by 180 degrees (its ``generateImageMarker``
    draws them rotated, and on official tags its first corner is the official bottom-right);
    :data:`OPENCV_CORNER_SHIFT` undoes that. Checked in the tests against pupil-apriltags and
    against the AprilTag C library's reference corners on real photos. Refinement:
    ``subpix`` (default), ``apriltag`` (OpenCV's AprilTag edge refinement: slower, more
    accurate; its corners sit +0.5 px off and are shifted back) or ``none``. The default,
    ``edges``, is ``subpix`` followed by :func:`camsmooth.apriltag.edges.refine_edges`
    (lines fitted to the four edges), which removes subpix's inward bias of 0.1-0.3 px.
``pupil``
    ``pupil_apriltags.Detector`` (optional extra). Its corners are ordered bottom-left,
    bottom-right, top-right, top-left and use pixel-edge coordinates (+0.5 px); both are
    converted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.lazy import optional_import

__all__ = ["FAMILIES", "TagDetector", "opencv_corner_shift", "opencv_dictionary", "to_gray"]

#: tag families, by the short names the CLI accepts, and OpenCV's dictionary names.
#: OpenCV is imported only where it is used: pupil-apriltags and OpenCV's AprilTag code
#: share C symbol names, and a process that loads both can corrupt its heap; the pupil
#: backend on grey uint8 images never loads OpenCV.
FAMILIES: dict[str, str] = {
    "16h5": "DICT_APRILTAG_16h5",
    "25h9": "DICT_APRILTAG_25h9",
    "36h10": "DICT_APRILTAG_36h10",
    "36h11": "DICT_APRILTAG_36h11",
}


def opencv_corner_shift() -> int:
    """How many places OpenCV's corner list is rolled against the official corner order: 2
    in OpenCV 5.1.0 (its AprilTag codes are the official ones rotated 180 degrees), measured
    for 16h5, 25h9 and 36h11 against pupil-apriltags (36h10 assumed to match: pupil lacks it)."""
    cv2 = optional_import("cv2", "AprilTag detection")

    return 2 if cv2.__version__.startswith("5.1.") else 0


def __getattr__(name: str) -> Any:  # OPENCV_CORNER_SHIFT, computed when first asked for
    if name == "OPENCV_CORNER_SHIFT":
        return opencv_corner_shift()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

#: edge of the black square in cells (data bits plus the one-cell black border)
CELLS = {"16h5": 6, "25h9": 7, "36h10": 8, "36h11": 8}

#: pupil detections with a lower decision margin (or any bit corrected) are dropped
PUPIL_MIN_MARGIN = 20.0

REFINES = ("edges", "subpix", "apriltag", "none")
BACKENDS = ("opencv", "pupil")


def single_threaded_opencv() -> None:
    """Keep OpenCV to one thread in this process: detection runs one process per core, and
    OpenCV's own threads would oversubscribe them (a worker-process initializer)."""
    cv2 = optional_import("cv2", "AprilTag detection")

    cv2.setNumThreads(1)


def family_name(family: str) -> str:
    """Normalise ``'tag36h11'``, ``'36h11'``, ``'36H11'`` to ``'36h11'``; reject others."""
    f = str(family).lower().removeprefix("tag")
    if f not in FAMILIES:
        raise CamsmoothError(f"unknown tag family {family!r}; one of {', '.join(FAMILIES)}")
    return f


def opencv_dictionary(family: str) -> Any:
    """OpenCV's predefined dictionary (``cv2.aruco.Dictionary``) of an AprilTag family."""
    cv2 = optional_import("cv2", "AprilTag detection")

    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, FAMILIES[family_name(family)]))


def to_gray(image: NDArray[Any]) -> NDArray[np.uint8]:
    """A grey uint8 image from grey, BGR or BGRA input (other dtypes are rescaled)."""
    a = np.asarray(image)
    if a.ndim == 2 and a.dtype == np.uint8:
        return np.ascontiguousarray(a)
    cv2 = optional_import("cv2", "AprilTag detection")

    if a.ndim == 3:
        a = cv2.cvtColor(a, cv2.COLOR_BGRA2GRAY if a.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
    if a.dtype != np.uint8:
        a = cv2.convertScaleAbs(a, alpha=255.0 / max(float(a.max()), 1.0))
    return np.ascontiguousarray(a)


@dataclass
class TagDetector:
    """A picklable detector configuration; the backend object is built on first use.

    ``family``: one of :data:`FAMILIES`; ``backend``: ``opencv`` or ``pupil``;
    ``refine`` (OpenCV only): ``edges``, ``subpix``, ``apriltag`` or ``none``; ``decimate``: the
    quad-detection decimation (OpenCV ``aprilTagQuadDecimate`` / pupil ``quad_decimate``).
    """

    family: str = "36h11"
    backend: str = "opencv"
    refine: str = "edges"
    decimate: float = 1.0
    threads: int = 1
    _impl: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.family = family_name(self.family)
        if self.backend not in BACKENDS:
            raise CamsmoothError(f"unknown detector {self.backend!r}; one of {', '.join(BACKENDS)}")
        if self.refine not in REFINES:
            raise CamsmoothError(f"unknown refinement {self.refine!r}; one of {', '.join(REFINES)}")
        if not self.decimate >= 1.0:
            raise CamsmoothError(f"decimation must be >= 1, got {self.decimate}")

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_impl"] = None  # cv2 / pupil objects do not pickle; rebuilt in each worker
        return state

    def _build(self) -> Any:
        if self.backend == "pupil":
            pupil_apriltags = optional_import("pupil_apriltags", "the pupil detector")
            if self.family == "36h10":
                raise CamsmoothError("pupil-apriltags has no 36h10 family; use `TagDetector(backend)` opencv")
            return pupil_apriltags.Detector(
                families="tag" + self.family, nthreads=self.threads,
                quad_decimate=float(self.decimate), refine_edges=True,
            )
        cv2 = optional_import("cv2", "AprilTag detection")

        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = {
            "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
            "edges": cv2.aruco.CORNER_REFINE_SUBPIX,
            "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
            "none": cv2.aruco.CORNER_REFINE_NONE,
        }[self.refine]
        params.aprilTagQuadDecimate = float(self.decimate)
        return cv2.aruco.ArucoDetector(opencv_dictionary(self.family), params)

    def detect(self, image: NDArray[Any]) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Tags in ``image``: ``(ids (M,), corners (M, 4, 2))``, sorted by id (camsmooth order)."""
        if self._impl is None:
            self._impl = self._build()
        gray = to_gray(image)
        if self.backend == "pupil":
            # pupil reports weak and error-corrected decodes that OpenCV would drop
            found = [d for d in self._impl.detect(gray)
                     if d.hamming == 0 and d.decision_margin >= PUPIL_MIN_MARGIN]
            ids = np.array([d.tag_id for d in found], dtype=np.int64)
            corners = np.array([d.corners for d in found], dtype=np.float64).reshape(-1, 4, 2)
            corners = corners[:, [3, 2, 1, 0]] - 0.5  # BL,BR,TR,TL edge coords -> TL..BL centres
        else:
            cs, ids_cv, _ = self._impl.detectMarkers(gray)
            if ids_cv is None or len(cs) == 0:
                return np.zeros(0, np.int64), np.zeros((0, 4, 2))
            ids = ids_cv.reshape(-1).astype(np.int64)
            corners = np.array(cs, dtype=np.float64).reshape(-1, 4, 2)
            corners = np.roll(corners, -opencv_corner_shift(), axis=1)
            if self.refine == "apriltag":
                corners -= 0.5
            elif self.refine == "edges":
                from camsmooth.apriltag.edges import refine_edges

                corners = refine_edges(gray, corners, cells=CELLS[self.family])
        order = np.argsort(ids, kind="stable")
        return ids[order], corners[order]
