"""Which files camsmooth wrote: the command line replaces those freely, and no others.

Ownership is per file, never per folder. A single file cannot carry a marker in every format
(a KITTI pose file has no comments, a PNG no free text), and a marker inside a folder would
claim everything the user puts there later, so camsmooth keeps a ledger outside the user's
folders: for each file it wrote, the file's device and inode, path, size and the SHA-256 of
its content. An existing file may be replaced when

- it is empty (it holds nothing to lose), or
- the ledger has its inode with the same size and content hash (a renamed output stays
  camsmooth's; an edited one is the user's, even with its old modification time),

and in neither case when its owner's write permission was taken away (a read-only file is the
user's statement that it must stay). A folder may be replaced when everything in it may be:
each file as above, each subfolder likewise; a link or a special file is the user's. A file
named like the folder marker (``.camsmooth``) or ``scene.json`` grants nothing by its name.

The ledger (``written.json``) lives in ``$CAMSMOOTH_STATE_DIR``, else
``$XDG_STATE_HOME/camsmooth``, else ``~/.local/state/camsmooth``; when it cannot be written,
nothing is recorded and the next run over that file needs ``--force``. Beside it,
``partial.json`` notes the temporaries in flight (path, inode, process id): a temporary left by
a run that was killed outright is removed by the next write to its destination only when it is
noted there, its inode matches and its process is gone, so a user's file that merely looks
like a temporary is never touched.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import stat
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from camsmooth.errors import CamsmoothError

LEDGER_NAME = "written.json"
PARTIAL_NAME = "partial.json"
LEDGER_VERSION = 2  # version 1 held no content hash: its entries grant nothing now
LEDGER_LIMIT = 50_000  # entries; past it, files that changed or vanished are forgotten first
MARKER = ".camsmooth"  # a note in every folder camsmooth writes; a file of the ledger like any other


def state_dir() -> Path:
    """The folder of camsmooth's ledger (see the module docstring for the order looked at)."""
    if os.environ.get("CAMSMOOTH_STATE_DIR"):
        return Path(os.environ["CAMSMOOTH_STATE_DIR"])
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(base) / "camsmooth"


def content_hash(path: str | os.PathLike[str]) -> str:
    """SHA-256 of the file's bytes, hex."""
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _identity(st: os.stat_result) -> str:
    return f"{st.st_dev}:{st.st_ino}"


@dataclass(frozen=True)
class WrittenFile:
    """One ledger entry: a file as camsmooth left it."""

    path: str
    size: int
    sha256: str

    @classmethod
    def of(cls, path: Path, st: os.stat_result) -> WrittenFile:
        return cls(str(path), st.st_size, content_hash(path))

    def row(self) -> list:
        return [self.path, self.size, self.sha256]

    @classmethod
    def from_row(cls, row: object) -> WrittenFile | None:
        if (isinstance(row, list) and len(row) == 3 and isinstance(row[0], str)
                and isinstance(row[1], int) and isinstance(row[2], str)):
            return cls(*row)
        return None


class Ledger:
    """The ledger as read once: ``{"dev:ino": WrittenFile}``."""

    def __init__(self, files: dict[str, WrittenFile]) -> None:
        self.files = files

    @classmethod
    def read(cls) -> Ledger:
        """A missing or unreadable ledger reads as empty (the ledger only ever grants)."""
        data = _read_json(state_dir() / LEDGER_NAME)
        return cls(_files_of(data))

    def refusal(self, path: Path, st: os.stat_result | None = None) -> str | None:
        """Why the existing file ``path`` may not be replaced, or None when it may (see the
        module docstring): ``"read-only"`` or ``"not written"``."""
        st = st if st is not None else path.stat()
        if not st.st_mode & stat.S_IWUSR:
            return "read-only"
        entry = self.files.get(_identity(st))
        if st.st_size == 0:
            return None
        if entry is None or entry.size != st.st_size or entry.sha256 != content_hash(path):
            return "not written"
        return None


def _files_of(data: object) -> dict[str, WrittenFile]:
    if not isinstance(data, dict) or data.get("version") != LEDGER_VERSION:
        return {}
    rows = data.get("files")
    files = {}
    for key, row in (rows.items() if isinstance(rows, dict) else ()):
        entry = WrittenFile.from_row(row)
        if entry is not None:
            files[key] = entry
    return files


def _read_json(path: Path) -> object:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


@contextlib.contextmanager
def _locked(name: str) -> Iterator[dict]:
    """The state file ``name``, locked against other camsmooth processes, saved whole on exit.
    The data file is replaced, never rewritten in place, so readers need no lock."""
    folder = state_dir()
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "written.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        data = _read_json(folder / name)
        data = data if isinstance(data, dict) else {}
        yield data
        tmp = folder / f".{name}.{os.getpid()}"
        try:
            tmp.write_text(json.dumps(data), encoding="utf-8")
            os.replace(tmp, folder / name)
        finally:
            tmp.unlink(missing_ok=True)


def _prune(files: dict[str, WrittenFile]) -> None:
    """Forget files that vanished or changed size or inode; past the limit, also the oldest."""
    for key in list(files):
        try:
            st = os.stat(files[key].path)
        except OSError:
            del files[key]
            continue
        if _identity(st) != key or st.st_size != files[key].size:
            del files[key]
    if len(files) > LEDGER_LIMIT:
        for key in list(files)[: len(files) - LEDGER_LIMIT // 2]:
            del files[key]


def record_written(paths: Iterable[str | os.PathLike[str]], *, temporaries: Iterable[Path] = ()) -> None:
    """Note ``paths`` (just written by camsmooth) in the ledger, and forget the in-flight
    ``temporaries`` (renamed or removed by now), in one update; silent when it cannot be."""
    with contextlib.suppress(OSError):
        entries = []
        for p in paths:
            p = Path(p).resolve()
            st = p.stat()
            entries.append((_identity(st), WrittenFile.of(p, st)))
        gone = [str(t) for t in temporaries]
        if entries:
            with _locked(LEDGER_NAME) as data:
                files = _files_of(data)
                if len(files) + len(entries) > LEDGER_LIMIT:
                    _prune(files)
                for key, entry in entries:
                    files.pop(key, None)  # re-inserted last: the newest
                    files[key] = entry
                data.clear()
                data.update(version=LEDGER_VERSION, files={k: e.row() for k, e in files.items()})
        if gone:
            forget_partial(*gone)


def record_tree(folder: Path, *, temporaries: Iterable[Path] = ()) -> None:
    """Note every file under ``folder`` (a folder output just swapped in) in the ledger."""
    files = [Path(root, name) for root, _, names in os.walk(folder) for name in names]
    record_written([f for f in files if not f.is_symlink()], temporaries=temporaries)


def note_partial(path: Path, pid: int | None = None) -> None:
    """Note the temporary ``path`` (just made by process ``pid``, default this one)."""
    with contextlib.suppress(OSError), _locked(PARTIAL_NAME) as data:
        for gone in [p for p in data if not os.path.lexists(p)]:
            del data[gone]  # renamed or removed by a run killed before it could say so
        data[str(path)] = [_identity(os.lstat(path)), os.getpid() if pid is None else pid]


def forget_partial(*paths: str | os.PathLike[str]) -> None:
    with contextlib.suppress(OSError), _locked(PARTIAL_NAME) as data:
        for p in paths:
            data.pop(str(p), None)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process: alive
    return True


def stale_partial(path: Path) -> bool:
    """Whether ``path`` is a temporary camsmooth noted making whose process is gone."""
    row = _read_json(state_dir() / PARTIAL_NAME)
    row = row.get(str(path)) if isinstance(row, dict) else None
    if not (isinstance(row, list) and len(row) == 2 and isinstance(row[1], int)):
        return False
    try:
        same = _identity(os.lstat(path)) == row[0]
    except OSError:
        return False
    return same and not _alive(row[1])


@contextlib.contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``folder``: camsmooth processes swap outputs into it, and note
    them in the ledger, one at a time, and check what is there between the swaps."""
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:  # a folder that cannot be opened for reading: its writers go unserialised
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def check_file_target(path: str | os.PathLike[str], force: bool = False) -> None:
    """Refuse to replace an existing file camsmooth may not replace (module docstring), unless
    ``force``; refuse a folder where a file is to go (``--force`` does not make a folder a file)."""
    path = Path(path)
    if path.is_dir():
        raise CamsmoothError(f"{path} is a folder: give a file name to write")
    if force or not path.exists():
        return
    real = path.resolve()
    with folder_lock(real.parent):  # not while another run renames in and notes its file
        why = Ledger.read().refusal(real)
    if why == "read-only":
        raise CamsmoothError(f"{path} is read-only: give another output, or `force` to replace it")
    if why is not None:
        raise CamsmoothError(
            f"{path} exists and camsmooth did not write it (or it changed since): give another "
            "output, or `force` to replace it"
        )


def foreign_entry(folder: Path) -> tuple[Path, str] | None:
    """The first thing under ``folder`` (relative path, and why) that camsmooth may not
    replace, or None when the whole folder may be replaced."""
    ledger = Ledger.read()
    todo = [folder]
    while todo:
        current = todo.pop()
        for entry in sorted(os.scandir(current), key=lambda e: e.name, reverse=True):
            p = Path(entry.path)
            if entry.is_symlink():
                return p.relative_to(folder), "link"
            if entry.is_dir():
                todo.append(p)
            elif entry.is_file():
                why = ledger.refusal(p, entry.stat())
                if why is not None:
                    return p.relative_to(folder), why
            else:
                return p.relative_to(folder), "special"
    return None
