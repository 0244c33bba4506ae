"""Entry point: builds the parser from the subcommand modules and turns user errors into
one line on stderr and a non-zero exit, never a traceback."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence

from camsmooth.cli import cmd_demo, cmd_detect, cmd_eval, cmd_fit, cmd_preview, cmd_report, cmd_synth
from camsmooth.cli.common import Parser
from camsmooth.errors import CamsmoothError

SUBCOMMANDS = (cmd_fit, cmd_detect, cmd_synth, cmd_eval, cmd_preview, cmd_report, cmd_demo)

EPILOG = """\
conventions: poses are world_from_cam; quaternions wxyz inside camsmooth (TUM files are xyzw);
camera axes x right, y down, z forward (OpenCV/COLMAP); time in seconds; angles in degrees
on the command line.  Run 'camsmooth COMMAND --help' for each command."""


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(  # every subcommand's parser is one too: a mistake is one line and a hint
        prog="camsmooth",
        description="Smooth camera trajectories: import COLMAP or AprilTag poses, fit Shoemake "
        "spherical Bezier paths, sample fly-throughs, evaluate and preview them.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    from camsmooth import __version__

    parser.add_argument("--version", action="version", version=f"camsmooth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.register(sub)
    completion = sub.add_parser(
        "completion", help="print the shell completion script",
        description="Print camsmooth's tab completion for SHELL. bash: "
        "camsmooth completion bash > ~/.local/share/bash-completion/completions/camsmooth; "
        "zsh: camsmooth completion zsh > ~/.zfunc/_camsmooth (with ~/.zfunc on $fpath).")
    completion.add_argument("shell", choices=("bash", "zsh", "tcsh"), help="the shell to complete in")
    completion.set_defaults(func=lambda args: _print_completion(parser, args.shell))
    return parser


def _print_completion(parser: argparse.ArgumentParser, shell: str) -> int:
    import shtab

    print(shtab.complete(parser, shell=shell), end="")
    return 0


# The library names its parameters in backquotes (`tag_size`, or `read(format)` where one
# name means two things); on the command line they read as the flags that set them. A name
# not listed here is its flag with dashes: `max_diff` -> --max-diff.
PARAMETER_FLAGS = {
    "read(format)": "--input-format",
    "write(format)": "--format",
    "TagDetector(backend)": "--detector",
    "alignment": "--align",
    "n": "--frames",
    "at_time": "--time",
    "elevation_deg": "--elevation",
    "preview(width, height)": "--size",
    "read_bag(parent_frame, child_frame)": "--tf PARENT:CHILD",
    "read_kitti(fps)": "--input-fps",
    "blur_px": "--blur",
}


def as_flags(message: str) -> str:
    """A library message with its `parameter` names turned into command-line flags."""
    import re

    return re.sub(r"`([^`\s][^`]*)`",
                  lambda m: PARAMETER_FLAGS.get(m[1], "--" + m[1].replace("_", "-")), message)


def _one_line(text: str) -> str:
    """``text`` with its line breaks escaped as ``repr`` writes them: a message is one line even
    where it quotes a user's file name that holds a newline (the library quotes names it knows
    are names, :func:`camsmooth.errors.shown_path`; this catches the rest)."""
    return text.replace("\r", "\\r").replace("\n", "\\n")


def _show_warning(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001
    print(f"camsmooth: warning: {_one_line(as_flags(str(message)))}", file=sys.stderr)


class Stopped(BaseException):
    """SIGTERM or SIGHUP, raised where the command is, so that every atomic writer cleans up
    its temporaries as it does for Ctrl-C (SIGINT)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum: int, frame: object) -> None:
    raise Stopped(signum)


def _install_signal_handlers() -> dict[int, object]:
    """Turn SIGTERM and SIGHUP into :class:`Stopped` while a command runs (where nobody else
    handles them); returns the handlers to put back."""
    import signal
    import threading

    saved: dict[int, object] = {}
    if threading.current_thread() is not threading.main_thread():
        return saved  # signals are delivered to the main thread only
    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) in (signal.SIG_DFL, None):
            saved[sig] = signal.signal(sig, _on_signal)
    return saved


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    warnings.showwarning = _show_warning
    saved = _install_signal_handlers()
    try:
        with warnings.catch_warnings():
            if getattr(args, "quiet", False):  # -q: nothing but errors
                warnings.simplefilter("ignore")
            result = args.func(args)
    except CamsmoothError as exc:
        print(f"camsmooth {args.command}: error: {_one_line(as_flags(str(exc)))}", file=sys.stderr)
        return 1
    except MemoryError:  # a bound that was missed: still one line, never numpy's traceback
        print(f"camsmooth {args.command}: error: out of memory: the input or the options ask for more "
              "than this machine has", file=sys.stderr)
        return 1
    except ImportError as exc:  # an optional package imported without camsmooth.lazy's check
        from camsmooth.lazy import OPTIONAL, is_missing, missing_extra

        package = next((name for name in OPTIONAL if is_missing(exc, name)), None)
        if package is None:
            raise
        message = str(missing_extra(package, "this command"))
        print(f"camsmooth {args.command}: error: {message}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"camsmooth {args.command}: interrupted", file=sys.stderr)
        return 130
    except Stopped as exc:
        import signal

        print(f"camsmooth {args.command}: stopped by {signal.Signals(exc.signum).name}; nothing was "
              "left half-written", file=sys.stderr)
        return 128 + exc.signum
    except BrokenPipeError:
        return 0
    finally:
        import signal

        for sig, handler in saved.items():
            signal.signal(sig, handler)
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
