"""Write files whole or not at all: write beside the destination, verify, rename.

Every output of camsmooth takes this one path: a temporary file (or folder) in the target
folder, written; checked whole (:mod:`camsmooth.io.whole`: a PNG up to ``IEND``, an MP4 whose
boxes tile the file, the byte count of bytes written here); renamed onto the destination; noted
in the ledger of written files (:mod:`camsmooth.io.ownership`). On any failure (a full disk, a
file-size limit, SIGTERM and SIGHUP, which the command line turns into an exception like SIGINT)
the old destination is intact and the temporaries are gone, and the error is one line.

A folder is replaced only when everything in it is camsmooth's (:func:`check_dir_target`) or
``force`` says so; a file name that is a folder is refused; an existing file keeps its
permissions; writing through a symbolic link replaces the file it points to, not the link.

Temporaries are named ``.NAME.camsmooth-PID-...`` beside the destination ``NAME`` and noted as
in flight. A run killed outright (SIGKILL, a power cut) cannot remove its own; the next write
to the same destination removes those it noted whose process is gone, and says so (a file of
the user's with such a name is left alone). Two camsmooth processes writing one destination
at once are serialised at the final swap (a lock on the folder), so the result is one of the
two outputs, whole.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path

from camsmooth.errors import CamsmoothError
from camsmooth.io.ownership import (
    MARKER,
    Ledger,
    check_file_target,
    folder_lock,
    foreign_entry,
    forget_partial,
    note_partial,
    record_tree,
    record_written,
    stale_partial,
)
from camsmooth.io.whole import check_whole

__all__ = ["MARKER", "atomic_dir", "atomic_path", "check_dir_target", "check_file_target", "write_bytes",
           "write_text"]

# The temporary folders of the folder outputs this process is building: a file written into
# one is part of that output (noted with it when it is swapped in), not an output of its own.
_BUILDING: set[Path] = set()


def _write_error(path: Path, exc: OSError) -> CamsmoothError:
    why = str(exc.strerror or exc).strip().splitlines()
    return CamsmoothError(f"{path}: could not write ({why[0] if why else type(exc).__name__}); "
                          "nothing was replaced")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _stem(name: str) -> str:
    """``name`` as its temporaries carry it: whole up to 100 bytes, else its first 60
    characters and a hash of the whole (a 241-byte name plus ``.camsmooth-PID-XXXXXXXX.tmp``
    passes the 255 bytes a file name may have; the hash keeps two long names apart)."""
    if len(os.fsencode(name)) <= 100:
        return name
    import hashlib

    return name[:60] + "~" + hashlib.sha1(os.fsencode(name)).hexdigest()[:12]


def _partial_prefix(name: str) -> str:
    """The name start of this process's temporaries for the destination ``name``."""
    return f".{_stem(name)}.camsmooth-{os.getpid()}-"


def _in_build(path: Path) -> bool:
    return any(path.is_relative_to(d) for d in _BUILDING)


def _remove_stale(parent: Path, name: str) -> None:
    """Remove the temporaries a killed run left for ``name`` (noted in flight, their process
    gone); a killed swap's old folder is put back first where the destination is missing."""
    start = f".{_stem(name)}.camsmooth-"
    with contextlib.suppress(OSError):
        for entry in parent.iterdir():
            if not entry.name.startswith(start) or not stale_partial(entry):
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
            forget_partial(entry)
            warnings.warn(f"{parent / name}: removed {entry.name}, a partial output left by an "
                          "interrupted run", stacklevel=3)


def _writable_parent(path: Path) -> Path:
    """The folder ``path`` is written in, checked writable and cleared of the temporaries a
    killed run left for ``path``."""
    parent = path.parent
    if not parent.exists():
        raise CamsmoothError(f"{path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise CamsmoothError(f"{path}: folder {parent} is not writable")
    if not _in_build(parent):
        _remove_stale(parent, path.name)
    return parent


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary file path beside ``path``; verify it and rename it onto ``path`` on
    success.

    On any exception the temporary file is removed and ``path`` is left as it was.
    ``suffix`` (default: the target's) matters to writers that pick a format by extension; it
    also names the kind checked whole (:func:`camsmooth.io.whole.check_whole`).
    """
    path = Path(path)
    if path.is_symlink():  # replace what the link points to, keep the link
        path = path.resolve()
    if path.is_dir():
        raise CamsmoothError(f"{path} is a folder: give a file name to write")
    parent = _writable_parent(path)
    part_of_folder = _in_build(parent.resolve())
    mode = path.stat().st_mode & 0o7777 if path.exists() else 0o666 & ~_umask()
    kind = suffix if suffix is not None else path.suffix
    found = _fingerprint(path)  # what was there when the writing began
    try:
        fd, tmp = tempfile.mkstemp(prefix=_partial_prefix(path.name), suffix=kind, dir=parent)
    except OSError as exc:
        raise _write_error(path, exc) from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        if not part_of_folder:
            note_partial(tmp_path)
        yield tmp_path
        if tmp_path.exists():
            check_whole(tmp_path, kind, path)
            # mkstemp makes the file private (0600): give it the old file's permissions, or the
            # usual ones for a new file.
            os.chmod(tmp_path, mode)
        with folder_lock(parent):
            if _changed_by_someone_else(path, found):
                raise CamsmoothError(f"{path}: changed while camsmooth was writing it; nothing was "
                                     "replaced (run again to write it)")
            os.replace(tmp_path, path)
            if not part_of_folder:
                record_written([path], temporaries=[tmp_path])
    except OSError as exc:  # a full disk, a quota, a vanished folder: one line, nothing replaced
        _discard(tmp_path, part_of_folder)
        raise _write_error(path, exc) from None
    except BaseException:
        _discard(tmp_path, part_of_folder)
        raise


def _fingerprint(path: Path) -> tuple[int, int, int] | None:
    """``(inode, size, modification ns)`` of what is at ``path``, ``None`` for nothing: enough
    to tell that someone changed it during a run (the ownership check ran before the run)."""
    try:
        info = path.stat()
    except FileNotFoundError:
        return None
    return info.st_ino, info.st_size, info.st_mtime_ns


def _changed_by_someone_else(path: Path, found: tuple[int, int, int] | None) -> bool:
    """Whether ``path`` was created or changed, since ``found`` was taken, into something
    camsmooth may not replace: another camsmooth run's finished output may be (the last run
    wins, as it would one after the other); a user's save during the run may not."""
    now = _fingerprint(path)
    return now is not None and now != found and Ledger.read().refusal(path) is not None


def _discard(tmp: Path, part_of_folder: bool) -> None:
    tmp.unlink(missing_ok=True)
    if not part_of_folder:
        forget_partial(tmp)


def check_dir_target(path: str | os.PathLike[str], force: bool = False) -> None:
    """Refuse to replace ``path`` unless it is missing or everything in it may be replaced (a
    file camsmooth wrote and that has not changed since, an empty file, folders of those: see
    :mod:`camsmooth.io.ownership`); ``force`` allows any folder, never a file or a link."""
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise CamsmoothError(f"{path} is a file or a link, not a folder: give another output")
    if force or not path.is_dir():
        return
    with folder_lock(path.parent):  # not while another run swaps in and notes its files
        _refuse_foreign(path)


def _refuse_foreign(path: Path) -> None:
    found = foreign_entry(path)
    if found is None:
        return
    rel, why = found
    tail = "give another output, or `force` to replace the folder and everything in it"
    if why == "read-only":
        raise CamsmoothError(f"{path}: {rel} is read-only: {tail}")
    what = {"link": "a link", "special": "not a plain file"}.get(why)
    raise CamsmoothError(f"{path} holds {rel}, which camsmooth did not write"
                         f"{f' ({what})' if what else ' (or it changed since)'}: {tail}")


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike[str], *, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; it replaces ``path`` on success (see
    :func:`check_dir_target` for which folders may be replaced), and every file in it is noted
    in the ledger. The new folder holds the :data:`MARKER` note."""
    path = Path(path)
    check_dir_target(path, force)
    parent = _writable_parent(path)
    nested = _in_build(parent.resolve())  # a folder inside a folder output: part of that one
    try:
        tmp = Path(tempfile.mkdtemp(prefix=_partial_prefix(path.name), dir=parent))
    except OSError as exc:
        raise _write_error(path, exc) from None
    temporaries = [tmp]
    _BUILDING.add(tmp.resolve())
    try:
        if not nested:
            note_partial(tmp)
        (tmp / MARKER).write_text("written by camsmooth (its ledger of written files says which files "
                                  "it may replace)\n", encoding="utf-8")
        yield tmp
        _check_tree_whole(tmp, path)
        os.chmod(tmp, 0o777 & ~_umask())
        with folder_lock(parent):
            if not force and path.is_dir():  # again: another run may have swapped in meanwhile
                _refuse_foreign(path)
            temporaries += _swap_in(tmp, path, parent, nested)
            if not nested:  # under the lock: the next writer's check must find these files noted
                record_tree(path, temporaries=temporaries)
    except OSError as exc:
        _discard_dir(tmp, temporaries, nested)
        raise _write_error(path, exc) from None
    except BaseException:
        _discard_dir(tmp, temporaries, nested)
        raise
    finally:
        _BUILDING.discard(tmp.resolve())


def _discard_dir(tmp: Path, temporaries: list[Path], nested: bool) -> None:
    shutil.rmtree(tmp, ignore_errors=True)
    if not nested:
        forget_partial(*temporaries)


def _check_tree_whole(tmp: Path, path: Path) -> None:
    """Every file of a folder output checked whole (some were written straight into it)."""
    for root, _, names in os.walk(tmp):
        for name in names:
            f = Path(root, name)
            check_whole(f, f.suffix, path / f.relative_to(tmp))


def _swap_in(new: Path, path: Path, parent: Path, nested: bool) -> list[Path]:
    """Put the folder ``new`` at ``path``; an old folder there is moved aside first (noted in
    flight, so that a run killed between the renames gets it back) and put back when the swap
    fails, then removed. Returns the temporaries made here."""
    if not path.exists():
        os.replace(new, path)
        return []
    old = Path(tempfile.mkdtemp(prefix=_partial_prefix(path.name) + "old-", dir=parent))
    if not nested:
        note_partial(old)
    os.replace(path, old / "content")
    try:
        os.replace(new, path)
    except BaseException:
        os.replace(old / "content", path)  # put the old folder back
        shutil.rmtree(old, ignore_errors=True)
        if not nested:
            forget_partial(old)
        raise
    shutil.rmtree(old, ignore_errors=True)
    return [old]


def write_bytes(path: str | os.PathLike[str], data: bytes, suffix: str | None = None) -> None:
    """Write ``data`` to ``path`` atomically; the file on disk is checked to hold every byte."""
    with atomic_path(path, suffix=suffix) as tmp:
        with tmp.open("wb") as f:
            f.write(data)
        if tmp.stat().st_size != len(data):
            raise CamsmoothError(f"{path}: {tmp.stat().st_size} of {len(data)} bytes reached the disk; "
                                 "nothing was replaced")


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    write_bytes(path, text.encode("utf-8"))
