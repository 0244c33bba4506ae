"""pycolmap's glog takes SIGTERM when it loads (a stack dump, the process gone before Python's
handler runs); camsmooth takes it back, so a stopped command still cleans up after itself."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

PROBE = """
import os, signal, sys, time
def stopped(signum, frame):
    print("python handler ran", flush=True)
    sys.exit(3)
signal.signal(signal.SIGTERM, stopped)
{load}
os.kill(os.getpid(), signal.SIGTERM)
time.sleep(5)
print("still alive")
"""


def _run(load: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", PROBE.format(load=load)], capture_output=True, text=True,
                          timeout=60)


def test_glog_takes_sigterm_from_a_bare_import():
    """The fault being guarded against (if pycolmap ever stops doing this, the guard is moot)."""
    pytest.importorskip("pycolmap")
    bare = _run("import pycolmap")
    if "python handler ran" in bare.stdout:
        pytest.skip("this pycolmap leaves SIGTERM to Python")
    assert bare.returncode != 3 and "SIGTERM" in bare.stderr


def test_import_pycolmap_keeps_python_s_sigterm_handler():
    pytest.importorskip("pycolmap")
    done = _run("from camsmooth.lazy import import_pycolmap; import_pycolmap()")
    assert done.returncode == 3 and "python handler ran" in done.stdout, done.stderr[-500:]
    assert "stack trace" not in done.stderr and "SIGTERM" not in done.stderr


def test_every_import_of_pycolmap_goes_through_the_guard():
    bare = []
    for path in sorted((REPO / "camsmooth").rglob("*.py")) + sorted((REPO / "cli").rglob("*.py")):
        if path.name == "lazy.py" and path.parent.name == "camsmooth":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            if any(n.split(".")[0] == "pycolmap" for n in names):
                bare.append(f"{path.relative_to(REPO)}:{node.lineno}")
    assert not bare, bare
