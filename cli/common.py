"""Small parsing helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import math
from typing import Any


class HelpFormatter(argparse.HelpFormatter):
    """The ``--help`` of every command.

    An option's help ends with ``(default: X)`` where the option has a real default (not
    ``None``, ``False`` or empty) and its help does not already say what the default is; a
    flag (``--force``) never shows one. A description or epilog with line breaks is printed as
    written (paragraphs, examples); one without is wrapped to the terminal."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (action.nargs == 0 or default is None or default is False or default is argparse.SUPPRESS
                or (isinstance(default, (str, list, tuple)) and not default)
                or "default" in text.lower()
                or not (action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE))):
            return text
        return text + f" (default: {_shown(default)})".replace("%", "%%")

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def _shown(value: object) -> str:
    """A default as the command line spells it: ``30`` for 30.0, ``960x540`` for a size."""
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple) and len(value) == 2 and all(isinstance(v, int) for v in value):
        return f"{value[0]}x{value[1]}"
    if isinstance(value, (list, tuple)):
        return ",".join(_shown(v) for v in value)
    return str(value)


def add_parser(sub: argparse._SubParsersAction, name: str, **kwargs: Any) -> argparse.ArgumentParser:
    """A subcommand's parser with :class:`HelpFormatter` and without argparse's own ``-h``
    (the command puts :func:`add_help` first in its first group of options)."""
    return sub.add_parser(name, formatter_class=HelpFormatter, add_help=False, **kwargs)


def add_help(group: argparse._ActionsContainer) -> None:
    """``-h, --help`` in ``group`` (the first one, with the options that matter most)."""
    group.add_argument("-h", "--help", action="help", default=argparse.SUPPRESS,
                       help="show this help and exit")


def vec3(text: str) -> Any:
    """``'x,y,z'`` -> array of 3 floats, for argparse ``type=``."""
    try:
        vals = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected three numbers 'x,y,z', got {text!r}") from None
    if len(vals) != 3 or not all(map(math.isfinite, vals)):
        raise argparse.ArgumentTypeError(f"expected three finite numbers 'x,y,z', got {text!r}")
    import numpy as np

    return np.array(vals)


MAX_IMAGE_SIDE = 8192  # pixels: what the renderers and video encoders are asked for at most


def image_size(text: str) -> tuple[int, int]:
    """``'1280x720'`` (or ``'1280,720'``) -> ``(1280, 720)``: an image size in pixels, each
    side 16 to :data:`MAX_IMAGE_SIDE`, for argparse ``type=``. Every ``WxH`` option uses it."""
    try:
        w, h = (int(v) for v in text.lower().replace(",", "x").split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 1280x720, got {text!r}") from None
    if not (16 <= w <= MAX_IMAGE_SIDE and 16 <= h <= MAX_IMAGE_SIDE):
        raise argparse.ArgumentTypeError(
            f"each side must be 16 to {MAX_IMAGE_SIDE} pixels, got {text!r}")
    return w, h


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0 or not math.isfinite(v):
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
    if not v >= 0 or not math.isfinite(v):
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


FORCE_HELP = ("replace OUTPUT even when camsmooth did not write it (by default only its own "
              "outputs are replaced: folders with its .camsmooth marker, files it noted writing)")


NO_PROGRESS_HELP = ("show no progress (default: a bar on a terminal; in a pipe or a log, a line "
                    "every CAMSMOOTH_PROGRESS_INTERVAL seconds, 5 unless set, 0 for none)")


def add_force(parser: argparse.ArgumentParser) -> None:
    """The ``--force`` option of every command that writes."""
    parser.add_argument("--force", action="store_true", help=FORCE_HELP)


def claim_outputs(force: bool, folders: tuple[str, ...] = (), **paths: object) -> None:
    """Before any work: refuse outputs that collide (see :func:`distinct_outputs`) and outputs
    that would replace what camsmooth did not write, unless ``force``. ``paths`` maps each
    flag to its file; the flags in ``folders`` name folder outputs."""
    from camsmooth.io.atomic import check_dir_target, check_file_target

    distinct_outputs(**paths)
    for flag, value in paths.items():
        if value is not None:
            (check_dir_target if flag in folders else check_file_target)(str(value), force)


def bounded_int(high: int, what: str):  # noqa: ANN201 - an argparse type
    """An argparse type for a positive integer up to ``high`` (``what`` names the unit)."""

    def parse(text: str) -> int:
        v = positive_int(text)
        if v > high:
            raise argparse.ArgumentTypeError(f"at most {high:,} {what}, got {text!r}")
        return v

    return parse
