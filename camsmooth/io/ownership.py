"""Which files camsmooth wrote: the command line replaces those freely, and no others.

A folder camsmooth writes carries its :data:`MARKER` file. A single file
cannot carry a marker in every format (a KITTI pose file has no comments, a PNG no free
text), so camsmooth keeps a small ledger instead, outside the user's folders: for each file it
wrote, the file's device and inode, its size and its modification time in nanoseconds. A file
is camsmooth's while all four still match, so a file the user edited, replaced or created
is not. The ledger lives in ``$CAMSMOOTH_STATE_DIR``, else ``$XDG_STATE_HOME/camsmooth``,
else ``~/.local/state/camsmooth``; when it cannot be written, nothing is recorded and the
next run over that file needs ``--force``.

Three kinds of existing file may always be replaced: an empty file (it holds nothing to
lose), a file inside a folder camsmooth wrote, and a file in the ledger.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from collections.abc import Iterator
from pathlib import Path

from camsmooth.errors import CamsmoothError

LEDGER_NAME = "written.json"
LEDGER_LIMIT = 20_000  # entries; past it, files that changed since are forgotten first
MARKER = ".camsmooth"  # in every folder camsmooth writes: it may replace such a folder


def state_dir() -> Path:
    """The folder of camsmooth's ledger (see the module docstring for the order looked at)."""
    if os.environ.get("CAMSMOOTH_STATE_DIR"):
        return Path(os.environ["CAMSMOOTH_STATE_DIR"])
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(base) / "camsmooth"


def _identity(st: os.stat_result) -> str:
    return f"{st.st_dev}:{st.st_ino}"


def _matches(entry: object, st: os.stat_result) -> bool:
    return isinstance(entry, list) and len(entry) == 3 and entry[1:] == [st.st_size, st.st_mtime_ns]


def _read_ledger(path: Path) -> dict[str, list]:
    """The ledger as ``{"dev:ino": [path, size, mtime_ns]}``; a missing or unreadable one reads
    as empty (the ledger only ever grants)."""
    try:
        entries = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return entries if isinstance(entries, dict) else {}


@contextlib.contextmanager
def _ledger_for_update() -> Iterator[dict[str, list]]:
    """The ledger, locked against other camsmooth processes, saved whole on exit. The data
    file is replaced, never rewritten in place, so readers need no lock."""
    folder = state_dir()
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "written.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        entries = _read_ledger(folder / LEDGER_NAME)
        yield entries
        tmp = folder / f".{LEDGER_NAME}.{os.getpid()}"
        tmp.write_text(json.dumps(entries), encoding="utf-8")
        os.replace(tmp, folder / LEDGER_NAME)


def _prune(entries: dict[str, list]) -> None:
    """Forget files that changed or vanished; past the limit, also the oldest half."""
    for key in list(entries):
        entry = entries[key]
        try:
            st = os.stat(entry[0])
        except (OSError, TypeError, IndexError):
            del entries[key]
            continue
        if _identity(st) != key or not _matches(entry, st):
            del entries[key]
    if len(entries) > LEDGER_LIMIT:
        for key in list(entries)[: len(entries) - LEDGER_LIMIT // 2]:
            del entries[key]


def record_written(path: str | os.PathLike[str]) -> None:
    """Note ``path`` (just written by camsmooth) in the ledger; silent when it cannot be."""
    path = Path(path).resolve()
    if (path.parent / MARKER).exists():
        return  # the folder is camsmooth's already
    try:
        st = path.stat()
        with _ledger_for_update() as entries:
            if len(entries) >= LEDGER_LIMIT:
                _prune(entries)
            entries.pop(_identity(st), None)  # re-inserted last: the newest
            entries[_identity(st)] = [str(path), st.st_size, st.st_mtime_ns]
    except OSError:
        pass  # a read-only home: the next run over this file needs --force


def written_by_camsmooth(path: str | os.PathLike[str]) -> bool:
    """Whether the existing file ``path`` is camsmooth's own (see the module docstring)."""
    path = Path(path).resolve()
    st = path.stat()
    if st.st_size == 0 or (path.parent / MARKER).exists():
        return True
    return _matches(_read_ledger(state_dir() / LEDGER_NAME).get(_identity(st)), st)


def check_file_target(path: str | os.PathLike[str], force: bool = False) -> None:
    """Refuse to replace an existing file camsmooth did not write, unless ``force``; refuse a
    folder where a file is to go (``--force`` does not make a folder a file)."""
    path = Path(path)
    if path.is_dir():
        raise CamsmoothError(f"{path} is a folder: give a file name to write")
    if force or not path.exists():
        return
    if not written_by_camsmooth(path):
        raise CamsmoothError(
            f"{path} exists and camsmooth did not write it (or it changed since): give another "
            "output, or `force` to replace it"
        )
