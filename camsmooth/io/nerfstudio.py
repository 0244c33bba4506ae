"""nerfstudio and instant-ngp files: ``camera_path.json`` (for ``ns-render camera-path``) and
``transforms.json`` (the data format), with nerfstudio's chain of world transforms.

Camera axes. camsmooth is OpenCV (x right, y down, z forward); nerfstudio and instant-ngp are
OpenGL (x right, y up, z backwards): ``R_gl = R_cv F`` with ``F = diag(1, -1, -1)``.

The world chain. A point ``x`` of the COLMAP world reaches the world a trained nerfstudio
model renders in through two maps::

    x_T = a A x                      transforms.json world  (ns-process-data)
    x_N = s (D_R x_T + D_t)          model world            (ns-train's dataparser)

* ``A`` is ``applied_transform`` (3x4) recorded in transforms.json; ns-process-data uses the
  axis permutation ``(x, y, z) -> (x, z, -y)`` unless run with
  ``--keep-original-world-coordinate`` (then no ``applied_transform``, ``A = I``); ``a`` is
  ``applied_scale`` (default 1).
* ``D = [D_R | D_t]`` (``transform``) and ``s`` (``scale``) are in
  ``outputs/.../dataparser_transforms.json``: auto-orientation, centring and scaling.
  Current nerfstudio stores ``D`` already composed with ``A`` (and ``s`` with ``a``), so
  that it maps the COLMAP world straight to the model world: ``x_N = s (D_R x + D_t)``.
  Older versions stored the part after the transforms.json world only. With both files
  given, camsmooth tells the two apart by which of them reproduces nerfstudio's own
  normalisation of the training cameras (centred, largest coordinate 1; see
  :func:`nerfstudio_world`).

A camera pose ``(R_wc, c)`` of the COLMAP world maps to ``camera_to_world`` of the model
world as ``[[W_R R_wc F, W(c)], [0, 0, 0, 1]]`` where ``W`` is the composed similarity and
``W_R`` its rotation. ``ns-render`` then uses ``fx = fy = (H / 2) / tan(fov / 2)`` (``fov``
vertical, degrees) and the principal point at the image centre.
"""

from __future__ import annotations

import json
import math
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.geometry import rotations as rt
from camsmooth.io.atomic import atomic_path
from camsmooth.io.text import read_json_object
from camsmooth.timebase import TimeOrigin
from camsmooth.trajectory import Camera, Trajectory

__all__ = [
    "GL_FROM_CV",
    "NS_PROCESS_DATA_TRANSFORM",
    "nerfstudio_world",
    "NerfstudioRun",
    "read_ns_config",
    "viewer_keys",
    "load_applied_transform",
    "load_dataparser_transform",
    "gl_camera_to_world",
    "camera_path_dict",
    "write_nerfstudio",
    "read_camera_path",
    "transforms_dict",
    "write_transforms",
    "read_transforms",
]

GL_FROM_CV = np.diag([1.0, -1.0, -1.0])
"""Right-multiply an OpenCV camera rotation by this to get the OpenGL one (and back)."""

NS_PROCESS_DATA_TRANSFORM = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
"""ns-process-data's ``applied_transform`` for COLMAP data: ``(x, y, z) -> (x, z, -y)``."""


# -- similarity transforms as 4x4 matrices [[s R, s t], [0, 1]] -------------------------------


def _as4(m: ArrayLike, what: str, path: object) -> NDArray[np.float64]:
    try:
        a = np.asarray(m, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{what} must be a finite 3x4 or 4x4 matrix of numbers", path) from None
    if a.shape == (3, 4):
        a = np.vstack([a, [0.0, 0.0, 0.0, 1.0]])
    if a.shape != (4, 4) or not np.isfinite(a).all():
        raise InputError(f"{what} must be a finite 3x4 or 4x4 matrix, got shape {a.shape}", path)
    return a


def _split(m: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """``(scale, rotation)`` of a similarity ``[[s R, s t], [0, 1]]``; raises otherwise."""
    lin = m[:3, :3]
    det = float(np.linalg.det(lin))
    if not det > 0:
        raise CamsmoothError(f"world transform is not a proper similarity (det {det:.3g})")
    s = det ** (1.0 / 3.0)
    R = lin / s
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6:
        raise CamsmoothError("world transform is not a similarity (rotation part not orthogonal)")
    return s, R


def _read_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    return read_json_object(path)


def load_applied_transform(transforms: str | os.PathLike[str] | dict[str, Any],
                           path: object = None) -> NDArray[np.float64] | None:
    """``a A`` (4x4) from a transforms.json (path or dict), or ``None`` when it has neither
    ``applied_transform`` nor ``applied_scale``."""
    d = transforms if isinstance(transforms, dict) else _read_json(transforms)
    where = path if path is not None else transforms if not isinstance(transforms, dict) else None
    if "applied_transform" not in d and "applied_scale" not in d:
        return None
    A = _as4(d.get("applied_transform", np.eye(4)[:3]), "applied_transform", where)
    try:
        a = float(d.get("applied_scale", 1.0))
    except (TypeError, ValueError):
        raise InputError("applied_scale must be a number", where) from None
    if not (math.isfinite(a) and a > 0):
        raise InputError(f"applied_scale must be positive, got {a}", where)
    S = np.diag([a, a, a, 1.0])
    return S @ A


def load_dataparser_transform(path: str | os.PathLike[str]) -> NDArray[np.float64]:
    """``[[s D_R, s D_t], [0, 1]]`` from a dataparser_transforms.json."""
    d = _read_json(path)
    if "transform" not in d or "scale" not in d:
        raise InputError("not a dataparser_transforms.json: needs 'transform' and 'scale'", path)
    D = _as4(d["transform"], "transform", path)
    try:
        s = float(d["scale"])
    except (TypeError, ValueError):
        raise InputError("scale must be a number", path) from None
    if not (math.isfinite(s) and s > 0):
        raise InputError(f"scale must be positive, got {s}", path)
    out = D.copy()
    out[:3, :] *= s
    try:
        _split(out)
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None
    return out


def _frame_matrices(d: dict[str, Any], path: object) -> NDArray[np.float64]:
    frames = d.get("frames")
    if not isinstance(frames, list):
        raise InputError("transforms.json needs a 'frames' list", path)
    out = []
    for i, f in enumerate(frames):
        try:
            out.append(_as4(f["transform_matrix"], f"frame {i}: transform_matrix", path))
        except (KeyError, TypeError):
            raise InputError(f"frame {i} has no transform_matrix", path) from None
    return np.array(out).reshape(-1, 4, 4)


def _normalisation_misfit(centres: NDArray[np.float64]) -> float:
    """How far camera centres are from nerfstudio's default normalisation (mean 0 with
    ``center_method="poses"``, largest absolute coordinate 1 with ``auto_scale_poses``)."""
    big = float(np.abs(centres).max())
    if big == 0:
        return math.inf
    return float(np.linalg.norm(centres.mean(axis=0))) / big + abs(big - 1.0)


def nerfstudio_world(
    transforms: str | os.PathLike[str] | None = None,
    dataparser_transforms: str | os.PathLike[str] | None = None,
    *,
    legacy: bool | None = None,
) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """``(W, info)``: the 4x4 similarity from the COLMAP world to the target world.

    * neither file: ``W = I`` (the COLMAP world, OpenGL camera axes);
    * ``transforms`` only: the transforms.json world, ``W = a A``;
    * ``dataparser_transforms`` only: the model world, ``W = s D`` (current nerfstudio);
    * both: ``W = s D`` or, for an older nerfstudio whose ``D`` starts from the
      transforms.json world, ``W = s D a A``. ``legacy`` forces the choice; by default the
      one under which the transforms.json frames land centred with largest coordinate 1
      (nerfstudio's default normalisation) is taken, and recorded in ``info``.
    """
    info: dict[str, Any] = {"transforms": None, "dataparser_transforms": None}
    W = np.eye(4)
    A = None
    tdict = None
    if transforms is not None:
        tdict = _read_json(transforms)
        A = load_applied_transform(tdict, transforms)
        info["transforms"] = str(transforms)
        info["applied_transform"] = None if A is None else A.tolist()
    if dataparser_transforms is None:
        if A is not None:
            W = A
        return W, info
    D = load_dataparser_transform(dataparser_transforms)
    info["dataparser_transforms"] = str(dataparser_transforms)
    if A is None:
        info["chain"] = "dataparser"
        return D, info
    if legacy is None:
        mats = _frame_matrices(tdict, transforms)
        if len(mats) == 0:
            legacy = False
        else:
            c_T = mats[:, :, 3]
            modern = (D @ np.linalg.inv(A) @ c_T.T).T[:, :3]
            old = (D @ c_T.T).T[:, :3]
            legacy = _normalisation_misfit(old) < _normalisation_misfit(modern)
            info["misfit_modern"] = _normalisation_misfit(modern)
            info["misfit_legacy"] = _normalisation_misfit(old)
    info["chain"] = "dataparser o applied (legacy nerfstudio)" if legacy else "dataparser"
    return (D @ A if legacy else D), info


def gl_camera_to_world(traj: Trajectory, world: ArrayLike | None = None) -> NDArray[np.float64]:
    """``(N, 4, 4)`` OpenGL camera_to_world matrices of ``traj`` in ``W``'s target world."""
    W = np.eye(4) if world is None else np.asarray(world, dtype=np.float64)
    _, WR = _split(W)
    out = np.zeros((len(traj), 4, 4))
    out[:, :3, :3] = WR @ traj.rotation_matrices() @ GL_FROM_CV
    out[:, :3, 3] = traj.positions @ W[:3, :3].T + W[:3, 3]
    out[:, 3, 3] = 1.0
    return out


def _from_gl(times: ArrayLike, c2w: NDArray[np.float64], world: NDArray[np.float64] | None,
             **kwargs: Any) -> Trajectory:
    """Inverse of :func:`gl_camera_to_world`: OpenCV world_from_cam in the COLMAP world."""
    W = np.eye(4) if world is None else world
    s, WR = _split(W)
    Winv = np.linalg.inv(W)
    rt.check_rotation_matrices(c2w[:, :3, :3], "camera")
    R = rt.orthonormalize(c2w[:, :3, :3])
    R_cv = WR.T @ R @ GL_FROM_CV
    c = c2w[:, :3, 3] @ Winv[:3, :3].T + Winv[:3, 3]
    return Trajectory(times, rt.quat_from_matrix(R_cv), c, **kwargs)


# -- a trained model's outputs folder: config.yml ----------------------------------------------

VIEWER_DEFAULT_FOV_DEG = 75.0
"""The viewer's "Default FOV" slider at start (nerfstudio/viewer/render_panel.py)."""

# Where config.yml names the data, in the order the datamanager reads them: ns-train copies
# its top-level `--data` into the datamanager's, which overrides the dataparser's.
_DATA_KEYS = ("pipeline.datamanager.data", "data", "pipeline.datamanager.dataparser.data")
_YAML_KEY = re.compile(r"( *)([A-Za-z_][A-Za-z0-9_]*):(?: +(.*))?$")
_YAML_ITEM = re.compile(r"( *)-(?: +(.*))?$")
_YAML_PATH_TAG = re.compile(r"!!python/object/apply:pathlib\.(?:Pure)?(Posix|Windows)?Path(?: +(.*))?$")
_YAML_ESCAPES = {"0": "\0", "a": "\a", "b": "\b", "t": "\t", "n": "\n", "v": "\v", "f": "\f",
                 "r": "\r", "e": "\x1b", " ": " ", '"': '"', "/": "/", "\\": "\\", "N": "\x85",
                 "_": "\xa0", "L": "\u2028", "P": "\u2029"}


class _YamlPath(tuple):
    """A ``pathlib`` path as PyYAML dumps it: the tuple of its parts."""


class _YamlTag(str):
    """A tagged node other than a path (``!!python/object:CLASS`` gives ``CLASS``): its tag,
    as text; the object itself is never built."""


def _yaml_scalar(text: str, path: object, line: int) -> str:
    """A plain, 'single' or "double" quoted YAML scalar."""
    s = text.strip()
    if len(s) >= 2 and s[0] == s[-1] == "'":
        return s[1:-1].replace("''", "'")
    if len(s) >= 2 and s[0] == s[-1] == '"':
        out, i, body = [], 0, s[1:-1]
        while i < len(body):
            c = body[i]
            if c != "\\":
                out.append(c)
                i += 1
                continue
            e = body[i + 1 : i + 2]
            width = {"x": 2, "u": 4, "U": 8}.get(e)
            if width:
                try:
                    out.append(chr(int(body[i + 2 : i + 2 + width], 16)))
                except ValueError:
                    raise InputError(f"bad escape in {s}", path, line) from None
                i += 2 + width
            elif e in _YAML_ESCAPES:
                out.append(_YAML_ESCAPES[e])
                i += 2
            else:
                raise InputError(f"bad escape in {s}", path, line)
        return "".join(out)
    return s


def _yaml_flow_list(text: str, path: object, line: int) -> list[str]:
    """``[a, 'b', "c"]`` (one line) as its scalars."""
    s = text.strip()
    if not (s.startswith("[") and s.endswith("]")):
        raise InputError(f"expected a list of path parts, got {s!r}", path, line)
    items, cur, quote = [], "", ""
    for c in s[1:-1]:
        if quote:
            cur += c
            quote = "" if c == quote else quote
        elif c in "'\"":
            cur += c
            quote = c
        elif c == ",":
            items.append(cur)
            cur = ""
        else:
            cur += c
    if cur.strip() or items:
        items.append(cur)
    return [_yaml_scalar(v, path, line) for v in items]


def _config_values(text: str, path: object) -> dict[str, tuple[Any, int]]:
    """The keys of a config.yml (PyYAML's dump of nerfstudio's config objects), by dotted
    name, with their values and line numbers: ``None`` for null, a :class:`_YamlPath` for a
    ``pathlib`` path, a :class:`_YamlTag` for any other tagged node (an object: the class
    after ``!!python/object:``), ``str`` for a scalar. Nothing is constructed or executed:
    the tags are only read, and anchors (``&id001``) and aliases (``*id001``) are followed
    for paths and scalars."""
    lines = text.splitlines()
    out: dict[str, tuple[Any, int]] = {}
    anchors: dict[str, Any] = {}
    stack: list[tuple[int, str]] = []
    i = 0
    while i < len(lines):
        raw = lines[i]
        i += 1
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        m = _YAML_KEY.fullmatch(raw)
        if m is None:
            continue  # the root tag, list items, the document markers
        indent, key, rest = len(m[1]), m[2], (m[3] or "").strip()
        while stack and stack[-1][0] >= indent:
            stack.pop()
        name = ".".join([k for _, k in stack] + [key])
        stack.append((indent, key))
        anchor = None
        if rest.startswith("&"):
            anchor, _, rest = rest.partition(" ")
            anchor, rest = anchor[1:], rest.strip()
        value: Any
        if rest.startswith("*"):
            value = anchors.get(rest[1:])
        elif rest in ("", "null", "~", "Null", "NULL"):
            value = None
        elif (tag := _YAML_PATH_TAG.fullmatch(rest)) is not None:
            if tag[2] is not None:
                parts = _yaml_flow_list(tag[2], path, i)
            else:  # block items, at the key's indent (PyYAML) or deeper
                parts = []
                while i < len(lines):
                    item = _YAML_ITEM.fullmatch(lines[i])
                    if item is None or len(item[1]) < indent:
                        break
                    i += 1
                    word = item[2] or ""
                    while i < len(lines) and lines[i].strip() and (
                            len(lines[i]) - len(lines[i].lstrip(" ")) > len(item[1])
                            and _YAML_ITEM.fullmatch(lines[i]) is None):
                        word += " " + lines[i].strip()  # a long scalar folded onto more lines
                        i += 1
                    parts.append(_yaml_scalar(word, path, i))
            value = _YamlPath(parts)
        elif rest.startswith("!!python/object:"):
            value = _YamlTag(rest[len("!!python/object:"):].strip())
        elif rest.startswith("!"):
            value = _YamlTag(rest)  # another tag: kept as text, never constructed
        else:
            value = _yaml_scalar(rest, path, i)
        if anchor is not None:
            anchors[anchor] = value
        out[name] = (value, i)
    return out


@dataclass(frozen=True)
class NerfstudioRun:
    """What a trained model's ``outputs/.../config.yml`` says about the world it renders in.

    ``config``: the config.yml; ``dataparser_transforms``: the ``dataparser_transforms.json``
    ns-train wrote beside it; ``data``: the dataset the dataparser read (a folder or a
    ``.json``), resolved to an existing path; ``transforms``: its ``transforms.json`` when it
    has one (the nerfstudio dataparser's; a COLMAP dataparser reads the model itself);
    ``data_key``: the config key ``data`` came from; ``dataparser``: the dataparser's config
    class (e.g. ``nerfstudio.data.dataparsers.colmap_dataparser.ColmapDataParserConfig``).
    """

    config: Path
    dataparser_transforms: Path
    data: Path
    transforms: Path | None
    data_key: str
    dataparser: str | None

    def to_dict(self) -> dict[str, Any]:
        tj = None if self.transforms is None else str(self.transforms)
        return {"config": str(self.config), "dataparser_transforms": str(self.dataparser_transforms),
                "data": str(self.data), "transforms": tj, "data_key": self.data_key,
                "dataparser": self.dataparser}


def read_ns_config(config: str | os.PathLike[str], *, cwd: str | os.PathLike[str] | None = None
                   ) -> NerfstudioRun:
    """The files of a trained nerfstudio model, from its ``config.yml`` (what
    ``ns-render --load-config`` takes), read without running any of it.

    ns-train writes ``config.yml`` and ``dataparser_transforms.json`` into one folder,
    ``{output_dir}/{experiment_name}/{method_name}/{timestamp}``. The dataset is the
    ``data`` path of ``pipeline.datamanager`` (else the top-level ``data``, else the
    dataparser's), relative to the folder ns-train ran in: that folder is found from the
    config's own place (the config's folder less those four parts), else ``cwd`` (default:
    the current folder). A missing or unreadable file, a missing key or a dataset that is
    not there is one :class:`InputError` naming the file and key.
    """
    from camsmooth.io.text import read_text

    cfg = Path(config)
    if cfg.is_dir():
        cfg = cfg / "config.yml"
    try:
        text = read_text(cfg, "config.yml", "no such file (give the config.yml of a trained model)")
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", cfg) from None
    values = _config_values(text, cfg)
    if not values:
        raise InputError("not a nerfstudio config.yml: no 'key: value' lines", cfg)
    dp_file = cfg.parent / "dataparser_transforms.json"
    if not dp_file.is_file():
        raise InputError(f"no dataparser_transforms.json beside it (ns-train writes {dp_file} when "
                         "training starts)", cfg)
    found = [(k, *values[k]) for k in _DATA_KEYS if k in values]
    if not found:
        raise InputError("no 'data' key (pipeline.datamanager.dataparser.data): not a nerfstudio "
                         "config.yml", cfg)
    named = [(k, v, line) for k, v, line in found if v is not None]
    if not named:
        raise InputError(f"'{found[0][0]}' is null: the config does not say which data it was "
                         "trained on", cfg, found[0][2])
    key, value, line = named[0]
    if isinstance(value, _YamlPath):
        data = Path(*value) if len(value) else Path(".")
    elif isinstance(value, str) and not isinstance(value, _YamlTag) and value:
        data = Path(value)
    else:
        raise InputError(f"'{key}' is not a path: {value!r}", cfg, line)
    candidates = [data] if data.is_absolute() else []
    if not data.is_absolute():
        root = _training_folder(cfg, values)
        candidates += ([root / data] if root is not None else []) + [Path(cwd or ".") / data]
    where = next((p for p in candidates if p.exists()), None)
    if where is None:
        tried = " nor ".join(str(p) for p in dict.fromkeys(candidates))
        raise InputError(f"'{key}' is {data}, which is not at {tried}: run from the folder ns-train "
                         "ran in, or give `dataparser_transforms` instead", cfg, line)
    tj = where if where.is_file() else where / "transforms.json"
    dataparser = values.get("pipeline.datamanager.dataparser", (None, 0))[0]
    return NerfstudioRun(cfg, dp_file, where, tj if tj.is_file() else None, key,
                         str(dataparser) if isinstance(dataparser, _YamlTag) else None)


def _training_folder(cfg: Path, values: dict[str, tuple[Any, int]]) -> Path | None:
    """The folder ns-train ran in: ``cfg``'s folder less ``output_dir / experiment_name /
    method_name / timestamp`` when it ends with them (``None`` otherwise)."""
    parts: list[str] = []
    for k in ("output_dir", "experiment_name", "method_name", "timestamp"):
        v = values.get(k, (None, 0))[0]
        if isinstance(v, _YamlPath):
            parts += list(v)
        elif isinstance(v, str) and not isinstance(v, _YamlTag):
            parts.append(v)
        else:
            return None
    rel = Path(*parts)
    if rel.is_absolute() or not rel.parts:
        return None
    here = cfg.parent.resolve()
    if here.parts[-len(rel.parts):] != rel.parts:
        return None
    return Path(*here.parts[: -len(rel.parts)])


# -- the viewer's keyframes ------------------------------------------------------------------


def viewer_keys(
    path: Any,
    *,
    duration: float | None = None,
    constant_speed: str | None = None,
    length_scale: float | None = None,
    ease: float = 0.0,
    exact: bool = False,
) -> Trajectory:
    """The key poses of a fitted ``path`` (a :class:`~camsmooth.curves.path.PosePath`, or a
    fly-through wrapping one), at the times the samples of ``path.sample(...)`` with the same
    ``duration`` / ``constant_speed`` / ``length_scale`` / ``ease`` pass them (seconds, on
    that output clock): what :func:`camera_path_dict` writes as the viewer's keyframes.

    A key the re-timed clock passes at the same instant as the one before (a rest under
    constant speed) is left out. ``exact`` is accepted for the same options and unused (the
    keys are evaluated exactly).
    """
    del exact
    keys = path.sample(np.asarray(path.knots, dtype=np.float64))
    if constant_speed is None and not ease > 0 and duration is None:
        return keys
    from camsmooth.curves.arclength import ease_profile

    local = np.asarray(path.orientation_curve.times, dtype=np.float64)
    if constant_speed is not None:
        table = path.arc_length(constant_speed, length_scale)
        if table.length <= 0:
            raise CamsmoothError(f"the path does not move in {constant_speed}: constant speed is undefined")
        done = np.interp(local, table.t, table.s) / table.length  # knots are cell boundaries
    else:
        done = (local - local[0]) / (local[-1] - local[0])
    # the time fraction whose eased progress is `done` (ease_profile is increasing)
    grid = np.linspace(0.0, 1.0, 20001)
    frac = np.interp(done, ease_profile(grid, ease), grid) if ease > 0 else done
    t = frac * float(duration) if duration is not None else path.t_start + frac * path.duration
    keep = np.flatnonzero(np.diff(t, prepend=-np.inf) > 0)
    return keys.select(keep).replace(times=t[keep])


def _viewer_keyframes(
    keys: Trajectory,
    frames_t: NDArray[np.float64],
    world: ArrayLike | None,
    fov: float | None,
    aspect: float,
    seconds: float,
    is_cycle: bool,
) -> list[dict[str, Any]]:
    """The ``keyframes`` list of nerfstudio's viewer (render_panel.py) for ``keys``.

    Each key is placed in the video where the frames pass it (``frames_t``: the frames'
    times, on the keys' clock; ns-render plays frame ``i`` of ``N`` at ``i seconds / N``):
    at fraction ``j / (N - 1)`` of ``seconds`` for an open path (the keys span the video),
    ``j / N`` for a lap. Key ``i > 0`` carries the transition from key ``i - 1`` as an
    override; in a lap key 0 carries the one from the last key back to it.
    """
    n = len(frames_t)
    if n < 2 or len(keys) < 2:
        return []
    grid_t, grid_j = frames_t, np.arange(n, dtype=np.float64)
    if is_cycle:  # the lap ends one frame step after the last frame, at the first pose again
        grid_t = np.append(frames_t, 2 * frames_t[-1] - frames_t[-2])
        grid_j = np.arange(n + 1, dtype=np.float64)
    j = np.interp(keys.times, grid_t, grid_j)
    frac = j / (n if is_cycle else n - 1)
    keep = np.flatnonzero(np.diff(frac, prepend=-np.inf) > 1e-9)
    if is_cycle:
        keep = keep[frac[keep] < 1.0 - 1e-9]
    if len(keep) < 2:
        return []
    frac = frac[keep]
    c2w = gl_camera_to_world(keys.select(keep), world)
    if fov is not None:
        fovs = np.full(len(keep), float(fov))
    elif keys.cameras is not None:
        fovs = np.array([keys.cameras[i].vertical_fov_deg for i in keep])
    else:
        raise CamsmoothError("viewer keyframes need a field of view: give `fov`")
    out = []
    for k in range(len(keep)):
        if k > 0:
            sec: float | None = float(seconds * (frac[k] - frac[k - 1]))
        elif is_cycle:
            sec = float(seconds * (1.0 - frac[-1] + frac[0]))
        else:
            sec = None  # the viewer ignores the first key's transition on an open path
        out.append({"matrix": [float(v) for v in c2w[k].reshape(-1)], "fov": float(fovs[k]),
                    "aspect": float(aspect), "override_transition_enabled": sec is not None,
                    "override_transition_sec": sec})
    return out


# -- camera_path.json ------------------------------------------------------------------------


def _render_size(traj: Trajectory, resolution: tuple[int, int] | None) -> tuple[int, int]:
    if resolution is not None:
        w, h = (int(v) for v in resolution)
        if w <= 0 or h <= 0:
            raise CamsmoothError(f"resolution must be positive, got {w}x{h}")
        return w, h
    if traj.cameras is None:
        raise CamsmoothError(
            "camera_path.json needs a render size and field of view: the trajectory has no "
            "camera intrinsics (give `fov` and `resolution`)"
        )
    return traj.cameras[0].width, traj.cameras[0].height


def _fps(traj: Trajectory, fps: float | None) -> float:
    if fps is not None:
        if not (math.isfinite(fps) and fps > 0):
            raise CamsmoothError(f"fps must be positive, got {fps}")
        return float(fps)
    if len(traj) < 2:
        return 30.0
    return float(1.0 / np.median(np.diff(traj.times)))


def camera_path_dict(
    traj: Trajectory,
    *,
    world: ArrayLike | None = None,
    fov: float | None = None,
    resolution: tuple[int, int] | None = None,
    fps: float | None = None,
    camera_type: str = "perspective",
    is_cycle: bool = False,
    keyframes: Trajectory | None = None,
) -> dict[str, Any]:
    """The ``camera_path.json`` content for ``traj`` (see the module notes).

    ``fps`` (default: from the frame times) and the frame count give ``seconds = frames /
    fps``, as ns-render plays them. ``is_cycle``: the frames are one lap of a closed path,
    the first not repeated at the end.

    ``fov``: vertical field of view in degrees for every frame (default: each pose's camera,
    from ``fy`` and its height). ``resolution``: ``(width, height)`` of the render (default:
    the first camera's). ``fps`` (default: from the median time step); ``seconds`` is
    ``frames / fps``, which is how ns-render times the video.

    ``keyframes``: key poses (COLMAP world, OpenCV cameras, times on ``traj``'s clock, as
    :func:`viewer_keys` gives them) for nerfstudio's viewer, whose "Load Path" rebuilds a
    path from ``keyframes`` alone (ns-render reads only ``camera_path``). Each is written as
    the viewer writes one (nerfstudio/viewer/render_panel.py): ``matrix``, the row-major
    OpenGL camera_to_world in the same world and scale as ``camera_to_world`` (the viewer
    multiplies the translation by its scene scale, 10, on loading and divides on saving);
    ``fov`` in degrees; ``aspect``; and the time from the key before as an overridden
    transition, so that the viewer's spline passes the keys when this video does.
    ``default_fov`` is the viewer's starting 75 degrees: the viewer overrides a key's field of
    view with its own only where the two differ, as it writes keys whose FOV was overridden.
    """
    if len(traj) == 0:
        raise CamsmoothError("refusing to write an empty camera path")
    w, h = _render_size(traj, resolution)
    if fov is not None:
        if not 0 < fov < 180:
            raise CamsmoothError(f"field of view must be in (0, 180) degrees, got {fov}")
        fovs = np.full(len(traj), float(fov))
    elif traj.cameras is not None:
        fovs = np.array([c.vertical_fov_deg for c in traj.cameras])
        _warn_if_not_centred(traj.cameras[0])
    else:
        raise CamsmoothError("camera_path.json needs a field of view: give `fov`")
    rate = _fps(traj, fps)
    c2w = gl_camera_to_world(traj, world)
    frames = [
        {"camera_to_world": [float(v) for v in c2w[i].reshape(-1)], "fov": float(fovs[i]),
         "aspect": w / h}
        for i in range(len(traj))
    ]
    seconds = len(traj) / rate
    keys: list[dict[str, Any]] = []
    if keyframes is not None:  # the keys' own cameras' fields of view, else the frames'
        key_fov = fov if fov is not None or keyframes.cameras is not None else float(fovs[0])
        keys = _viewer_keyframes(keyframes, traj.times, world, key_fov, w / h, seconds, is_cycle)
    transitions = [k["override_transition_sec"] for k in keys if k["override_transition_sec"] is not None]
    return {
        "camera_type": camera_type,
        "render_height": h,
        "render_width": w,
        "fps": rate,
        "seconds": seconds,
        "is_cycle": bool(is_cycle),
        "smoothness_value": 0.0,
        "default_fov": VIEWER_DEFAULT_FOV_DEG,
        "default_transition_sec": max(float(np.mean(transitions)), 0.001) if transitions else 2.0,
        "keyframes": keys,
        "camera_path": frames,
        "camsmooth": {
            "times": [float(t) for t in traj.times],
            **({} if traj.time_origin.is_zero else {"time_origin": traj.time_origin.to_dict()}),
            "note": "written by camsmooth; camera_to_world is OpenGL (x right, y up, z back), "
                    "row-major",
        },
    }


def _warn_if_not_centred(cam: Camera) -> None:
    off = max(abs(cam.cx - cam.width / 2) / cam.width, abs(cam.cy - cam.height / 2) / cam.height)
    if off > 0.01 or abs(cam.fx - cam.fy) > 0.01 * cam.fy or any(cam.distortion):
        warnings.warn(
            "ns-render uses a centred, square-pixel, undistorted pinhole camera: the source "
            f"camera (cx={cam.cx:.1f}, cy={cam.cy:.1f}, fx={cam.fx:.1f}, fy={cam.fy:.1f}"
            f"{', with distortion' if any(cam.distortion) else ''}) is approximated by its "
            "vertical field of view",
            stacklevel=3,
        )


def write_nerfstudio(
    traj: Trajectory,
    path: str | os.PathLike[str],
    *,
    transforms: str | os.PathLike[str] | None = None,
    dataparser_transforms: str | os.PathLike[str] | None = None,
    legacy: bool | None = None,
    fov: float | None = None,
    resolution: tuple[int, int] | None = None,
    fps: float | None = None,
    camera_type: str = "perspective",
    is_cycle: bool = False,
    ns_config: str | os.PathLike[str] | None = None,
    keyframes: Trajectory | None = None,
) -> None:
    """Write ``traj`` (COLMAP world) as nerfstudio's ``camera_path.json``, atomically.

    ``transforms`` / ``dataparser_transforms``: the files whose world chain to apply (see
    :func:`nerfstudio_world`). ``ns_config``: instead of them, the trained model's
    ``outputs/.../config.yml`` (what ``ns-render --load-config`` takes); its
    ``dataparser_transforms.json`` and its dataset's ``transforms.json`` are found from it
    (:func:`read_ns_config`). The rest as in :func:`camera_path_dict`.
    """
    run = None
    if ns_config is not None:
        if transforms is not None or dataparser_transforms is not None:
            raise CamsmoothError("give `ns_config` or the files it names (`transforms`, "
                                 "`dataparser_transforms`), not both")
        run = read_ns_config(ns_config)
        transforms, dataparser_transforms = run.transforms, run.dataparser_transforms
    W, info = nerfstudio_world(transforms, dataparser_transforms, legacy=legacy)
    d = camera_path_dict(traj, world=W, fov=fov, resolution=resolution, fps=fps,
                         camera_type=camera_type, is_cycle=is_cycle, keyframes=keyframes)
    d["camsmooth"]["world"] = {k: v for k, v in info.items() if v is not None}
    if run is not None:
        d["camsmooth"]["world"]["config"] = str(run.config)
    d["camsmooth"]["world_from_colmap"] = W.tolist()
    text = json.dumps(d, indent=1)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")


def read_camera_path(path: str | os.PathLike[str], *, world: ArrayLike | None = None) -> Trajectory:
    """Read a ``camera_path.json`` back to OpenCV poses in the COLMAP world.

    ``world``: the 4x4 ``W`` it was written with (default: the one camsmooth recorded in
    the file, else identity). Times: camsmooth's recorded ones, else as ns-render plays the
    file: frame ``i`` of ``N`` at ``i * seconds / N`` (``seconds`` is the video's length),
    else ``index / fps``. Intrinsics: centred pinhole from ``fov`` and the render size.
    """
    d = _read_json(path)
    frames = d.get("camera_path")
    if not isinstance(frames, list) or not frames:
        raise InputError("not a camera_path.json: 'camera_path' must be a non-empty list", path)
    try:
        c2w = np.array([np.asarray(f["camera_to_world"], dtype=np.float64).reshape(4, 4)
                        for f in frames])
        w, h = int(d["render_width"]), int(d["render_height"])
        fovs = [float(f["fov"]) for f in frames]
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"malformed camera_path.json ({type(exc).__name__}: {exc})", path) from None
    extra = d.get("camsmooth", {}) if isinstance(d.get("camsmooth"), dict) else {}
    W = np.asarray(world if world is not None else extra.get("world_from_colmap", np.eye(4)),
                   dtype=np.float64)
    times = extra.get("times")
    if not isinstance(times, list) or len(times) != len(frames):
        times = np.arange(len(frames)) / _playback_fps(d, len(frames), path)
    cams = [Camera.from_fov(w, h, f) for f in fovs]
    try:
        origin = TimeOrigin.from_dict(extra["time_origin"]) if "time_origin" in extra else None
        return _from_gl(times, c2w, W, cameras=cams, time_origin=origin,
                        metadata={"source": str(path), "format": "nerfstudio"})
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None


def _playback_fps(d: dict[str, Any], frames: int, path: object) -> float:
    """Frames per second as ns-render plays a camera path: ``N / seconds``, else ``fps``."""
    for key, rate in (("seconds", lambda v: frames / v), ("fps", lambda v: v)):
        v = d.get(key)
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            unit = "seconds" if key == "seconds" else "frames per second"
            raise InputError(f"'{key}' must be a positive number of {unit}, got {v!r}", path)
        return float(rate(float(v)))
    return 30.0


# -- ns-export cameras ----------------------------------------------------------------------


def read_ns_cameras(path: str | os.PathLike[str], *, fps: float = 30.0,
                    world: ArrayLike | None = None) -> Trajectory:
    """Read the camera list ``ns-export cameras`` writes (``transforms_train.json``,
    ``transforms_eval.json``): a JSON list of ``{"file_path": ..., "transform": 3x4}``.

    ``transform`` is nerfstudio's OpenGL camera_to_world in its dataparser world (oriented,
    centred, scaled); ``world`` is that world's 4x4 from COLMAP's (default identity: poses
    stay in nerfstudio's world). The list has no times: frame ``i`` is at ``i / fps``.
    Names are the image file names.
    """
    from camsmooth.io.text import read_text

    try:
        d = json.loads(read_text(path, "JSON file"))
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg}", path, exc.lineno) from None
    except RecursionError:
        raise InputError("JSON nested too deeply", path) from None
    if not isinstance(d, list) or not d:
        raise InputError("an ns-export camera list must be a non-empty JSON list", path)
    mats, names = [], []
    for i, f in enumerate(d):
        if not isinstance(f, dict) or "transform" not in f:
            raise InputError(f"camera {i}: expected an object with 'file_path' and 'transform'", path)
        m = _as4(f["transform"], f"camera {i}: transform", path)
        mats.append(m)
        names.append(str(f.get("file_path", f"{i:05d}")))
    if not (math.isfinite(fps) and fps > 0):
        raise CamsmoothError(f"fps must be positive, got {fps}")
    W = None if world is None else np.asarray(world, dtype=np.float64)
    try:
        return _from_gl(np.arange(len(mats)) / float(fps), np.array(mats), W, names=names,
                        metadata={"source": str(path), "format": "ns-cameras"})
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None


# -- transforms.json -------------------------------------------------------------------------

_FISHEYE = ("OPENCV_FISHEYE",)
_OPENCV_KEYS = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
_FISHEYE_KEYS = ("k1", "k2", "k3", "k4")


def _camera_fields(cam: Camera) -> dict[str, Any]:
    keys = _FISHEYE_KEYS if cam.model in _FISHEYE else _OPENCV_KEYS
    if len(cam.distortion) > len(keys):
        raise CamsmoothError(f"camera model {cam.model}: {len(cam.distortion)} distortion "
                             "coefficients do not fit transforms.json")
    d: dict[str, Any] = {"camera_model": cam.model, "fl_x": cam.fx, "fl_y": cam.fy,
                         "cx": cam.cx, "cy": cam.cy, "w": cam.width, "h": cam.height}
    d.update({k: float(v) for k, v in zip(keys, cam.distortion, strict=False)})
    return d


def _camera_from_fields(f: dict[str, Any], top: dict[str, Any], where: str,
                        path: object) -> Camera:
    def get(k: str) -> Any:
        return f[k] if k in f else top.get(k)

    try:
        w, h = get("w"), get("h")
        if w is None or h is None:
            raise InputError(f"{where}: no image size ('w', 'h')", path)
        w, h = int(w), int(h)
        fx, fy = get("fl_x"), get("fl_y")
        if fx is None and get("camera_angle_x") is not None:
            fx = 0.5 * w / math.tan(0.5 * float(get("camera_angle_x")))
        if fy is None and get("camera_angle_y") is not None:
            fy = 0.5 * h / math.tan(0.5 * float(get("camera_angle_y")))
        if fx is None and fy is None:
            raise InputError(f"{where}: no focal length ('fl_x' or 'camera_angle_x')", path)
        fx = float(fx if fx is not None else fy)
        fy = float(fy if fy is not None else fx)
        cx = float(get("cx")) if get("cx") is not None else w / 2.0
        cy = float(get("cy")) if get("cy") is not None else h / 2.0
        model = get("camera_model")
        keys = _FISHEYE_KEYS if model in _FISHEYE else _OPENCV_KEYS
        dist = [float(get(k)) if get(k) is not None else None for k in keys]
        while dist and dist[-1] is None:
            dist.pop()
        dist = [0.0 if v is None else v for v in dist]
        if model is None:
            model = "OPENCV" if any(dist) else "PINHOLE"
        if model == "PINHOLE" and not any(dist):
            dist = []
        return Camera(w, h, fx, fy, cx, cy, model=str(model), distortion=tuple(dist))
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: bad intrinsics ({exc})", path) from None
    except CamsmoothError as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{where}: {exc}", path) from None


def transforms_dict(
    traj: Trajectory,
    *,
    applied_transform: ArrayLike | bool = True,
    image_dir: str = "images",
    camera: Camera | None = None,
) -> dict[str, Any]:
    """transforms.json content for ``traj`` (COLMAP world, OpenCV cameras).

    ``applied_transform``: ``True`` (default) uses ns-process-data's world permutation and
    records it, so the file matches what ``ns-process-data`` writes for the same model;
    ``False`` keeps the COLMAP world (``--keep-original-world-coordinate``); a 3x4/4x4
    matrix applies and records that one. Intrinsics go at the top level when every pose has
    the same camera, else per frame.
    """
    if len(traj) == 0:
        raise CamsmoothError("refusing to write an empty transforms.json")
    cams = traj.cameras if traj.cameras is not None else (
        (camera,) * len(traj) if camera is not None else None)
    if cams is None:
        raise CamsmoothError("transforms.json needs camera intrinsics: the trajectory has none")
    if applied_transform is True:
        A = NS_PROCESS_DATA_TRANSFORM
    elif applied_transform is False:
        A = None
    else:
        A = _as4(applied_transform, "applied_transform", None)
    c2w = gl_camera_to_world(traj, A)
    names = traj.names or tuple(f"frame_{i + 1:05d}.png" for i in range(len(traj)))
    ids = traj.metadata.get("image_ids")
    ids = ids if isinstance(ids, list) and len(ids) == len(traj) else None
    shared = len(set(cams)) == 1
    out: dict[str, Any] = dict(_camera_fields(cams[0])) if shared else {}
    frames = []
    for i in range(len(traj)):
        f: dict[str, Any] = {"file_path": str(PurePosixPath(image_dir) / names[i]),
                             "transform_matrix": c2w[i].tolist()}
        if ids is not None:
            f["colmap_im_id"] = int(ids[i])
        if not shared:
            f.update(_camera_fields(cams[i]))
        frames.append(f)
    out["frames"] = frames
    if A is not None:
        out["applied_transform"] = A[:3].tolist()
    return out


def write_transforms(
    traj: Trajectory,
    path: str | os.PathLike[str],
    *,
    applied_transform: ArrayLike | bool = True,
    image_dir: str = "images",
    camera: Camera | None = None,
) -> None:
    """Write ``traj`` as transforms.json (see :func:`transforms_dict`), atomically. Image
    names must be relative paths inside the dataset (no absolute paths, no ``..``): a
    trainer opens them."""
    for i, name in enumerate(traj.names or ()):
        parts = PurePosixPath(name.replace("\\", "/")).parts
        if not name or name.startswith(("/", "\\")) or ".." in parts or "\n" in name:
            raise CamsmoothError(f"frame {i}: image name {name!r} would point outside the dataset "
                                 "(absolute, '..' or empty): transforms.json is not written")
    text = json.dumps(transforms_dict(traj, applied_transform=applied_transform,
                                      image_dir=image_dir, camera=camera), indent=1, allow_nan=False)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")


def read_transforms(
    path: str | os.PathLike[str],
    *,
    fps: float = 30.0,
    order: str = "name",
    world: str = "colmap",
) -> Trajectory:
    """Read transforms.json into OpenCV world_from_cam poses.

    ``world="colmap"`` (default) undoes ``applied_transform``/``applied_scale`` when the
    file records them, giving the COLMAP world the file came from; ``world="file"`` keeps
    the file's own world. ``order="name"``: natural order of the image names (the path
    after a leading ``./`` and ``images/``); ``"file"``: as listed. Times ``index / fps``.
    """
    from camsmooth.names import natural_key

    if order not in ("name", "file"):
        raise CamsmoothError(f"order must be 'name' or 'file', got {order!r}")
    if world not in ("colmap", "file"):
        raise CamsmoothError(f"world must be 'colmap' or 'file', got {world!r}")
    if not (math.isfinite(fps) and fps > 0):
        raise CamsmoothError(f"fps must be positive, got {fps}")
    d = _read_json(path)
    mats = _frame_matrices(d, path)
    if len(mats) == 0:
        raise InputError("transforms.json has no frames", path)
    frames = d["frames"]
    names = []
    for i, f in enumerate(frames):
        fp = f.get("file_path")
        if not isinstance(fp, str):
            raise InputError(f"frame {i} has no file_path", path)
        parts = PurePosixPath(fp.replace("\\", "/")).parts
        parts = parts[1:] if parts and parts[0] == "." else parts
        parts = parts[1:] if len(parts) > 1 and parts[0] == "images" else parts
        names.append(str(PurePosixPath(*parts)) if parts else fp)
    cams = [_camera_from_fields(f, d, f"frame {i}", path) for i, f in enumerate(frames)]
    A = load_applied_transform(d, path) if world == "colmap" else None
    idx = (sorted(range(len(names)), key=lambda i: natural_key(names[i])) if order == "name"
           else list(range(len(names))))
    ids = [f.get("colmap_im_id") for f in frames]
    meta: dict[str, Any] = {"source": str(path), "format": "transforms", "fps": float(fps),
                            "world": world if A is not None else "file"}
    if all(isinstance(v, int) for v in ids):
        meta["image_ids"] = [ids[i] for i in idx]
    if A is not None:
        meta["applied_transform"] = A.tolist()
    try:
        return _from_gl(np.arange(len(idx)) / fps, mats[idx], A,
                        names=[names[i] for i in idx], cameras=[cams[i] for i in idx],
                        metadata=meta)
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None
