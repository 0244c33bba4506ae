"""Whether a finished output holds a whole file of its kind, before it replaces anything.

Writers outside Python (ffmpeg, libpng, matplotlib's Agg, OpenCV) can be stopped by a file-size
limit or a full disk and still return normally, leaving a file cut short. Each kind here is
checked by its own structure, cheaply (a few reads, never a decode): the check walks the
containers' length fields to the end of the file, so a file cut anywhere fails it.

- PNG: the signature, then chunks (length, type, data, CRC) up to ``IEND``, which must end the
  file.
- MP4 / MOV: top-level boxes (32-bit size, or 64-bit after ``size == 1``) that tile the file
  exactly, among them ``ftyp``, ``moov`` and ``mdat``.
- JPEG: ``FFD8`` first and ``FFD9`` last.
- rerun ``.rrd``: starts with ``RRF`` (camsmooth writes the bytes itself, and checks their
  count: see :func:`camsmooth.io.atomic.write_bytes`).

Other kinds (text, JSON, PLY, COLMAP binaries) are written by Python, which raises on a failed
write, or are read back by their own writer.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Callable
from pathlib import Path

from camsmooth.errors import CamsmoothError

__all__ = ["check_whole", "KINDS"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _png(f, size: int) -> str | None:  # noqa: ANN001 - a binary file
    if f.read(8) != PNG_SIGNATURE:
        return "no PNG signature"
    pos = 8
    while pos + 12 <= size:
        f.seek(pos)
        length, kind = struct.unpack(">I4s", f.read(8))
        pos += 12 + length
        if kind == b"IEND":
            return None if pos == size else "data after IEND"
    return "cut before IEND"


def _mp4(f, size: int) -> str | None:  # noqa: ANN001
    pos, seen = 0, set()
    while pos < size:
        f.seek(pos)
        head = f.read(16)
        if len(head) < 8:
            return "cut inside a box header"
        box, kind = struct.unpack(">I4s", head[:8])
        if box == 1:
            if len(head) < 16:
                return "cut inside a box header"
            box = struct.unpack(">Q", head[8:16])[0]
        elif box == 0:
            box = size - pos  # to the end of the file
        if box < 8:
            return f"a box of {box} bytes"
        seen.add(kind)
        pos += box
    if pos != size:
        return "its last box is cut"
    missing = [k.decode() for k in (b"ftyp", b"moov", b"mdat") if k not in seen]
    return f"no {', '.join(missing)} box" if missing else None


def _jpeg(f, size: int) -> str | None:  # noqa: ANN001
    if f.read(2) != b"\xff\xd8" or size < 4:
        return "no JPEG start"
    f.seek(size - 2)
    return None if f.read(2) == b"\xff\xd9" else "cut before its end marker"


def _rrd(f, size: int) -> str | None:  # noqa: ANN001
    return None if f.read(3) == b"RRF" else "no rerun header"


KINDS: dict[str, Callable] = {".png": _png, ".mp4": _mp4, ".mov": _mp4, ".m4v": _mp4,
                              ".jpg": _jpeg, ".jpeg": _jpeg, ".rrd": _rrd}


def check_whole(path: str | os.PathLike[str], kind: str, name: str | os.PathLike[str] | None = None) -> None:
    """Raise :class:`CamsmoothError` unless ``path`` is a whole file of ``kind`` (a suffix such
    as ``".png"``; kinds not in :data:`KINDS` pass). ``name``: the output named in the message
    (default ``path``)."""
    check = KINDS.get(kind.lower())
    if check is None:
        return
    path = Path(path)
    with path.open("rb") as f:
        size = os.fstat(f.fileno()).st_size
        why = check(f, size)
    if why is not None:
        raise CamsmoothError(f"{name or path}: the {kind.lstrip('.').upper()} file written is not whole "
                             f"({why}; a full disk or a file-size limit?); nothing was replaced")
