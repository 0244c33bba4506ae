"""Names of files and images in the order people expect: digit runs by their value.

A layer-0 helper (plain Python, no numpy): the readers sort image names with it, a batch
sorts its input files, the tag detector its frames. One key everywhere, so that ``run2``
comes before ``run10`` wherever camsmooth lists names.
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["natural_key"]

_DIGITS = re.compile(r"(\d+)")


def natural_key(name: str) -> tuple[list[Any], str]:
    """Sort key that orders digit runs by value: ``img2.png`` before ``img10.png``.

    Case-insensitive, ties broken by the exact name. (Decimal fractions in names are
    compared digit run by digit run: use ``time_from_name`` for names that are times.)
    """
    parts: list[Any] = _DIGITS.split(name.lower())
    parts[1::2] = [int(p) for p in parts[1::2]]
    return parts, name
