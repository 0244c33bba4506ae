"""`camsmooth eval` (not built yet: see the issue tracker)."""

from __future__ import annotations

import argparse

from camsmooth.errors import CamsmoothError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval", help="(not built yet)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    raise CamsmoothError("'eval' is not built yet")
