"""Package attributes loaded on first use (PEP 562), so that importing a package front door
costs nothing until a name in it is asked for (the command line's ``--help`` needs no numpy);
and the optional packages, imported where they are used, with one message naming the extra
that installs a missing one."""

from __future__ import annotations

import sys
from collections.abc import Callable
from importlib import import_module
from typing import Any

from camsmooth.errors import CamsmoothError


def lazy_attributes(package: str, table: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package``: ``table`` maps each attribute name to the
    submodule (relative to ``package``) that defines it; the value is cached in the package
    once loaded.

    It also gives the package a ``__dir__`` (PEP 562) that lists the lazy names beside the
    loaded ones, so ``dir(package)``, tab completion and ``help(package)`` show the whole API
    before any of it is loaded (``help`` then loads what it documents)."""
    module = sys.modules[package]

    def __dir__() -> list[str]:
        return sorted(set(vars(module)) | set(table))

    module.__dir__ = __dir__  # type: ignore[method-assign]

    def __getattr__(name: str) -> Any:
        if name not in table:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(f"{package}.{table[name]}"), name)
        setattr(sys.modules[package], name, value)
        return value

    return __getattr__


# The optional packages by import name: the extra that installs each, and its name on PyPI.
OPTIONAL: dict[str, tuple[str, str]] = {
    "open3d": ("preview", "open3d"),
    "imageio": ("preview", "imageio"),
    "imageio_ffmpeg": ("preview", "imageio-ffmpeg"),
    "matplotlib": ("plot", "matplotlib"),
    "cv2": ("apriltag", "OpenCV (opencv-contrib-python-headless)"),
    "torch": ("torch", "torch"),
    "kornia": ("torch", "kornia"),
    "rosbags": ("ros", "rosbags"),
    "dask": ("dask", "dask[distributed]"),
    "distributed": ("dask", "dask[distributed]"),
    "pupil_apriltags": ("pupil", "pupil-apriltags"),
    "rerun": ("rerun", "rerun-sdk"),
}


class MissingExtra(CamsmoothError, ImportError):
    """An optional package is not installed. The message is one line: what needs it, what is
    missing and the ``pip install 'camsmooth[EXTRA]'`` that installs it. Also an
    :class:`ImportError`, so that code falling back on another package still catches it."""


def missing_extra(package: str, needed_for: str, extra: str | None = None) -> MissingExtra:
    """The :class:`MissingExtra` for ``package`` (an import name in :data:`OPTIONAL`), missing
    for ``needed_for`` (what the user asked for, e.g. "rendering previews"); ``extra``
    overrides the package's own extra where another one installs it too."""
    own, pypi = OPTIONAL[package]
    extra = extra or own
    return MissingExtra(f"{needed_for} needs {pypi}, which is not installed: "
                        f"pip install 'camsmooth[{extra}]'", name=package)


def is_missing(exc: ImportError, package: str) -> bool:
    """Whether ``exc`` says that ``package`` itself (not something it imports) is absent."""
    name = getattr(exc, "name", None) or ""
    return isinstance(exc, ModuleNotFoundError) and name.split(".")[0] == package.split(".")[0]


# OpenCV prints its own warnings on stderr (``[ WARN:0@0.19] global grfmt_png.cpp:792 ...`` for a
# damaged image), ahead of camsmooth's one line about the same frame; its errors still show.
# The variable is read when cv2 loads, here and in worker processes (they inherit it).
OPENCV_LOG_LEVEL = ("OPENCV_LOG_LEVEL", "ERROR")


def optional_import(module: str, needed_for: str, extra: str | None = None) -> Any:
    """``import module`` for an optional package, or raise :func:`missing_extra`'s one-line
    error naming the extra to install. A package that is there but fails to load (a missing
    system library) raises as it did. OpenCV is loaded with its warnings off
    (:data:`OPENCV_LOG_LEVEL`, unless the environment sets its own)."""
    if module.split(".")[0] == "cv2":
        import os

        os.environ.setdefault(*OPENCV_LOG_LEVEL)
    try:
        return import_module(module)
    except ModuleNotFoundError as exc:
        if not is_missing(exc, module):
            raise
        raise missing_extra(module.split(".")[0], needed_for, extra) from None


def import_pycolmap() -> Any:
    """``import pycolmap``, keeping Python's own SIGTERM handler.

    pycolmap installs glog's failure signal handler when it is first imported, and glog takes
    SIGTERM too: a ``kill`` then prints a stack dump and ends the process before Python's
    handler runs, so the command line could not remove its temporaries. The handler Python had
    (the command line's, a caller's, or the default) is put back at once, in the main thread,
    where signal handlers live. Crash signals (SIGSEGV, SIGABRT, ...) stay with glog."""
    import signal
    import threading

    first = "pycolmap" not in sys.modules
    module = import_module("pycolmap")
    if first and threading.current_thread() is threading.main_thread():
        handler = signal.getsignal(signal.SIGTERM)
        if handler is not None:
            signal.signal(signal.SIGTERM, handler)
    return module
