"""Reading input files with user-facing errors: ``file: what is wrong``, never a traceback."""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path
from typing import Any

from camsmooth.errors import InputError, shown

# A pipe (``cat f | camsmooth fit /dev/stdin``, the shell's ``<(...)``) or a device can be
# read once only, and the format is told from the first lines before the reader parses the
# file: such an input is read whole into memory, once, and sniffing and parsing both use
# those bytes. At most this much (a million TUM poses are about 80 MB; /dev/zero never ends).
STREAM_LIMIT = 256 << 20
_streams: dict[tuple[int, int], bytes] = {}  # (device, inode) -> the bytes, until parsed


def stream_bytes(path: str | os.PathLike[str], keep: bool = True) -> bytes | None:
    """The whole content of an input that cannot be read twice (anything but a regular file
    or a folder: a pipe, ``/dev/stdin``, ``/dev/fd/N``, a device), read once, at most
    :data:`STREAM_LIMIT` bytes, and held until a reader takes it (``keep=False``); ``None``
    for a regular file, a folder or a path that is not there."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    if stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode):
        return None
    key = (st.st_dev, st.st_ino)
    data = _streams.get(key)
    if data is None:
        chunks, size = [], 0
        with open(path, "rb") as f:
            while size <= STREAM_LIMIT and (chunk := f.read(1 << 20)):
                chunks.append(chunk)
                size += len(chunk)
        if size > STREAM_LIMIT:
            raise InputError(f"more than {STREAM_LIMIT >> 20} MiB from a pipe or device: save it to "
                             "a file and read that", path)
        data = _streams[key] = b"".join(chunks)
    if not keep:
        del _streams[key]
    return data


def read_text(path: str | os.PathLike[str], what: str = "file", missing: str = "no such file",
              keep: bool = False) -> str:
    """The UTF-8 text of ``path``; a missing file, a folder or binary data is an InputError.
    A pipe or device is read through :func:`stream_bytes` (``keep``: leave its bytes held for
    a later read, as format sniffing does)."""
    p = Path(path)
    try:
        held = stream_bytes(p, keep=keep)
        if held is not None:
            return held.decode("utf-8-sig")
        return p.read_text(encoding="utf-8-sig")  # a byte-order mark some editors add is not data
    except FileNotFoundError:
        raise InputError(missing, p) from None
    except IsADirectoryError:
        raise InputError(f"is a folder, not a {what}", p) from None
    except UnicodeDecodeError:
        raise InputError("not a text file", p) from None


MAX_JSON_INT_DIGITS = 400  # no value camsmooth reads has more (a nanosecond stamp has 19)


class _HugeNumber(Exception):
    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text


def _json_int(text: str) -> int:
    """An integer of a JSON text; refuses thousands of digits before ``int()`` does (Python
    raises a ValueError past 4300 digits, and the conversion is quadratic below that)."""
    if len(text) > MAX_JSON_INT_DIGITS:
        raise _HugeNumber(text)
    return int(text)


def parse_json(text: str, path: object) -> Any:
    """The value of the JSON ``text`` read from ``path``; bad JSON, nesting too deep and
    integers of more than :data:`MAX_JSON_INT_DIGITS` digits are one :class:`InputError`."""
    try:
        return json.loads(text, parse_int=_json_int)
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg}", path, exc.lineno) from None
    except RecursionError:
        raise InputError("invalid JSON: nested too deeply", path) from None
    except _HugeNumber as exc:
        raise InputError(f"a number of {len(exc.text)} digits ({shown(exc.text)}): not a value of any "
                         "field", path) from None


def read_json_object(
    path: str | os.PathLike[str], what: str = "JSON file", missing: str = "no such file"
) -> dict[str, Any]:
    """The JSON object in ``path``; bad JSON names the line, a non-object top level is refused."""
    p = Path(path)
    d = parse_json(read_text(p, what, missing), p)
    if not isinstance(d, dict):
        article = "an" if what[:1].lower() in "aeiou" else "a"
        raise InputError(f"{article} {what} must hold a JSON object at the top level", p)
    return d


def finite_json(obj: Any, where: str = "") -> tuple[Any, list[str]]:
    """``(copy, keys)``: a JSON-like ``obj`` (dicts, lists, numbers, ...) with every float that
    JSON cannot hold (NaN, +-inf: Python's ``json`` writes them as the invalid literals
    ``NaN`` / ``Infinity``) replaced by ``None``, and where they were (``ape.rmse``,
    ``poses[3].t``), in order."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None, [where or "(the value)"]
    if isinstance(obj, dict):
        out, keys = {}, []
        for k, v in obj.items():
            out[k], more = finite_json(v, f"{where}.{k}" if where else str(k))
            keys += more
        return out, keys
    if isinstance(obj, (list, tuple)):
        pairs = [finite_json(v, f"{where}[{i}]") for i, v in enumerate(obj)]
        return [v for v, _ in pairs], [k for _, ks in pairs for k in ks]
    return obj, []


def is_number(s: str) -> bool:
    """Whether ``s`` parses as a float (for locating the bad field of a bad line)."""
    try:
        float(s)
    except ValueError:
        return False
    return True
