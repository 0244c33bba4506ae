"""The library's messages name its parameters (`tag_size`); the command line shows them as
the flags that set them (--tag-size). No library message names a flag itself."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from camsmooth.cli.main import as_flags

PACKAGE = Path(__file__).resolve().parents[2] / "camsmooth"  # the command line (cli/) names its own flags
FLAG = re.compile(r"(^|[\s(])--[a-z]")


def _message_strings(tree: ast.AST):
    """The string parts of every ``raise ...(...)`` and ``warnings.warn(...)`` call."""
    for node in ast.walk(tree):
        call = None
        if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
            call = node.exc
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == "warn"):
            call = node
        if call is None:
            continue
        for arg in ast.walk(call):
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                yield node.lineno, arg.value


def test_no_library_message_names_a_command_line_flag():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for line, text in _message_strings(ast.parse(path.read_text(encoding="utf-8"))):
            if FLAG.search(text):
                found.append(f"{path.relative_to(PACKAGE.parent)}:{line}: {text!r}")
    assert not found, "\n".join(found)


def test_parameters_read_as_flags_on_the_command_line():
    assert as_flags("give `tag_size` (metres)") == "give --tag-size (metres)"
    assert as_flags("`max_diff` (0.01 s) or `offset`") == "--max-diff (0.01 s) or --offset"
    assert as_flags("use `read(format)` (tum, euroc)") == "use --input-format (tum, euroc)"
    assert as_flags("or `write(format)`") == "or --format"
    assert as_flags("use `alignment` none") == "use --align none"
    assert as_flags("`at_time` 3 s is outside") == "--time 3 s is outside"
    assert as_flags("with `read_bag(parent_frame, child_frame)`") == "with --tf PARENT:CHILD"
    assert as_flags("no parameters here, 2 * 3 ` ` quoted") == "no parameters here, 2 * 3 ` ` quoted"
