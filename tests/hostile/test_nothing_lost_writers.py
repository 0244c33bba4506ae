"""Every writer (rerun recording, MP4, PNG, report) goes through one write-beside, verify,
rename path: under a file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored, so a write past it fails
with EFBIG as on a quota) and on a really full disk (a 1 MiB tmpfs) the command stops with one
line and a non-zero exit, the previous output is byte-identical, and no temporary is left.
"""

from __future__ import annotations

import importlib.util
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from hostile_checks import digest

from camsmooth.cli.main import main

SAMPLE_TUM = Path(__file__).resolve().parents[2] / "samples" / "handheld.tum"
CLI = [sys.executable, "-m", "camsmooth"]
needs_rerun = pytest.mark.skipif(importlib.util.find_spec("rerun") is None,
                                 reason="rerun-sdk (the 'rerun' extra) is not installed")


def _limited(limit: int):  # noqa: ANN202 - a preexec_fn
    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def _assert_one_line(done: subprocess.CompletedProcess, *texts: str) -> None:
    err = done.stderr
    assert done.returncode == 1, err
    assert "Traceback" not in err and "Exception ignored" not in err and err.count("\n") == 1, err
    assert any(t in err for t in texts), err


PREVIEWS = {
    "rrd": ["preview", str(SAMPLE_TUM), "-o", "OUT.rrd"],
    "mp4": ["preview", str(SAMPLE_TUM), "-o", "OUT.mp4", "--size", "160x120", "--frames", "20"],
    "png": ["preview", str(SAMPLE_TUM), "-o", "OUT.png", "--size", "160x120"],
    "plot": ["eval", str(SAMPLE_TUM), "-r", str(SAMPLE_TUM), "--plot", "OUT.png"],
    "report": ["eval", str(SAMPLE_TUM), "-r", str(SAMPLE_TUM), "-o", "OUT.json"],
}


@pytest.mark.parametrize("kind", list(PREVIEWS))
def test_a_write_the_size_limit_stops_replaces_nothing(tmp_path, kind):
    if kind == "rrd" and importlib.util.find_spec("rerun") is None:
        pytest.skip("rerun-sdk (the 'rerun' extra) is not installed")
    args = [a.replace("OUT", str(tmp_path / "out")) for a in PREVIEWS[kind]]
    good = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=300)
    assert good.returncode == 0, good.stderr
    before = digest(tmp_path)
    size = min(p.stat().st_size for p in tmp_path.iterdir())  # --plot writes two figures
    done = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=300,
                          preexec_fn=_limited(size // 2))
    _assert_one_line(done, "nothing was replaced")
    assert "File too large" in done.stderr or "not whole" in done.stderr, done.stderr
    assert digest(tmp_path) == before  # the good output, and no temporary


@pytest.fixture
def small_disk(tmp_path):  # noqa: ANN201
    """A 1 MiB tmpfs at ``tmp_path / "disk"``; skips where mounting is not permitted."""
    disk = tmp_path / "disk"
    disk.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "camsmooth-test", str(disk)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here (needs root): {done.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)


@needs_rerun
def test_a_recording_on_a_full_disk_is_one_line_quickly_and_leaves_nothing(tmp_path, small_disk):
    points = tmp_path / "scene"
    assert main(["synth", "orbit", "-o", str(points), "--frames", "5", "--points", "120000",
                 "--no-colmap", "--no-progress"]) == 0
    out = small_disk / "x.rrd"
    assert subprocess.run([*CLI, "preview", str(SAMPLE_TUM), "-o", str(out)], capture_output=True,
                          timeout=300).returncode == 0
    (small_disk / "keep.txt").write_text("the user's\n")
    before = digest(small_disk)
    done = subprocess.run([*CLI, "preview", str(SAMPLE_TUM), "-o", str(out), "--points",
                           str(points / "points.ply")], capture_output=True, text=True, timeout=120)
    _assert_one_line(done, "No space left on device")
    assert digest(small_disk) == before
    assert sorted(os.listdir(small_disk)) == ["keep.txt", "x.rrd"]
