"""camsmooth JSON: a trajectory with names, intrinsics and metadata, losslessly.

Layout (``format`` and ``version`` identify it)::

    {"format": "camsmooth-trajectory", "version": 1,
     "conventions": {"quaternion": "wxyz", "pose": "world_from_cam", "camera_axes": "opencv",
                     "time": "seconds"},
     "cameras": [ {width, height, fx, fy, cx, cy, model, distortion}, ... ],
     "poses": [ {"t": s, "q": [w, x, y, z], "p": [x, y, z], "name": str?, "camera": index?} ],
     "metadata": {...},
     "time_origin": {"seconds": s} | {"nanoseconds": n}}    (absent: times are absolute)

``t`` counts from ``time_origin`` (see :mod:`camsmooth.timebase`). Floats are written
with ``repr`` (shortest round-trip), so reading back is exact.

``metadata`` is the record of where the poses came from: the trajectory's free-form
``metadata`` and, as the keys these files have always held them under, its typed records:
the COLMAP ``import_report`` (:meth:`~camsmooth.io.reports.ImportReport.to_dict`), the
``image_ids`` and the ``repeated_rows`` count. Reading gives the report and the image ids
back as the trajectory's typed fields (the repeated rows' poses are not in the file).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.io.atomic import atomic_path
from camsmooth.io.reports import ImportReport
from camsmooth.io.text import finite_json, read_json_object
from camsmooth.timebase import TimeOrigin
from camsmooth.trajectory import Camera, Trajectory

FORMAT = "camsmooth-trajectory"
VERSION = 1


def to_json_dict(traj: Trajectory) -> dict[str, Any]:
    cams: list[Camera] = []
    index: dict[Camera, int] = {}
    poses = []
    for i in range(len(traj)):
        pose: dict[str, Any] = {
            "t": float(traj.times[i]),
            "q": [float(v) for v in traj.quaternions[i]],
            "p": [float(v) for v in traj.positions[i]],
        }
        if traj.names is not None:
            pose["name"] = traj.names[i]
        if traj.cameras is not None:
            cam = traj.cameras[i]
            if cam not in index:
                index[cam] = len(cams)
                cams.append(cam)
            pose["camera"] = index[cam]
        poses.append(pose)
    return {
        "format": FORMAT,
        "version": VERSION,
        "conventions": {
            "quaternion": "wxyz",
            "pose": "world_from_cam",
            "camera_axes": "opencv (x right, y down, z forward)",
            "time": "seconds",
        },
        "cameras": [c.to_dict() for c in cams],
        "poses": poses,
        "metadata": _jsonable(_record(traj)),
        **({} if traj.time_origin.is_zero else {"time_origin": traj.time_origin.to_dict()}),
    }


def _record(traj: Trajectory) -> dict[str, Any]:
    """The file's ``metadata`` object: the import report's keys first (in their order), then
    the free-form metadata, then the image ids and the repeated rows' count."""
    record: dict[str, Any] = {}
    if traj.import_report is not None:
        record.update(traj.import_report.to_dict())
    record.update(traj.metadata)
    if traj.image_ids is not None:
        record["image_ids"] = list(traj.image_ids)
    if traj.repeated_rows is not None:
        record["repeated_rows"] = traj.repeated_rows.to_dict()
    return record


def _typed(meta: dict[str, Any], n: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(metadata, typed fields)`` from a file's ``metadata`` object (see :func:`_record`):
    the import report and ``n`` image ids lifted out; the report's own keys but ``format``,
    ``source`` and ``layout`` (where the poses came from) leave the metadata."""
    meta = dict(meta)
    typed: dict[str, Any] = {}
    report = ImportReport.from_record(meta)
    if report is not None:
        typed["import_report"] = report
        for key in report.to_dict():
            if key not in ("format", "source", "layout"):
                meta.pop(key, None)
    ids = meta.get("image_ids")
    if isinstance(ids, list) and len(ids) == n and all(isinstance(i, int) for i in ids):
        typed["image_ids"] = meta.pop("image_ids")
    return meta, typed


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if hasattr(obj, "to_dict"):
        return _jsonable(obj.to_dict())
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    return str(obj)


def from_json_dict(d: dict[str, Any], path: object = "<json>") -> Trajectory:
    if d.get("format") != FORMAT:
        raise InputError(f"not a camsmooth trajectory (format={d.get('format')!r})", path)
    version = d.get("version", VERSION)  # a hand-made file may leave it out
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= VERSION:
        newer = " (written by a newer camsmooth?)" if isinstance(version, int) and version > VERSION else ""
        raise InputError(f"'version' is {version!r}; this camsmooth reads version {VERSION}{newer}", path)
    try:
        cams = [Camera.from_dict(c) for c in d.get("cameras", [])]
        poses = d["poses"]
        if not poses:
            raise InputError("no poses", path)
        times = [p["t"] for p in poses]
        quats = [p["q"] for p in poses]
        pos = [p["p"] for p in poses]
        names = [p["name"] for p in poses] if all("name" in p for p in poses) else None
        cameras = None
        if cams and all("camera" in p for p in poses):
            for i, p in enumerate(poses):  # Python takes -1 and True as indices; the file does not
                k = p["camera"]
                if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < len(cams):
                    raise InputError(f"poses[{i}].camera: {k!r} is not the index of one of its "
                                     f"{len(cams)} cameras (0 to {len(cams) - 1})", path)
            cameras = [cams[p["camera"]] for p in poses]
    except (KeyError, IndexError, TypeError) as exc:
        raise InputError(f"malformed camsmooth JSON ({type(exc).__name__}: {exc})", path) from None
    try:
        origin = TimeOrigin.from_dict(d["time_origin"]) if "time_origin" in d else None
        meta, typed = _typed(d.get("metadata", {}), len(times))
        return Trajectory(times, quats, pos, names=names, cameras=cameras, metadata=meta,
                          time_origin=origin, **typed)
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None


def read_json(path: str | os.PathLike[str]) -> Trajectory:
    path = Path(path)
    return from_json_dict(read_json_object(path), path)


def write_json(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """Write ``traj`` as camsmooth JSON, atomically; a NaN or infinity anywhere (in
    ``metadata``, say) is refused, naming its key: JSON has no literal for it."""
    d = to_json_dict(traj)
    _, bad = finite_json(d)
    if bad:
        raise CamsmoothError(f"{path}: {bad[0]} is NaN or infinite, which JSON cannot hold"
                             f"{f' ({len(bad)} such values)' if len(bad) > 1 else ''}: nothing was written")
    text = json.dumps(d, indent=1, allow_nan=False)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")
