"""Writing rendered frames: H.264 MP4 (imageio-ffmpeg), PNG, and PNG contact sheets.

Every writer takes camsmooth's one output path (:mod:`camsmooth.io.atomic`: a temporary file
beside the target, checked whole, renamed on success), so a failed or interrupted render never
leaves a half-written file, and a video that ffmpeg cut short (a full disk, a file-size limit)
never replaces the old one.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.io.atomic import atomic_path, write_bytes
from camsmooth.lazy import optional_import

__all__ = ["write_mp4", "write_png", "contact_sheet", "check_output"]

OUTPUT_KINDS = (".mp4", ".png")


def check_output(path: str | os.PathLike[str], width: int, height: int) -> str:
    """The output kind (``".mp4"`` or ``".png"``) of ``path``; checks the folder and size."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in OUTPUT_KINDS:
        raise CamsmoothError(
            f"{p}: the preview output must end in .mp4 or .png, not {ext or 'nothing'!r}"
        )
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise CamsmoothError(f"{p}: folder {parent} does not exist")
    try:  # a real probe: os.access says yes to root even where writing fails
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise CamsmoothError(f"{p}: folder {parent} is not writable ({exc.strerror})") from None
    if not os.access(parent, os.W_OK):
        raise CamsmoothError(f"{p}: folder {parent} is not writable")
    if ext == ".mp4" and (width % 2 or height % 2):
        raise CamsmoothError(
            f"{p}: H.264 video needs an even width and height, got {width}x{height}"
        )
    return ext


def write_mp4(
    frames: Iterable[NDArray[np.uint8]],
    path: str | os.PathLike[str],
    *,
    fps: float,
    size: tuple[int, int],
    crf: int = 23,
    preset: str = "veryfast",
) -> int:
    """Encode ``frames`` (each ``(H, W, 3)`` uint8 RGB, ``size = (W, H)``) as browser-playable
    H.264 (yuv420p, +faststart) at ``fps``; returns the number of frames written.

    ``crf`` is x264's constant rate factor (0 lossless .. 51 worst; 23 is its default) and
    ``preset`` its speed/size trade-off: ``veryfast`` leaves the CPU to the renderer."""
    imageio_ffmpeg = optional_import("imageio_ffmpeg", "writing MP4 videos", "preview")

    w, h = size
    count = 0
    with atomic_path(path, suffix=".mp4") as tmp:
        gen = imageio_ffmpeg.write_frames(
            str(tmp), (w, h), fps=float(fps), codec="libx264", pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p", quality=None, macro_block_size=1,
            output_params=["-crf", str(int(crf)), "-preset", preset, "-movflags", "+faststart"],
            ffmpeg_log_level="error",
        )
        gen.send(None)
        try:
            for f in frames:
                if f.shape != (h, w, 3):
                    raise CamsmoothError(f"frame {count} has shape {f.shape}, expected {(h, w, 3)}")
                gen.send(np.ascontiguousarray(f))
                count += 1
        finally:
            gen.close()
        if count == 0:
            raise CamsmoothError(f"{path}: no frames to write")
    return count


def write_png(image: NDArray[np.uint8], path: str | os.PathLike[str]) -> None:
    """Write one RGB image as PNG, atomically. Encoded in memory first: imageio writing to a
    file reports a failed write from the file's ``__del__`` (a traceback, not an exception)."""
    iio = optional_import("imageio.v3", "writing PNG images", "preview")

    write_bytes(path, iio.imwrite("<bytes>", np.ascontiguousarray(image), extension=".png"), suffix=".png")


def contact_sheet(images: Sequence[NDArray[np.uint8]], cols: int, gap: int = 4,
                  background: int = 255) -> NDArray[np.uint8]:
    """Tile equally sized images row by row, ``cols`` per row, ``gap`` pixels apart."""
    if not images:
        raise CamsmoothError("a contact sheet needs at least one image")
    h, w = images[0].shape[:2]
    rows = -(-len(images) // cols)
    sheet = np.full((rows * h + (rows - 1) * gap, cols * w + (cols - 1) * gap, 3), background,
                    dtype=np.uint8)
    for k, im in enumerate(images):
        r, c = divmod(k, cols)
        sheet[r * (h + gap):r * (h + gap) + h, c * (w + gap):c * (w + gap) + w] = im
    return sheet
