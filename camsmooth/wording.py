"""Counted words for messages: ``1 frame``, ``2 frames``, ``1 pass``, ``3 passes``.

A layer-0 helper (plain Python): every layer's messages, reports and summaries count things
with it, so that none says "1 frames" and the rule is written once.
"""

from __future__ import annotations

__all__ = ["count", "plural"]

# Plurals that no rule below gives (the ones camsmooth's messages use).
_IRREGULAR = {"axis": "axes", "vertex": "vertices", "index": "indices", "matrix": "matrices",
              "radius": "radii"}


def plural(word: str, n: int | float) -> str:
    """``word`` as it reads after the number ``n``: singular for exactly 1, else plural
    (``0 frames``, ``1.5 frames``). Only the last word of a phrase is inflected
    (``tag observation`` -> ``tag observations``); English's regular rules (``pass`` ->
    ``passes``, ``trajectory`` -> ``trajectories``, ``key`` -> ``keys``) and a few irregular
    words."""
    if n == 1:
        return word
    head, _, last = word.rpartition(" ")
    if last in _IRREGULAR:
        many = _IRREGULAR[last]
    elif last.endswith(("s", "x", "z", "ch", "sh")):
        many = last + "es"
    elif last.endswith("y") and last[-2:-1] not in ("a", "e", "i", "o", "u", ""):
        many = last[:-1] + "ies"
    else:
        many = last + "s"
    return f"{head} {many}" if head else many


def count(n: int | float, word: str) -> str:
    """``n`` and ``word`` inflected for it: ``count(1, "frame")`` is ``1 frame``,
    ``count(3, "key")`` is ``3 keys``; a float prints as ``:g`` (``count(0.5, "metre")`` is
    ``0.5 metres``)."""
    number = f"{n:g}" if isinstance(n, float) else str(int(n))  # numpy integers too
    return f"{number} {plural(word, n)}"
