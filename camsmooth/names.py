"""Names of files and images in the order people expect: digit runs by their value.

A layer-0 helper (plain Python, no numpy): the readers sort image names with it, a batch
sorts its input files, the tag detector its frames. One key everywhere, so that ``run2``
comes before ``run10`` wherever camsmooth lists names.
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["natural_key", "outside_dataset"]

_DIGITS = re.compile(r"(\d+)")


def natural_key(name: str) -> tuple[list[Any], str]:
    """Sort key that orders digit runs by value: ``img2.png`` before ``img10.png``.

    Case-insensitive, ties broken by the exact name. (Decimal fractions in names are
    compared digit run by digit run: use ``time_from_name`` for names that are times.)
    """
    parts: list[Any] = _DIGITS.split(name.lower())
    parts[1::2] = [int(p) for p in parts[1::2]]
    return parts, name


def outside_dataset(name: str) -> str | None:
    """Why an image name taken from a file (transforms.json ``file_path``, a COLMAP image
    name) would reach outside the dataset folder it is relative to, or ``None`` when it stays
    inside: absolute (``/etc/hostname``, ``C:\\x``, ``\\\\server``), ``..`` among its parts, or
    empty. Decided on the text alone (``\\`` counts as a separator, as Windows wrote it), so
    a dataset's own links (``images -> /data/run3``) still work."""
    if not name:
        return "empty"
    text = name.replace("\\", "/")
    if text.startswith("/") or re.match(r"^[A-Za-z]:", text):
        return "absolute"
    if ".." in text.split("/"):
        return "'..' in it"
    return None
