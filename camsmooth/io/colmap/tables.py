"""What the files of a COLMAP model say, as tables, before pycolmap reads them.

Both walkers (:mod:`.binary`, :mod:`.text_files`) fill these; :mod:`.values` checks them.
Poses are as the file writes them: ``q`` wxyz ``(n, 4)`` (not normalised), ``t`` ``(n, 3)``.
Sensor types are COLMAP's ``SensorType`` numbers (``CAMERA`` is 0; words in text files).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["PoseTable", "ImageTable", "RigTable", "FrameTable"]


_CAMERA = 0  # COLMAP's SensorType::CAMERA (binary); "CAMERA" in text files


@dataclass(frozen=True)
class PoseTable:
    """One pose per record as the file writes it (``q`` wxyz ``(n, 4)``, ``t`` ``(n, 3)``;
    not normalised), with the text line of each record (``None`` for binary files)."""

    path: Path
    q: np.ndarray
    t: np.ndarray
    lines: np.ndarray | None = None

    def line(self, i: int) -> int | None:
        return None if self.lines is None else int(self.lines[i])


@dataclass(frozen=True)
class ImageTable:
    """images.bin/.txt: ids, camera ids, names and ``cam_from_world`` poses."""

    ids: np.ndarray
    camera_ids: np.ndarray
    names: tuple[str, ...]
    poses: PoseTable


@dataclass(frozen=True)
class RigTable:
    """rigs.bin/.txt, one row per sensor (reference sensors too, with ``has_pose`` false):
    the rig id, sensor type and id, and ``sensor_from_rig``."""

    rig_ids: np.ndarray
    types: np.ndarray
    sensor_ids: np.ndarray
    has_pose: np.ndarray
    poses: PoseTable


@dataclass(frozen=True)
class FrameTable:
    """frames.bin/.txt: ids, rig ids and ``rig_from_world`` per frame; then one row per data
    id: the frame's row index, sensor type, sensor id and data id (an image id for a camera)."""

    ids: np.ndarray
    rig_ids: np.ndarray
    poses: PoseTable
    data_frame: np.ndarray
    data_type: np.ndarray
    data_sensor: np.ndarray
    data_id: np.ndarray


def _rows(a: list, dtype: object, width: int | None = None) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    return out.reshape(-1, width) if width else out.reshape(-1)
