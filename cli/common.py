"""Small parsing helpers shared by the subcommands."""

from __future__ import annotations

import argparse

import numpy as np


def vec3(text: str) -> np.ndarray:
    """``'x,y,z'`` -> array of 3 floats, for argparse ``type=``."""
    try:
        vals = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected three numbers 'x,y,z', got {text!r}") from None
    if len(vals) != 3 or not np.all(np.isfinite(vals)):
        raise argparse.ArgumentTypeError(f"expected three finite numbers 'x,y,z', got {text!r}")
    return np.array(vals)


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0 or not np.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def nonnegative_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v >= 0 or not np.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return v


def distinct_outputs(**paths: object) -> None:
    """Refuse two outputs that name the same file (one would silently replace the other):
    ``distinct_outputs(**{"-o": out, "--diagnostics": diag})``; ``None`` values are skipped."""
    import os
    from pathlib import Path

    from camsmooth.errors import CamsmoothError

    seen: dict[str, str] = {}
    for flag, value in paths.items():
        if value is None:
            continue
        key = os.path.realpath(Path(str(value)))
        if key in seen:
            raise CamsmoothError(f"{flag} and {seen[key]} name the same file {value}: give each its own")
        seen[key] = flag


def bounded_int(high: int, what: str):  # noqa: ANN201 - an argparse type
    """An argparse type for a positive integer up to ``high`` (``what`` names the unit)."""

    def parse(text: str) -> int:
        v = positive_int(text)
        if v > high:
            raise argparse.ArgumentTypeError(f"at most {high:,} {what}, got {text!r}")
        return v

    return parse
