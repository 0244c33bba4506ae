"""What every hostile-input test asserts of a refusal through the command line: a non-zero
exit, one line on stderr (read at the file descriptor, so a C library's or rerun's own lines
count too) that names what was wrong, and the user's files byte-identical."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

from camsmooth.cli.main import main


def digest(folder: Path, skip: str | None = None) -> dict[str, str]:
    """Every file under ``folder`` (hidden ones included) by its SHA-256; files under a
    folder named ``skip`` (a run's own state, say) left out."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and (skip is None or skip not in p.parts)}


def dead_pid() -> int:
    """The id of a process that has exited (so no running process has it, for now)."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file under ``root``, by relative path, with its bytes."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def refused(capfd, argv: list[str], root: Path, *words: str) -> str:  # noqa: ANN001 - pytest's fixture
    """Run ``argv``: a non-zero exit (argparse's 2 included), one line on stderr holding
    ``words``, nothing under ``root`` changed; the line."""
    before = snapshot(root)
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own one-line error
        rc = exc.code
    assert rc not in (0, None)
    err = capfd.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for w in words:
        assert w in err, err
    assert snapshot(root) == before
    return err
