"""A COLMAP model folder: finding its files, and handing them to pycolmap checked.

* :func:`locate_model` finds the model files (``.bin`` preferred over ``.txt``, as COLMAP
  does) and names the missing file when a model is incomplete;
* :func:`load_reconstruction` checks the files (:mod:`.binary` or :mod:`.text_files`, then
  :mod:`.values`) and runs pycolmap on the model without its points file and, for binary
  models, without the 2D points of images.bin (checked here, and not needed for poses), so
  that neither is read twice nor held in memory by pycolmap (the points are read by
  :mod:`.points3d`).

pycolmap reads cameras, rigs, frames and images (the parts with structure); the modules of
this package add what pycolmap does not do well for camsmooth: errors that name the file and
the record, and the scene points as arrays.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from camsmooth.errors import InputError
from camsmooth.io.colmap.binary import _U64, _inspect_binary
from camsmooth.io.colmap.text_files import _inspect_text

__all__ = ["PARTS", "OPTIONAL", "locate_model", "load_reconstruction"]


PARTS = ("cameras", "images", "points3D")


OPTIONAL = ("rigs", "frames")


def locate_model(path: str | os.PathLike[str]) -> tuple[Path, str]:
    """``(folder, ext)`` of the COLMAP model at ``path``; ``ext`` is ``".bin"`` or ``".txt"``.

    ``path`` is the model folder (``sparse/0``), a file inside it, or a folder holding
    ``sparse/0`` or ``0`` (the usual COLMAP project layouts). ``points3D`` may be missing
    (the model then has no points); ``cameras`` and ``images`` must be there.
    """
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder", p)
    if p.is_file():
        p = p.parent
    candidates = [p, p / "sparse" / "0", p / "0", p / "sparse"]
    for folder in candidates:
        for ext in (".bin", ".txt"):
            have = [part for part in PARTS if (folder / f"{part}{ext}").is_file()]
            if not have:
                continue
            missing = [f"{part}{ext}" for part in ("cameras", "images") if part not in have]
            if missing:
                raise InputError(
                    f"incomplete COLMAP model: {', '.join(missing)} missing "
                    f"(found {', '.join(f'{h}{ext}' for h in have)})", folder,
                )
            return folder, ext
    raise InputError(
        "not a COLMAP model: no cameras.bin/images.bin (or .txt) in the folder "
        "(nor in sparse/0 below it)", p,
    )


@contextlib.contextmanager
def _without_points(folder: Path, ext: str, images_bin: bytes | None = None) -> Iterator[Path]:
    """A temporary folder with links to the model's files and an empty points file
    (and ``images_bin`` as images.bin, when given)."""
    tmp = Path(tempfile.mkdtemp(prefix="camsmooth-colmap-"))
    try:
        if images_bin is not None:
            (tmp / "images.bin").write_bytes(images_bin)
        for part in ("cameras", "images") + OPTIONAL:
            src = folder / f"{part}{ext}"
            if src.is_file() and not (tmp / src.name).exists():
                try:
                    os.symlink(src.resolve(), tmp / src.name)
                except OSError:
                    shutil.copy(src, tmp / src.name)
        if ext == ".bin":
            (tmp / "points3D.bin").write_bytes(_U64.pack(0))
        else:
            (tmp / "points3D.txt").write_text("# no points\n", encoding="utf-8")
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def load_reconstruction(folder: Path, ext: str) -> tuple[object, np.ndarray | None]:
    """``(pycolmap.Reconstruction, hint)``: the cameras, rigs, frames and images (no 3D
    points; binary models without 2D points), and the observation counts of
    :func:`check_binary_model` (binary only). The files are checked first (structure and
    :func:`check_values`)."""
    from camsmooth.lazy import import_pycolmap

    pycolmap = import_pycolmap()

    hint = images_bin = None
    if ext == ".bin":
        model = _inspect_binary(folder)
        hint, images_bin = model.hint, model.images_bin
    else:
        _inspect_text(folder)
    with _without_points(folder, ext, images_bin) as tmp:
        try:
            return pycolmap.Reconstruction(str(tmp)), hint
        except (MemoryError, Exception) as exc:  # pycolmap raises ValueError, IndexError, ...
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            if "[" in msg and "] " in msg:  # drop the C++ source location
                msg = msg.split("] ", 1)[1]
            raise InputError(f"pycolmap could not read the model: {msg}", folder) from None
