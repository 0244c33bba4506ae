"""Hostile inputs that asked for memory, hung or crashed in C: through ``python -m camsmooth``
in a subprocess under a memory cap and a timeout, each ends as one line on stderr and a
non-zero exit (or a correct result) in seconds, with the user's files unchanged."""

from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
from hostile_checks import digest

MEMORY = 3 * 1024**3  # bytes of address space: the imports (numpy, scipy, OpenBLAS) need about 1.5 GB
TIMEOUT = 60  # seconds; every case here ends in a few


def _capped() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "CAMSMOOTH_STATE_DIR": str(cwd / ".state"), "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "camsmooth", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=TIMEOUT, preexec_fn=_capped)


def _refused(folder: Path, args: list[str], *words: str, code: int = 1) -> str:
    before = digest(folder, ".state")
    r = _run(args, folder)
    lines = r.stderr.strip().splitlines()
    assert "Traceback" not in r.stderr, r.stderr
    assert r.returncode == code and len(lines) == 1, (r.returncode, r.stderr)
    assert all(w in lines[0] for w in words), lines[0]
    assert digest(folder, ".state") == before
    return lines[0]


def _tum(path: Path, times) -> Path:
    path.write_text("".join(f"{t!r} {math.cos(0.1 * i)!r} {math.sin(0.1 * i)!r} 0.5 0 0 0 1\n"
                            for i, t in enumerate(times)))
    return path


@pytest.fixture
def good(tmp_path: Path) -> Path:
    return _tum(tmp_path / "good.tum", [1.4e9 + 0.1 * i for i in range(30)])


def test_one_bad_stamp_before_unix_times_smooths_in_bounded_memory(tmp_path):
    """First stamp ``1``, the rest Unix time: the knot grid follows the poses, not the 44-year
    span (it asked for 292 GiB); the step is a gap and each side is smoothed alone."""
    src = _tum(tmp_path / "bad.tum", [1.0] + [1.4e9 + 0.1 * i for i in range(1, 40)])
    out = tmp_path / "out.tum"
    r = _run(["fit", str(src), "-o", str(out), "--smooth", "auto", "-q"], tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    stamps = [float(line.split()[0]) for line in out.read_text().splitlines()[1:]]
    assert stamps == [1.0] + [1.4e9 + 0.1 * i for i in range(1, 40)]


@pytest.mark.parametrize("args, words, code", [
    (["fit", "good.tum", "-o", "o.tum", "--frames", "50000000"], ("10,000,000", "--frames"), 1),
    (["synth", "orbit", "-o", "s", "--fps", "1e9", "--duration", "1", "--points", "10"], ("10,000,000",), 1),
    (["synth", "orbit", "-o", "s", "--images", "--width", "100000", "--height", "100000", "--frames", "3"],
     ("--width", "8,192"), 2),
    (["synth", "tags", "-o", "s", "--images", "--blur", "1e6", "--frames", "3", "--points", "10"],
     ("--blur", "100"), 1),
], ids=["fit-frames-5e7", "synth-fps-1e9", "synth-images-100000", "synth-blur-1e6"])
def test_sizes_past_the_bounds_are_refused_before_allocating(tmp_path, good, args, words, code):
    if "--images" in args:
        pytest.importorskip("cv2")
    _refused(tmp_path, args, *words, code=code)
    assert not (tmp_path / "s").exists() and not (tmp_path / "o.tum").exists()


def test_positions_of_1e200_do_not_reach_the_svd(tmp_path, good):
    far = tmp_path / "far.tum"
    far.write_text("".join(f"{1.4e9 + 0.1 * i!r} {1e200 * math.cos(i)!r} {1e200 * math.sin(i)!r} 0 0 0 0 1\n"
                           for i in range(30)))
    _refused(tmp_path, ["eval", str(far), str(good)], "positions", "1e+12")


@pytest.mark.parametrize("args", [["fit", "/dev/zero", "-o", "o.tum"],
                                  ["fit", "/dev/urandom", "-o", "o.tum", "--input-format", "tum"],
                                  ["fit", "k.txt", "--input-format", "kitti", "-o", "o.tum",
                                   "--times", "/dev/zero"]],
                         ids=["zero", "urandom", "times-zero"])
def test_endless_devices_are_read_with_a_bound(tmp_path, args):
    (tmp_path / "k.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0.1 0 1 0 0 0 0 1 0\n")
    _refused(tmp_path, args, "/dev/")


def test_a_ply_header_line_over_1kb_is_refused_before_open3d_aborts(tmp_path, good):
    pytest.importorskip("open3d")
    ply = tmp_path / "long.ply"
    ply.write_text("ply\nformat ascii 1.0\ncomment " + "x" * 3000 + "\nelement vertex 1\nproperty float x\n"
                   "property float y\nproperty float z\nend_header\n0 0 0\n")
    _refused(tmp_path, ["preview", str(good), "-o", "p.rrd", "--points", str(ply)],
             "long.ply", "header line 3")


def test_an_endless_device_named_like_an_image_is_skipped_not_read(tmp_path):
    """A frame of a detect folder that links to /dev/zero is an unreadable frame (skipped and
    said), not a read that takes all the memory there is."""
    pytest.importorskip("cv2")
    (tmp_path / "imgs").mkdir()
    (tmp_path / "imgs" / "a.png").symlink_to("/dev/zero")
    (tmp_path / "k.json").write_text('{"camera_matrix": [50, 0, 32, 0, 50, 24, 0, 0, 1], '
                                     '"distortion_coefficients": [0, 0, 0, 0, 0], '
                                     '"image_width": 64, "image_height": 48}')
    r = _run(["detect", "imgs", "--intrinsics", "k.json", "--tag-id", "0", "--tag-size", "0.1",
              "-o", "o.tum", "--workers", "1", "--no-progress"], tmp_path)
    assert "Traceback" not in r.stderr and "out of memory" not in r.stderr, r.stderr
    assert r.returncode == 1 and "a.png: unreadable image, skipped" in r.stderr, r.stderr
    assert not (tmp_path / "o.tum").exists()


def test_opencv_says_nothing_ahead_of_camsmooth_about_a_damaged_image(tmp_path):
    """A damaged PNG: camsmooth's own warning names the frame; OpenCV's "[ WARN:...]
    grfmt_png.cpp" line no longer comes before it."""
    cv2 = pytest.importorskip("cv2")
    import numpy as np

    (tmp_path / "imgs").mkdir()
    ok, buf = cv2.imencode(".png", np.zeros((48, 64), np.uint8))
    damaged = bytearray(buf.tobytes())
    damaged[40:60] = b"x" * 20
    (tmp_path / "imgs" / "a.png").write_bytes(bytes(damaged))
    (tmp_path / "k.json").write_text('{"camera_matrix": [50, 0, 32, 0, 50, 24, 0, 0, 1], '
                                     '"distortion_coefficients": [0, 0, 0, 0, 0], '
                                     '"image_width": 64, "image_height": 48}')
    env_free = {k: v for k, v in os.environ.items() if k != "OPENCV_LOG_LEVEL"}
    r = subprocess.run([sys.executable, "-m", "camsmooth", "detect", "imgs", "--intrinsics", "k.json",
                        "--tag-id", "0", "--tag-size", "0.1", "-o", "o.tum", "--workers", "1",
                        "--no-progress"], cwd=tmp_path, env={**env_free, "CAMSMOOTH_STATE_DIR":
                                                             str(tmp_path / ".state")},
                       capture_output=True, text=True, timeout=TIMEOUT)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 2, r.stderr
    assert lines[0] == "camsmooth: warning: a.png: unreadable image, skipped"
    assert lines[1].startswith("camsmooth detect: error:")
