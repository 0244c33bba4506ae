"""Reading and writing by format: the reader chosen by name or content, the writer by name
(the readers and writers are declared in :mod:`camsmooth.io.formats`; see the package
docstring for what each format is)."""

from __future__ import annotations

import inspect
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.io.formats import FORMATS, READ_FORMATS, by_name
from camsmooth.io.text import stream_bytes
from camsmooth.trajectory import Trajectory

COLMAP_FILES = ("cameras", "images", "points3D", "rigs", "frames")
# what a reader raises on a value of the wrong kind that it did not check for
_MALFORMED = (TypeError, ValueError, KeyError, IndexError, AttributeError, OverflowError,
              ArithmeticError, RecursionError, np.linalg.LinAlgError)
_BAG_EXTENSIONS = (".bag", ".db3", ".mcap")
_SNIFF_BYTES = 1 << 14


def sniff_text_format(path: str | os.PathLike[str]) -> tuple[str, str] | None:
    """``(format, reason)`` from the first lines of a text trajectory, or ``None`` when they
    do not tell (empty, unreadable, or no data line in the first 16 KiB)."""
    from camsmooth.io.euroc import is_euroc_header
    from camsmooth.io.kitti import looks_like_kitti

    try:
        held = stream_bytes(path)  # a pipe: read whole once, so that the reader sees it all
        if held is None:
            with open(path, "rb") as f:
                held = f.read(_SNIFF_BYTES)
        head = held[:_SNIFF_BYTES].decode("utf-8", errors="replace")
    except OSError:
        return None
    for raw in head.splitlines()[:50]:
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#") or line[0].isalpha():
            if is_euroc_header(line):
                return "euroc", "its header names EuRoC columns (timestamp [ns], p_RS_R_x, q_RS_w, ...)"
            continue
        fields = line.replace(",", " ").split()
        if looks_like_kitti(line):
            return "kitti", "its lines hold 12 numbers (a KITTI 3x4 [R|t])"
        if len(fields) in (8, 17) and "," in line and fields[0].isdigit() and len(fields[0]) >= 16:
            return "euroc", "its lines start with integer nanosecond stamps, comma separated"
        if len(fields) == 8:
            return "tum", "its lines hold 8 numbers (timestamp tx ty tz qx qy qz qw)"
        return None
    return None


def guess_read_format(path: str | os.PathLike[str]) -> str:
    """The format of an existing input, from its kind, extension and content."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder", p)
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return "bag"
        return "colmap"
    ext = p.suffix.lower()
    if ext in _BAG_EXTENSIONS:
        return "bag"
    if ext == ".bin" or (ext == ".txt" and p.stem in COLMAP_FILES):
        return "colmap"
    if ext == ".json":
        from camsmooth.io.text import parse_json, read_text

        d = parse_json(read_text(p, "JSON file", keep=True), p)  # the reader reads it again
        if isinstance(d, list):
            return "ns-cameras"
        if not isinstance(d, dict):
            raise InputError("a JSON trajectory must hold an object or a list at the top level", p)
        if "frames" in d:
            return "transforms"
        if "camera_path" in d:
            return "nerfstudio"
        return "json"
    if ext in (".tum", ".txt", ".csv", ".log", ""):
        sniffed = sniff_text_format(p)
        return sniffed[0] if sniffed else ("euroc" if ext == ".csv" else "tum")
    raise InputError(
        f"cannot tell the format from the extension {ext!r}; use `read(format)` "
        f"({', '.join(READ_FORMATS)})", p
    )


TRAJECTORY_SUFFIXES = (".tum", ".txt", ".csv", ".json", *_BAG_EXTENSIONS)


def _is_single_input_folder(p: Path) -> bool:
    """A COLMAP model (or a folder holding one in sparse/0) or a ROS 2 bag: one trajectory."""
    if (p / "metadata.yaml").is_file() or (p / "sparse" / "0").is_dir():
        return True
    return any((p / f"{name}{ext}").is_file() for name in COLMAP_FILES for ext in (".bin", ".txt"))


def batch_inputs(spec: str) -> list[Path] | None:
    """The trajectory files a batch input names, or ``None`` for a single input.

    ``spec`` is a batch when it is a glob pattern that is not itself an existing path
    (``'runs/*.tum'``: the matches, hidden files left out) or a folder that is neither a
    COLMAP model nor a ROS 2 bag (its files ending in :data:`TRAJECTORY_SUFFIXES`). Either
    way in natural order (``run2`` before ``run10``); an empty batch is refused.
    """
    import glob

    from camsmooth.names import natural_key

    p = Path(spec)
    if p.exists() and not p.is_dir():
        return None
    if p.is_dir():
        if _is_single_input_folder(p):
            return None
        found = [f for f in p.iterdir() if f.is_file() and not f.name.startswith(".")
                 and f.suffix.lower() in TRAJECTORY_SUFFIXES]
        if not found:
            raise InputError(f"no trajectory files in the folder (looked for "
                             f"{', '.join(TRAJECTORY_SUFFIXES)}) and not a COLMAP model: no "
                             "cameras.bin/images.bin (or .txt), nor sparse/0", p)
    elif glob.has_magic(spec):
        found = [Path(f) for f in glob.glob(spec) if not Path(f).name.startswith(".")]
        if not found:
            raise InputError("no file matches the pattern", p)
    else:
        return None
    return sorted(found, key=lambda f: natural_key(str(f)))


def guess_write_format(path: str | os.PathLike[str]) -> str:
    """The format an output path asks for by its name: ``.tum`` / ``.txt`` TUM, ``.csv``
    EuRoC, a ``.json`` whose name holds ``camera_path`` nerfstudio's camera path,
    ``transforms.json`` nerfstudio/instant-ngp transforms, any
    other ``.json`` camsmooth JSON, ``.py`` a Blender script, no extension a COLMAP model
    folder. KITTI has no name of its own: give the format."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext in (".tum", ".txt"):
        return "tum"
    if ext == ".csv":
        return "euroc"
    if ext == ".py":
        return "blender"
    if ext == ".json":
        if p.name == "transforms.json":
            return "transforms"
        return "nerfstudio" if "camera_path" in p.name else "json"
    if ext == "" or str(path).endswith(os.sep):
        return "colmap"
    raise CamsmoothError(
        f"{p}: cannot tell the output format from {ext!r}; use .tum, .csv, .json, .py, a folder, or "
        "`write(format)`"
    )


def _reader(fmt: str) -> Callable[..., Trajectory]:
    f = by_name(fmt)
    reader = None if f is None else f.load_reader()
    if reader is None:
        raise CamsmoothError(f"cannot read format {fmt!r} (readable: {', '.join(READ_FORMATS)})")
    return reader


def read(path: str | os.PathLike[str], format: str | None = None, **options: Any) -> Trajectory:
    """Read a trajectory in any of :data:`READ_FORMATS` (see the module docstring).

    ``options`` go to the format's reader: ``strict`` (refuse duplicate or unordered stamps
    instead of dropping / sorting them) for the timed text formats and bags; ``times`` /
    ``fps`` for KITTI; ``topic``, ``parent_frame``, ``child_frame`` for bags; ``order``,
    ``time_from_name``, ``fps``, ``camera`` for COLMAP (see
    :func:`camsmooth.io.colmap.read_colmap`). An option the format does not take is an error.

    Parameters
    ----------
    path : str or os.PathLike
        A trajectory file, a COLMAP model folder (or one of its files) or a bag.
    format : str, optional
        One of :data:`READ_FORMATS`; ``None``: chosen from the kind of path, its extension
        and its first lines (a format that the content contradicts is warned about).
    **options
        The reader's own options, as above.

    Returns
    -------
    Trajectory
        The poses (world_from_cam, quaternions ``(w, x, y, z)``), times in seconds from the
        first stamp with the absolute time of that stamp in ``time_origin``;
        ``metadata["source"]`` and ``metadata["format"]`` say what was read.

    Raises
    ------
    CamsmoothError
        A missing or malformed file (an :class:`~camsmooth.errors.InputError` naming the
        file and line), an unknown ``format``, an option the format does not take.

    Examples
    --------
    A TUM file (``timestamp tx ty tz qx qy qz qw``) at Unix times, 50 ms apart:

    >>> import os, tempfile
    >>> import camsmooth
    >>> path = os.path.join(tempfile.mkdtemp(), "poses.txt")
    >>> with open(path, "w") as f:
    ...     _ = f.write("1403636579.763555 0.0 0 0 0 0 0 1\\n"
    ...                 "1403636579.813555 0.1 0 0 0 0 0 1\\n"
    ...                 "1403636579.863555 0.2 0 0 0 0 0 1\\n")
    >>> traj = camsmooth.read(path)
    >>> len(traj), traj.metadata["format"]
    (3, 'tum')
    >>> print(traj.time_origin)
    1403636579.763555 s
    >>> traj.times.round(6).tolist()  # seconds after the first stamp
    [0.0, 0.05, 0.1]
    >>> traj.quaternions[0].tolist()  # (w, x, y, z): TUM's qw comes first here
    [1.0, 0.0, 0.0, 0.0]
    >>> camsmooth.read(path, fps=30)
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: ...poses.txt: option fps does not apply to tum input
    """
    p = Path(path)
    fmt = format or guess_read_format(p)
    reader = _reader(fmt)
    if format is not None and p.is_file() and by_name(fmt).sniffed:
        sniffed = sniff_text_format(p)
        if sniffed is not None and sniffed[0] != fmt:
            warnings.warn(f"{p}: reading it as {fmt} as asked, but {sniffed[1]}: is it {sniffed[0]}?",
                          stacklevel=2)
    if fmt == "colmap" and p.is_file():
        p = p.parent  # images.txt, cameras.bin, ...: the model folder they belong to
    accepted = inspect.signature(reader).parameters
    wrong = sorted(k for k in options if k not in accepted)
    if wrong:
        raise CamsmoothError(f"{p}: option {', '.join(wrong)} does not apply to {fmt} input")
    try:
        return reader(p, **options)
    except CamsmoothError:
        raise
    except _MALFORMED as exc:
        # The readers check what they know to check; a value of the wrong kind deeper in a
        # file (a string where a matrix belongs, a ragged or singular matrix) still ends as
        # one line naming the file, never a traceback.
        what = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
        raise InputError(f"malformed {fmt} file: {what}", p) from None


def write(traj: Trajectory, path: str | os.PathLike[str], format: str | None = None, **options: Any) -> None:
    """Write ``traj`` to ``path`` atomically; the format comes from ``format`` or the extension.

    The file (or folder) appears whole or not at all, and is recorded as camsmooth's: a
    file camsmooth wrote is replaced as ``open(path, "w")`` would; a folder camsmooth did
    not write is refused unless the writer is given ``force=True``. Times are written as
    ``time_origin`` plus ``times`` (the input's own stamps when it was read).

    Parameters
    ----------
    traj : Trajectory
        The poses to write (at least one).
    path : str or os.PathLike
        The output file, or folder for folder formats (COLMAP, nerfstudio transforms).
    format : str, optional
        One of :data:`~camsmooth.io.formats.WRITE_FORMATS`; ``None``: from the extension
        (``.tum``, ``.csv``, ``.json``, ``.py``, or a folder).
    **options
        The format's writer's own options.

    Returns
    -------
    None

    Raises
    ------
    CamsmoothError
        An empty ``traj``; a format that is unknown or not told by the extension; an output
        that is not camsmooth's to replace.

    Examples
    --------
    Three poses (at rest, a third of a turn about (1, 1, 1), a half turn about z), written
    as TUM and read back:

    >>> import os, tempfile
    >>> import numpy as np
    >>> import camsmooth
    >>> traj = camsmooth.Trajectory([0.0, 0.5, 1.0],
    ...                             [[1, 0, 0, 0], [0.5, 0.5, 0.5, 0.5], [0, 0, 0, 1]],
    ...                             [[0, 0, 0], [1, 0, 0], [2, 0, 0]])
    >>> path = os.path.join(tempfile.mkdtemp(), "path.tum")
    >>> camsmooth.write(traj, path)
    >>> np.loadtxt(path).tolist()  # timestamp tx ty tz qx qy qz qw: TUM puts qw last
    [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
     [0.5, 1.0, 0.0, 0.0, 0.5, 0.5, 0.5, 0.5],
     [1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]]
    >>> camsmooth.read(path).quaternions[2].tolist()  # (w, x, y, z) again
    [0.0, 0.0, 0.0, 1.0]
    >>> camsmooth.write(traj, path[:-4] + ".xyz")
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: ...path.xyz: cannot tell the output format from '.xyz'; ...
    """
    fmt = format or guess_write_format(path)
    if len(traj) == 0:
        raise CamsmoothError(f"{path}: refusing to write an empty trajectory")
    f = by_name(fmt)
    writer = None if f is None else f.load_writer()
    if writer is None:
        raise CamsmoothError(f"{path}: unknown output format {fmt!r} (one of {', '.join(FORMATS)})")
    return writer(traj, path, **options)
