"""Capturing what C/C++ libraries print (open3d, Mesa's EGL loader), so that a failure can
be reported as one line instead of a spray of library messages."""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
from collections.abc import Iterator

__all__ = ["captured_output"]


@contextlib.contextmanager
def captured_output() -> Iterator[list[str]]:
    """Capture writes to file descriptors 1 and 2 and to ``sys.stdout`` (open3d's Python
    logger prints there) while the block runs; the yielded list receives the non-empty
    lines when it ends."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    lines: list[str] = []
    py_out = io.StringIO()
    with tempfile.TemporaryFile(mode="w+b") as buf:
        for fd in saved:
            os.dup2(buf.fileno(), fd)
        try:
            with contextlib.redirect_stdout(py_out):
                yield lines
        finally:
            for fd, keep in saved.items():
                os.dup2(keep, fd)
                os.close(keep)
            buf.seek(0)
            text = buf.read().decode("utf-8", "replace") + "\n" + py_out.getvalue()
            lines.extend(ln.strip() for ln in text.splitlines() if ln.strip())
