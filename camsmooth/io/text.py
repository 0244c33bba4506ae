"""Reading input files with user-facing errors: ``file: what is wrong``, never a traceback."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from camsmooth.errors import InputError


def read_text(path: str | os.PathLike[str], what: str = "file", missing: str = "no such file") -> str:
    """The UTF-8 text of ``path``; a missing file, a folder or binary data is an InputError."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8-sig")  # a byte-order mark some editors add is not data
    except FileNotFoundError:
        raise InputError(missing, p) from None
    except IsADirectoryError:
        raise InputError(f"is a folder, not a {what}", p) from None
    except UnicodeDecodeError:
        raise InputError("not a text file", p) from None


def read_json_object(
    path: str | os.PathLike[str], what: str = "JSON file", missing: str = "no such file"
) -> dict[str, Any]:
    """The JSON object in ``path``; bad JSON names the line, a non-object top level is refused."""
    p = Path(path)
    try:
        d = json.loads(read_text(p, what, missing))
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg}", p, exc.lineno) from None
    except RecursionError:
        raise InputError("invalid JSON: nested too deeply", p) from None
    if not isinstance(d, dict):
        article = "an" if what[:1].lower() in "aeiou" else "a"
        raise InputError(f"{article} {what} must hold a JSON object at the top level", p)
    return d


def is_number(s: str) -> bool:
    """Whether ``s`` parses as a float (for locating the bad field of a bad line)."""
    try:
        float(s)
    except ValueError:
        return False
    return True
