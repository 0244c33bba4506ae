"""Frame sources: an image folder, a glob of images or a video file, with a time per frame.

Times are seconds. Images: ``index / fps`` by default, or parsed from the file names
(``time_from_name``: the last number in the stem, e.g. ``frame_12.5.png`` -> 12.5 s,
``rotation_-10.png`` -> -10 s (a minus sign after ``_``, ``=``, a space or at the start),
``1403636579763555584.png`` -> nanoseconds when it has 16 or more digits and no point).
Images are ordered by name, numbers by value (``img2`` before ``img10``). Video: the frame
times the container gives (``CAP_PROP_POS_MSEC``), else ``index / fps`` of the stream.

A source yields :class:`Frame` items whose ``data`` is the encoded image file (bytes, so a
worker on another machine needs no shared disk) or, for video, the decoded grey frame.
"""

from __future__ import annotations

import glob
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.lazy import optional_import
from camsmooth.names import natural_key

__all__ = ["Frame", "ImageSource", "VideoSource", "open_source", "IMAGE_EXTENSIONS"]

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp")
VIDEO_EXTENSIONS = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")

# A minus sign belongs to the number where it cannot be a separator: at the start of the
# stem or after another separator (``rotation_-10`` is -10 s; ``img-3`` is image 3).
_NUM = re.compile(r"(?:(?<![^\s_=,])-)?\d+(?:\.\d+)?")


@dataclass
class Frame:
    """One frame to process: position in the sequence, name, time (s), and its pixels."""

    index: int
    name: str
    time: float
    data: bytes | NDArray[np.uint8] | None


def time_from_name(name: str) -> float:
    """The time (seconds) a file name states; see the module docstring."""
    nums = _NUM.findall(Path(name).stem)
    if not nums:
        raise CamsmoothError(f"{name}: no number in the file name to take a time from")
    s = nums[-1]
    return int(s) * 1e-9 if ("." not in s and len(s.lstrip("-")) >= 16) else float(s)


class ImageSource:
    """Images from a folder (every image file in it) or a glob pattern."""

    def __init__(self, spec: str | os.PathLike[str], *, fps: float = 30.0,
                 use_name_times: bool = False) -> None:
        p = Path(spec)
        if p.is_dir():
            paths = [q for q in p.iterdir() if q.suffix.lower() in IMAGE_EXTENSIONS]
            where = f"folder {p}"
        else:
            paths = [Path(q) for q in glob.glob(str(spec))
                     if Path(q).suffix.lower() in IMAGE_EXTENSIONS]
            where = f"pattern {spec}"
        if not paths:
            raise CamsmoothError(f"no images ({', '.join(IMAGE_EXTENSIONS)}) in {where}")
        if not fps > 0:
            raise CamsmoothError(f"fps must be positive, got {fps}")
        self.paths = sorted(paths, key=lambda q: natural_key(q.name))
        self.names = [q.name for q in self.paths]
        if use_name_times:
            t = np.array([time_from_name(n) for n in self.names])
            order = np.argsort(t, kind="stable")
            self.paths = [self.paths[i] for i in order]
            self.names = [self.names[i] for i in order]
            t = t[order]
            dup = np.nonzero(np.diff(t) <= 0)[0]
            if len(dup):
                i = int(dup[0])
                raise CamsmoothError(f"{self.names[i]} and {self.names[i + 1]} give the same time "
                                     f"{float(t[i])!r} s")
            self.times = t
        else:
            self.times = np.arange(len(self.paths)) / float(fps)

    def __len__(self) -> int:
        return len(self.paths)

    def __iter__(self) -> Iterator[Frame]:
        for i, (p, t) in enumerate(zip(self.paths, self.times, strict=True)):
            yield Frame(i, p.name, float(t), image_bytes(p))


MAX_IMAGE_BYTES = 1 << 29  # 512 MiB: more than any camera frame; a stray file is not read whole


def image_bytes(path: Path) -> bytes | None:
    """An image file's bytes, or ``None`` (an unreadable frame, skipped and counted) for what
    cannot be one: not a regular file (``/dev/zero``, a pipe, a folder named like an image)
    or larger than :data:`MAX_IMAGE_BYTES`, which would otherwise be read whole."""
    import stat

    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_IMAGE_BYTES:
            return None
        return path.read_bytes()
    except OSError:
        return None


class VideoSource:
    """Frames of a video file, decoded to grey in this process (OpenCV's FFmpeg backend)."""

    def __init__(self, path: str | os.PathLike[str], *, fps: float | None = None) -> None:
        cv2 = optional_import("cv2", "reading images and videos")

        self.path = Path(path)
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise CamsmoothError(f"{self.path}: cannot open the video")
        self.stream_fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        cap.release()
        self.fps = fps if fps else (self.stream_fps if self.stream_fps > 0 else 30.0)
        self._len = max(n, 0)
        self.forced_fps = fps is not None

    def __len__(self) -> int:
        return self._len

    def __iter__(self) -> Iterator[Frame]:
        cv2 = optional_import("cv2", "reading images and videos")

        cap = cv2.VideoCapture(str(self.path))
        last = -np.inf
        i = 0
        try:
            while True:
                ok, img = cap.read()
                if not ok:
                    break
                t = i / self.fps
                if not self.forced_fps:
                    ms = cap.get(cv2.CAP_PROP_POS_MSEC)
                    if ms is not None and np.isfinite(ms) and ms / 1000.0 > last:
                        t = ms / 1000.0
                    else:
                        t = max(t, last + 1.0 / self.fps)
                last = t
                gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
                yield Frame(i, f"{self.path.name}#{i}", float(t), gray)
                i += 1
        finally:
            cap.release()
        if i == 0:
            raise CamsmoothError(f"{self.path}: the video has no readable frames")


def open_source(spec: str | os.PathLike[str], *, fps: float | None = None,
                time_from_name: bool = False) -> ImageSource | VideoSource:
    """A video for a video file's extension, else an image folder or glob."""
    p = Path(spec)
    if p.is_file() and p.suffix.lower() in VIDEO_EXTENSIONS:
        if time_from_name:
            raise CamsmoothError("`time_from_name` applies to images, not to a video")
        return VideoSource(p, fps=fps)
    if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS:
        return ImageSource(p, fps=fps or 30.0, use_name_times=time_from_name)
    if not p.exists() and not any(ch in str(spec) for ch in "*?["):
        raise CamsmoothError(f"{spec}: no such file or folder")
    if p.is_file():
        raise CamsmoothError(f"{spec}: not an image or a video ({p.suffix or 'no extension'})")
    return ImageSource(spec, fps=fps or 30.0, use_name_times=time_from_name)
