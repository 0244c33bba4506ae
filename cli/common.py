"""Small parsing helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import copy
import math
from collections.abc import Callable
from typing import Any, NoReturn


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


class Parser(argparse.ArgumentParser):
    """The parser of ``camsmooth`` and, through ``add_subparsers``, of every subcommand.

    A mistake on the command line is one line and a hint, ``camsmooth fit: error: argument
    --fps: expected a positive number, got 'x'; see camsmooth fit --help``, exit status 2,
    instead of argparse's usage block. An unknown option is reported by the subcommand it was
    given to (argparse's own check runs on the top-level parser, which knows no options)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}; see {self.prog} --help\n")

    def parse_args(self, args: Any = None, namespace: Any = None) -> argparse.Namespace:  # type: ignore[override]
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            (self._chosen_subcommand(ns) or self).error(f"unrecognized arguments: {' '.join(extras)}")
        return ns

    def _chosen_subcommand(self, ns: argparse.Namespace) -> argparse.ArgumentParser | None:
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                return action.choices.get(getattr(ns, action.dest, None) or "")
        return None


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


def _given(text: str) -> str:
    """What the user typed, as an option's error quotes it: ``repr``, and a number of 300 digits
    cut to its ends (``'99999...(302 characters)...9999'``), so the message stays one short line."""
    from camsmooth.errors import shown

    return shown(repr(text))


def vec3(text: str) -> Any:
    """``'x,y,z'`` -> array of 3 floats, for argparse ``type=``."""
    try:
        vals = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected three numbers 'x,y,z', got {_given(text)}") from None
    if len(vals) != 3 or not all(map(math.isfinite, vals)):
        raise argparse.ArgumentTypeError(f"expected three finite numbers 'x,y,z', got {_given(text)}")
    import numpy as np

    return np.array(vals)


MAX_IMAGE_SIDE = 8192  # pixels: what the renderers and video encoders are asked for at most


def image_size(text: str) -> tuple[int, int]:
    """``'1280x720'`` (or ``'1280,720'``) -> ``(1280, 720)``: an image size in pixels, each
    side 16 to :data:`MAX_IMAGE_SIDE`, for argparse ``type=``. Every ``WxH`` option uses it."""
    try:
        w, h = (int(v) for v in text.lower().replace(",", "x").split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 1280x720, got {_given(text)}") from None
    if not (16 <= w <= MAX_IMAGE_SIDE and 16 <= h <= MAX_IMAGE_SIDE):
        raise argparse.ArgumentTypeError(
            f"each side must be 16 to {MAX_IMAGE_SIDE} pixels, got {_given(text)}")
    return w, h


def _number(text: str, kind: type, ok: Callable[[Any], bool], unreadable: str, wanted: str) -> Any:
    """``kind(text)`` for argparse ``type=``: ``expected {unreadable}`` when it does not
    parse, ``expected {wanted}`` when ``ok`` refuses the value; the value quoted by its ends."""
    try:
        v = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {unreadable}, got {_given(text)}") from None
    if not ok(v):
        raise argparse.ArgumentTypeError(f"expected {wanted}, got {_given(text)}")
    return v


def positive_float(text: str) -> float:
    return _number(text, float, lambda v: v > 0 and math.isfinite(v), "a number", "a positive number")


def finite_float(text: str) -> float:
    """A number for argparse ``type=``; ``nan`` and ``inf`` (which ``float`` takes) are refused."""
    return _number(text, float, math.isfinite, "a number", "a finite number")


def positive_int(text: str) -> int:
    return _number(text, int, lambda v: v > 0, "an integer", "a positive integer")


def nonnegative_int(text: str) -> int:
    """A whole number >= 0 (a random seed: numpy refuses -1 with a traceback of its own)."""
    return _number(text, int, lambda v: v >= 0, "a whole number >= 0", "a whole number >= 0")


def nonnegative_float(text: str) -> float:
    return _number(text, float, lambda v: v >= 0 and math.isfinite(v), "a number", "a number >= 0")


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
              "outputs are replaced: files it noted writing that have not changed since and are "
              "not read-only, and folders holding nothing else)")


NO_PROGRESS_HELP = ("show no progress (default: a bar on a terminal; in a pipe or a log, a line "
                    "every CAMSMOOTH_PROGRESS_INTERVAL seconds, 5 unless set, 0 for none)")


def add_force(parser: argparse.ArgumentParser) -> None:
    """The ``--force`` option of every command that writes."""
    parser.add_argument("--force", action="store_true", help=FORCE_HELP)


def claim_outputs(force: bool, folders: tuple[str, ...] = (), **paths: object) -> None:
    """Before any work: refuse outputs that collide (see :func:`distinct_outputs`) and outputs
    that would replace what camsmooth did not write, unless ``force`` (ownership is per file,
    a folder is camsmooth's only when every file in it is: :mod:`camsmooth.io.ownership`).
    ``paths`` maps each flag to its file; the flags in ``folders`` name folder outputs."""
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
            raise argparse.ArgumentTypeError(f"at most {high:,} {what}, got {_given(text)}")
        return v

    return parse


# -- one vocabulary: the options several commands share, each defined once here -------------
# One name means one thing in every command (tests/cli/test_cli_vocabulary.py checks every
# subcommand's actions against these definitions):
#   --size WxH         pixel size of an image the command makes (renders, videos, a synthetic camera)
#   --fps F            frames per second of what is written (output frames, videos, a synthetic scene)
#   --input-fps F      frames per second assumed for input without times: frame i at i / F seconds
#   -q, --quiet        nothing but errors: no summary, no progress, no warnings (--json, where a
#                      command has it, still prints what it was asked for)
#   --no-progress      no progress, the rest as usual
#   --workers N|auto   processes; auto (the default in every command) as many as help, which
#                      each command's help says
# Older spellings (fit's --resolution, synth's --width/--height, detect's --fps for its input
# rate) still parse, as hidden actions on the same destination: an error names the flag the
# user typed, and --help shows one name.

SHARED = "camsmooth_shared"  # set on an action made here: the shared option it is (e.g. "--size")
HIDDEN_ALIAS = "camsmooth_alias_of"  # set on a hidden action: the shown flag it is an old name of


def _shared(action: argparse.Action, name: str) -> argparse.Action:
    setattr(action, SHARED, name)
    return action


def add_alias(group: argparse._ActionsContainer, action: argparse.Action, *flags: str) -> None:
    """``flags``: old spellings of ``action``, parsed the same way into the same destination
    and not shown in ``--help`` (the copy keeps the action's marks, :data:`SHARED`)."""
    alias = copy.copy(action)
    alias.option_strings = list(flags)
    alias.help = argparse.SUPPRESS
    alias.default = argparse.SUPPRESS  # the shown action sets the default
    alias.required = False
    setattr(alias, HIDDEN_ALIAS, action.option_strings[-1])
    group._add_action(alias)


def add_size(group: argparse._ActionsContainer, what: str, default: tuple[int, int] | None = None,
             unless_given: str | None = None, old: tuple[str, ...] = ()) -> argparse.Action:
    """``--size WxH``: the pixel size of ``what``, ``default`` (or, where that is ``None``,
    ``unless_given`` says in words what is used); ``old``: hidden old names."""
    action = group.add_argument("--size", type=image_size, default=default, metavar="WxH",
                                help=f"{what} in pixels, WIDTHxHEIGHT"
                                + (f" (default: {unless_given})" if unless_given else ""))
    _shared(action, "--size")
    if old:
        add_alias(group, action, *old)
    return action


def add_size_sides(group: argparse._ActionsContainer) -> None:
    """The hidden ``--width PX`` and ``--height PX`` that set one side of ``--size``
    (:func:`size_of` puts them together)."""
    for side in ("width", "height"):
        action = group.add_argument(f"--{side}", type=bounded_int(MAX_IMAGE_SIDE, "pixels"), default=None,
                                    help=argparse.SUPPRESS)
        setattr(action, HIDDEN_ALIAS, "--size")
        _shared(action, "--size")


def size_of(args: argparse.Namespace) -> tuple[int, int]:
    """``--size``, with a side given by the old ``--width`` or ``--height`` in its place."""
    w, h = args.size
    width, height = getattr(args, "width", None), getattr(args, "height", None)
    return (width or w, height or h)


def add_fps(group: argparse._ActionsContainer, what: str, default: float | None = None) -> argparse.Action:
    """``--fps F``: frames per second of what the command writes (``what``)."""
    action = group.add_argument("--fps", type=positive_float, default=default, metavar="F",
                                help=f"frames per second {what}")
    return _shared(action, "--fps")


def add_input_fps(group: argparse._ActionsContainer, what: str, old: tuple[str, ...] = ()) -> argparse.Action:
    """``--input-fps F``: the rate of an input without times, frame ``i`` at ``i / F`` seconds."""
    action = group.add_argument("--input-fps", type=positive_float, default=None, metavar="F",
                                help=f"input frames per second, for input without times: frame i at "
                                f"i / F seconds ({what})")
    _shared(action, "--input-fps")
    if old:
        add_alias(group, action, *old)
    return action


def add_quiet(group: argparse._ActionsContainer, shows_progress: bool = True,
              has_json: bool = False) -> argparse.Action:
    """``-q, --quiet``: nothing but errors (``shows_progress``: the command has progress to
    silence; ``has_json``: its ``--json`` output is still printed, it was asked for).
    ``camsmooth.cli.main`` silences the warnings."""
    silenced = ("no summary", *(("no progress",) if shows_progress else ()), "no warnings")
    text = f"print nothing but errors: {', '.join(silenced)}"
    action = group.add_argument("-q", "--quiet", action="store_true",
                                help=text + ("; --json still prints its JSON" if has_json else ""))
    return _shared(action, "--quiet")


def add_no_progress(group: argparse._ActionsContainer) -> argparse.Action:
    """``--no-progress`` (see :data:`NO_PROGRESS_HELP`)."""
    return _shared(group.add_argument("--no-progress", action="store_true", help=NO_PROGRESS_HELP),
                   "--no-progress")


def progress(args: argparse.Namespace) -> bool:
    """Whether the command shows progress: neither ``--quiet`` nor ``--no-progress``."""
    return not (getattr(args, "quiet", False) or getattr(args, "no_progress", False))


def workers(text: str) -> int | str:
    """``N`` (a positive integer) or ``auto``, for argparse ``type=``."""
    if text == "auto":
        return text
    return positive_int(text)


def add_workers(group: argparse._ActionsContainer, what: str, auto: str) -> argparse.Action:
    """``--workers N|auto``: ``what`` processes; ``auto`` (the default) says how many auto is."""
    action = group.add_argument("--workers", type=workers, default="auto", metavar="N|auto",
                                help=f"{what} processes (default auto: {auto})")
    return _shared(action, "--workers")
