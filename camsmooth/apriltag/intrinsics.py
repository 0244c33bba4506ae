"""Camera intrinsics files -> :class:`camsmooth.Camera` (pixels; OpenCV distortion order).

Read:

* OpenCV YAML or JSON, as written by ``cv2.FileStorage`` or by hand: ``camera_matrix``
  (or ``K``; a 3x3 matrix, a ``!!opencv-matrix`` node or 9 numbers), ``distortion_coefficients``
  (or ``dist_coeffs``, ``distortion``, ``D``; OpenCV order ``k1 k2 p1 p2 [k3 ...]``),
  ``image_width`` / ``image_height`` (or ``width`` / ``height``);
* PhotonVision calibration JSON: ``cameraIntrinsics.data`` (row-major 3x3),
  ``distCoeffs.data`` (``cameraExtrinsics.data`` in files of PhotonVision 2020, which
  stored the distortion under that name) and ``resolution.width`` / ``height``;
* COLMAP ``cameras.txt`` or ``cameras.bin``, or a model folder holding one (also in
  ``sparse/0``): the first camera; models SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL,
  OPENCV, FULL_OPENCV.

Without an image size, pass ``image_size=(width, height)`` (the detect command uses the first
frame's size).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.io.text import read_json_object
from camsmooth.lazy import optional_import
from camsmooth.trajectory import Camera

__all__ = ["read_intrinsics", "write_intrinsics", "camera_to_opencv"]

_K_KEYS = ("camera_matrix", "K", "intrinsic_matrix", "cameraMatrix", "cameraIntrinsics")
_D_KEYS = ("distortion_coefficients", "dist_coeffs", "distortion", "D", "distCoeffs")
_W_KEYS = ("image_width", "width")
_H_KEYS = ("image_height", "height")


def _colmap(path: Path, image_size: tuple[int, int] | None) -> Camera:
    text = path.read_text(encoding="utf-8")
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        return _colmap_camera(line.split(), path, lineno)
    raise InputError("no camera in the file", path)


def _colmap_binary(path: Path) -> Camera:
    """The first camera of a COLMAP ``cameras.bin`` (walked whole first, so a truncated or
    padded file is refused by name)."""
    import struct

    from camsmooth.lazy import import_pycolmap

    pycolmap = import_pycolmap()

    from camsmooth.io.colmap.binary import check_cameras_file

    check_cameras_file(path)
    data = path.read_bytes()
    if struct.unpack_from("<Q", data, 0)[0] == 0:
        raise InputError("no camera in the file", path)
    cid, model_id, w, h = struct.unpack_from("<iiQQ", data, 8)
    model = pycolmap.CameraModelId(model_id).name
    n = len(pycolmap.Camera.create_from_model_id(0, pycolmap.CameraModelId(model_id), 1.0, 1, 1).params)
    params = struct.unpack_from(f"<{n}d", data, 32)
    return _colmap_camera([str(cid), model, str(w), str(h), *map(repr, params)], path, None)


def _colmap_camera(f: list[str], path: Path, lineno: int | None) -> Camera:
    """A camera from the fields of a ``cameras.txt`` line: ID MODEL WIDTH HEIGHT PARAMS..."""
    if len(f) < 5:
        raise InputError("expected 'CAMERA_ID MODEL WIDTH HEIGHT PARAMS...'", path, lineno)
    model = f[1]
    try:
        w, h = int(f[2]), int(f[3])
        p = [float(v) for v in f[4:]]
    except ValueError:
        raise InputError("non-numeric camera size or parameter", path, lineno) from None
    need = {"SIMPLE_PINHOLE": 3, "PINHOLE": 4, "SIMPLE_RADIAL": 4, "RADIAL": 5,
            "OPENCV": 8, "FULL_OPENCV": 12}
    if model not in need:
        raise InputError(f"camera model {model} not supported (one of {', '.join(need)})",
                         path, lineno)
    if len(p) != need[model]:
        raise InputError(f"{model} needs {need[model]} parameters, found {len(p)}",
                         path, lineno)
    if model == "SIMPLE_PINHOLE":
        fx = fy = p[0]
        cx, cy, dist = p[1], p[2], ()
    elif model == "PINHOLE":
        fx, fy, cx, cy = p
        dist = ()
    elif model == "SIMPLE_RADIAL":
        fx = fy = p[0]
        cx, cy, dist = p[1], p[2], (p[3], 0.0, 0.0, 0.0)
    elif model == "RADIAL":
        fx = fy = p[0]
        cx, cy, dist = p[1], p[2], (p[3], p[4], 0.0, 0.0)
    elif model == "OPENCV":
        fx, fy, cx, cy = p[:4]
        dist = tuple(p[4:8])
    else:  # FULL_OPENCV: k1 k2 p1 p2 k3 k4 k5 k6
        fx, fy, cx, cy = p[:4]
        dist = tuple(p[4:12])
    return _camera(w, h, fx, fy, cx, cy, dist, model, path)


def _camera(w: float, h: float, fx: float, fy: float, cx: float, cy: float,
            dist: tuple[float, ...], model: str, path: Path) -> Camera:
    try:
        if float(w) != int(float(w)) or float(h) != int(float(h)):
            raise InputError(f"image size {w} x {h} is not whole pixels", path)
        return Camera(int(w), int(h), float(fx), float(fy), float(cx), float(cy),
                      model if dist else "PINHOLE", tuple(float(d) for d in dist))
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None


def _matrix(node: Any, n: int | None, what: str, path: Path) -> np.ndarray:
    if isinstance(node, dict) and "data" in node:
        node = node["data"]
    try:
        a = np.array(node, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} is not a list of numbers", path) from None
    if n is not None and a.size != n:
        raise InputError(f"{what} needs {n} numbers, found {a.size}", path)
    if not np.isfinite(a).all():
        raise InputError(f"{what} has NaN or infinite values", path)
    return a


def _from_mapping(doc: dict[str, Any], path: Path, image_size: tuple[int, int] | None) -> Camera:
    k_key = next((k for k in _K_KEYS if k in doc), None)
    if k_key is None:
        raise InputError(f"no camera matrix (looked for {', '.join(_K_KEYS)})", path)
    k = _matrix(doc[k_key], 9, k_key, path).reshape(3, 3)
    d_key = next((k for k in _D_KEYS if k in doc), None)
    if d_key is None and k_key == "cameraIntrinsics" and "cameraExtrinsics" in doc:
        d_key = "cameraExtrinsics"  # PhotonVision 2020 stored the distortion under this name
    dist = tuple(_matrix(doc[d_key], None, d_key, path)) if d_key else ()
    if dist and not any(dist):
        dist = ()
    if dist and len(dist) not in (4, 5, 8, 12, 14):
        raise InputError(f"{d_key} needs 4, 5, 8, 12 or 14 coefficients, found {len(dist)}", path)
    size = doc.get("resolution") if isinstance(doc.get("resolution"), dict) else doc  # PhotonVision
    w = next((size[k] for k in _W_KEYS if k in size), None)
    h = next((size[k] for k in _H_KEYS if k in size), None)
    if w is None or h is None:
        if image_size is None:
            raise InputError("no image size (image_width, image_height) in the file", path)
        w, h = image_size
    if abs(k[0, 1]) > 1e-9 * abs(k[0, 0]) or not np.allclose(k[2], [0, 0, 1]):
        raise InputError("camera matrix must be [[fx,0,cx],[0,fy,cy],[0,0,1]]", path)
    return _camera(w, h, k[0, 0], k[1, 1], k[0, 2], k[1, 2], dist, "OPENCV", path)


def _opencv_message(exc: BaseException) -> str:
    """OpenCV's own words from one of its errors, on one line (cv2 wraps its parse errors in
    a SystemError and prefixes the source file)."""
    cause = exc.__cause__ or exc.__context__ or exc
    return str(cause).strip().split("error: ")[-1].replace("\n", " ")


def _opencv_yaml(path: Path, image_size: tuple[int, int] | None) -> Camera:
    cv2 = optional_import("cv2", "reading OpenCV calibration files")

    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:
        raise InputError(f"not a readable OpenCV YAML file ({_opencv_message(exc)})", path) from None
    try:
        if not fs.isOpened():
            raise InputError("not a readable OpenCV YAML file", path)
        doc: dict[str, Any] = {}
        for key in (*_K_KEYS, *_D_KEYS, *_W_KEYS, *_H_KEYS):
            node = fs.getNode(key)
            if node.empty():
                continue
            if node.isMap() or node.isSeq() or node.type() == cv2.FILE_NODE_NONE:
                try:
                    m = node.mat()
                except (cv2.error, SystemError) as exc:  # e.g. rows x cols not matching its data
                    raise InputError(f"{key}: not a matrix ({_opencv_message(exc)})", path) from None
                if m is None and node.isSeq():
                    m = [node.at(i).real() for i in range(node.size())]
                doc[key] = np.asarray(m).tolist() if m is not None else None
            else:
                doc[key] = node.real()
        doc = {k: v for k, v in doc.items() if v is not None}
    finally:
        fs.release()
    return _from_mapping(doc, path, image_size)


def read_intrinsics(path: str | os.PathLike[str],
                    image_size: tuple[int, int] | None = None) -> Camera:
    """Read a camera from an OpenCV YAML/JSON file or a COLMAP ``cameras.txt``."""
    path = Path(path)
    if path.is_dir():  # a COLMAP model folder
        found = [f for d in (path, path / "sparse" / "0") for f in (d / "cameras.bin", d / "cameras.txt")
                 if f.is_file()]
        if not found:
            raise InputError("a folder, but no COLMAP cameras.bin or cameras.txt in it (nor in sparse/0)",
                             path)
        path = found[0]
    if not path.is_file():
        raise InputError("no such intrinsics file", path)
    if path.suffix.lower() == ".bin":
        return _colmap_binary(path)
    try:
        head = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError("not a text file (cameras.bin? use cameras.txt)", path) from None
    if path.suffix.lower() == ".json":
        doc = read_json_object(path, "intrinsics file")
        if "fx" in doc and "width" in doc:  # camsmooth Camera dict
            try:
                return Camera.from_dict(doc)
            except (TypeError, CamsmoothError) as exc:
                raise InputError(f"bad camera: {exc}", path) from None
        return _from_mapping(doc, path, image_size)
    if path.suffix.lower() in (".yaml", ".yml", ".xml") or head.lstrip().startswith("%YAML"):
        return _opencv_yaml(path, image_size)
    return _colmap(path, image_size)


def camera_to_opencv(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """``(K (3, 3), dist (N,))`` for OpenCV calls (``dist`` empty-safe: zeros(4))."""
    d = np.array(camera.distortion, dtype=np.float64) if camera.distortion else np.zeros(4)
    return camera.K, d


def write_intrinsics(camera: Camera, path: str | os.PathLike[str]) -> None:
    """Write an OpenCV-style YAML file (readable by ``cv2.FileStorage`` and this module)."""
    from camsmooth.io.atomic import write_text

    k = camera.K.reshape(-1)
    d = list(camera.distortion) or [0.0, 0.0, 0.0, 0.0, 0.0]
    text = (
        "%YAML:1.0\n---\n"
        f"image_width: {camera.width}\nimage_height: {camera.height}\n"
        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
        f"   data: [ {', '.join(repr(float(v)) for v in k)} ]\n"
        "distortion_coefficients: !!opencv-matrix\n"
        f"   rows: 1\n   cols: {len(d)}\n   dt: d\n"
        f"   data: [ {', '.join(repr(float(v)) for v in d)} ]\n"
    )
    write_text(path, text)
