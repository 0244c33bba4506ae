"""Write files whole or not at all: a temporary file in the target folder, then a rename.

Nothing of the user's is lost: a folder is replaced only when camsmooth wrote it (it holds
the :data:`MARKER` file that every folder written here gets) or when ``force`` says so; a
file name that is a folder is refused; an existing file keeps its permissions; writing
through a symbolic link replaces the file it points to, not the link. On any failure
(including SIGTERM and SIGHUP, which the command line turns into an exception like SIGINT)
the old destination is intact and the temporaries are gone.

Temporaries are named ``.NAME.camsmooth-PID-...`` beside the destination ``NAME``. A run
killed outright (SIGKILL, a power cut) cannot remove its own; the next write to the same
destination removes those whose process is gone, and says so. Two camsmooth processes
writing one destination at once are serialised at the final swap (a lock on the folder), so
the result is one of the two outputs, whole.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path

from camsmooth.errors import CamsmoothError
from camsmooth.io.ownership import MARKER, check_file_target, record_written

__all__ = ["MARKER", "atomic_dir", "atomic_path", "check_dir_target", "check_file_target", "write_text"]


def _write_error(path: Path, exc: OSError) -> CamsmoothError:
    return CamsmoothError(f"{path}: could not write ({exc.strerror or exc}); nothing was replaced")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _partial_prefix(name: str) -> str:
    """The name start of this process's temporaries for the destination ``name``."""
    return f".{name}.camsmooth-{os.getpid()}-"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process: alive
    return True


def _remove_stale(parent: Path, name: str) -> None:
    """Remove the temporaries a killed run left for ``name`` (their process is gone)."""
    start = f".{name}.camsmooth-"
    with contextlib.suppress(OSError):
        for entry in parent.iterdir():
            pid_text = entry.name[len(start):].split("-", 1)[0] if entry.name.startswith(start) else ""
            if not pid_text.isdigit() or _alive(int(pid_text)):
                continue
            moved_aside = entry / "content"
            if entry.is_dir() and moved_aside.exists() and not (parent / name).exists():
                os.replace(moved_aside, parent / name)  # killed mid-swap: the old output comes back
                warnings.warn(f"{parent / name}: put back the previous output, which an interrupted "
                              "run had moved aside", stacklevel=3)
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)
            warnings.warn(f"{parent / name}: removed {entry.name}, a partial output left by an "
                          "interrupted run", stacklevel=3)


@contextlib.contextmanager
def _folder_lock(folder: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``folder`` (camsmooth processes swap outputs one at a time)."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def _writable_parent(path: Path) -> Path:
    """The folder ``path`` is written in, checked writable and cleared of the temporaries a
    killed run left for ``path``."""
    parent = path.parent
    if not parent.exists():
        raise CamsmoothError(f"{path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise CamsmoothError(f"{path}: folder {parent} is not writable")
    _remove_stale(parent, path.name)
    return parent


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary file path beside ``path``; rename it onto ``path`` on success.

    On any exception the temporary file is removed and ``path`` is left as it was.
    ``suffix`` (default: the target's) matters to writers that pick a format by extension.
    """
    path = Path(path)
    if path.is_symlink():  # replace what the link points to, keep the link
        path = path.resolve()
    if path.is_dir():
        raise CamsmoothError(f"{path} is a folder: give a file name to write")
    parent = _writable_parent(path)
    mode = path.stat().st_mode & 0o7777 if path.exists() else 0o666 & ~_umask()
    fd, tmp = tempfile.mkstemp(
        prefix=_partial_prefix(path.name), suffix=suffix if suffix is not None else path.suffix, dir=parent
    )
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp makes the file private (0600): give it the old file's permissions, or the
        # usual ones for a new file.
        if tmp_path.exists():
            os.chmod(tmp_path, mode)
        with _folder_lock(parent):
            os.replace(tmp_path, path)
            record_written(path)
    except OSError as exc:  # a full disk, a quota, a vanished folder: one line, nothing replaced
        tmp_path.unlink(missing_ok=True)
        raise _write_error(path, exc) from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def check_dir_target(path: str | os.PathLike[str], force: bool = False) -> None:
    """Refuse to replace ``path`` unless it is missing, an empty folder, or a folder
    camsmooth wrote (:data:`MARKER`); ``force`` allows any folder, never a file or a link."""
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise CamsmoothError(f"{path} is a file or a link, not a folder: give another output")
    if path.is_dir() and not force and not (path / MARKER).exists() and any(path.iterdir()):
        raise CamsmoothError(
            f"{path} is a folder camsmooth did not write (it has no {MARKER} marker); "
            "give another output, or `force` to replace it and everything in it"
        )


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike[str], *, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; it replaces ``path`` on success (see
    :func:`check_dir_target` for which folders may be replaced). The new folder holds the
    :data:`MARKER` file."""
    path = Path(path)
    check_dir_target(path, force)
    parent = _writable_parent(path)
    tmp = Path(tempfile.mkdtemp(prefix=_partial_prefix(path.name), dir=parent))
    try:
        # marked from the start: the files written into it are camsmooth's by their folder,
        # so the ledger of single files is not written once per file of a folder output
        (tmp / MARKER).write_text("written by camsmooth; it may replace this folder\n", encoding="utf-8")
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
        with _folder_lock(parent):
            check_dir_target(path, force)  # again: another run may have swapped in meanwhile
            _swap_in(tmp, path, parent)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise _write_error(path, exc) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _swap_in(new: Path, path: Path, parent: Path) -> None:
    """Put the folder ``new`` at ``path``; an old folder there is moved aside first and put
    back when the swap fails, then removed."""
    if not path.exists():
        os.replace(new, path)
        return
    old = Path(tempfile.mkdtemp(prefix=_partial_prefix(path.name) + "old-", dir=parent))
    os.replace(path, old / "content")
    try:
        os.replace(new, path)
    except BaseException:
        os.replace(old / "content", path)  # put the old folder back
        shutil.rmtree(old, ignore_errors=True)
        raise
    shutil.rmtree(old, ignore_errors=True)


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
