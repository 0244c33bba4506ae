"""Nothing of the user's is lost: outputs never replace what camsmooth did not write, keep
file modes and links, refuse colliding names, survive SIGTERM, and verify COLMAP writes."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

import camsmooth as cs
from camsmooth.cli.main import main
from camsmooth.io.atomic import MARKER

SAMPLE_MODEL = Path(__file__).resolve().parents[2] / "samples" / "colmap-splatam" / "sparse" / "0"
SAMPLE_TUM = Path(__file__).resolve().parents[2] / "samples" / "handheld.tum"


def _one_line_error(capsys, text: str) -> None:
    err = capsys.readouterr().err.strip()
    assert text in err, err
    assert "Traceback" not in err and "\n" not in err, err


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_a_folder_of_the_users_is_never_replaced(tmp_path, capsys):
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "notes.txt").write_text("my notes")
    (proj / "img_0001.png").write_bytes(b"\x89PNG not really")
    before = _snapshot(proj)
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(proj), "-q"]) == 1
    _one_line_error(capsys, "camsmooth did not write")
    assert _snapshot(proj) == before
    assert [p.name for p in tmp_path.iterdir()] == ["proj"]  # no temporaries
    # a folder camsmooth wrote is replaced freely; --force replaces any folder
    out = tmp_path / "model"
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(out), "-q"]) == 0
    assert (out / MARKER).is_file() and (out / "images.bin").is_file()
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(out), "-q", "--frames", "20"]) == 0
    assert len(cs.read(out)) == 20
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(proj), "-q", "--force"]) == 0
    assert not (proj / "notes.txt").exists() and (proj / MARKER).is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model", "proj"]


def test_a_file_or_a_link_is_not_replaced_by_a_folder(tmp_path, capsys):
    f = tmp_path / "model"
    f.write_text("a file")
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(f), "--format", "colmap", "-q"]) == 1
    _one_line_error(capsys, "is a file or a link")
    assert f.read_text() == "a file"
    target = tmp_path / "elsewhere"
    target.mkdir()
    link = tmp_path / "link"
    link.symlink_to(target)
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(link), "--format", "colmap", "-q", "--force"]) == 1
    _one_line_error(capsys, "is a file or a link")
    assert link.is_symlink()


def test_file_outputs_keep_modes_and_links_and_refuse_folders(tmp_path, capsys):
    out = tmp_path / "out.tum"
    assert main(["fit", str(SAMPLE_TUM), "-o", str(out), "-q"]) == 0
    os.chmod(out, 0o600)
    assert main(["fit", str(SAMPLE_TUM), "-o", str(out), "-q", "--frames", "10"]) == 0
    assert (out.stat().st_mode & 0o777) == 0o600 and len(cs.read(out)) == 10
    real = tmp_path / "real.tum"
    real.write_text("")
    link = tmp_path / "via-link.tum"
    link.symlink_to(real)
    assert main(["fit", str(SAMPLE_TUM), "-o", str(link), "-q"]) == 0
    assert link.is_symlink() and len(cs.read(real)) > 10
    folder = tmp_path / "a-folder.tum"
    folder.mkdir()
    assert main(["fit", str(SAMPLE_TUM), "-o", str(folder), "-q"]) == 1
    _one_line_error(capsys, "is a folder: give a file name")


def test_colliding_outputs_are_refused(tmp_path, capsys):
    out = tmp_path / "p.tum"
    out.write_text("keep me")
    for extra in (["--diagnostics", str(out)], ["--intrinsics-out", str(out)]):
        code = main(["detect", str(tmp_path), "-o", str(out), "--tag-id", "0", "--tag-size", "0.1",
                     "--intrinsics", str(tmp_path / "cam.yaml"), *extra])
        assert code == 1
        _one_line_error(capsys, "name the same file")
    assert out.read_text() == "keep me"


def test_a_model_that_does_not_write_whole_replaces_nothing(tmp_path, monkeypatch):
    import pycolmap

    out = tmp_path / "model"
    cs.write(cs.read(SAMPLE_MODEL), out, format="colmap")
    before = _snapshot(out)

    def short_write(self, folder):  # what a full disk leaves: empty files
        for name in ("cameras.bin", "images.bin", "points3D.bin"):
            Path(folder, name).write_bytes(b"")

    monkeypatch.setattr(pycolmap.Reconstruction, "write", short_write)
    with pytest.raises(cs.CamsmoothError, match="did not write whole"):
        cs.write(cs.read(SAMPLE_MODEL), out, format="colmap")
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_mid_write_leaves_the_old_output_and_no_temporaries(tmp_path, sig, capsys, monkeypatch):
    """The signal arrives while the temporary output is half written (sent from inside the
    write, so the timing is certain): the command stops with one line and 128 + signal."""
    out = tmp_path / "big.tum"
    out.write_text("the previous output\n")
    real_write = Path.write_text

    def half_then_signal(self, data, *args, **kwargs):
        if self.name.startswith(".big.tum."):
            real_write(self, data[: len(data) // 2], *args, **kwargs)
            os.kill(os.getpid(), sig)
            time.sleep(1.0)  # the handler raises here, in the main thread
        return real_write(self, data, *args, **kwargs)

    saved = {s_: signal.getsignal(s_) for s_ in (signal.SIGTERM, signal.SIGHUP)}
    try:
        for s_ in saved:
            signal.signal(s_, signal.SIG_DFL)
        monkeypatch.setattr(Path, "write_text", half_then_signal)
        code = main(["fit", str(SAMPLE_TUM), "-o", str(out), "--frames", "5000", "-q", "--force"])
    finally:
        for s_, h in saved.items():
            signal.signal(s_, h)
    assert code == 128 + sig
    _one_line_error(capsys, f"stopped by {signal.Signals(sig).name}")
    assert out.read_text() == "the previous output\n"
    assert [p.name for p in tmp_path.iterdir()] == ["big.tum"]


@pytest.mark.parametrize("args, message", [
    (["--fps", "1e12"], "frames would need about"),
    (["--frames", "1000000000"], "frames would need about"),
    (["--duration", "1e300", "--fps", "30"], "frames would need about"),
    (["--smooth", "1e300"], "at most 1e+06"),
    (["--smooth", "auto", "--keys", "every:1e20"], "expected every:K with an integer K"),
])
def test_unbounded_numbers_are_refused_with_one_line(tmp_path, capsys, args, message):
    out = tmp_path / "o.tum"
    assert main(["fit", str(SAMPLE_TUM), "-o", str(out), *args]) == 1
    _one_line_error(capsys, message)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_full_disk_is_one_line_and_replaces_nothing(tmp_path, capsys, monkeypatch):
    import errno

    out = tmp_path / "o.tum"
    out.write_text("old\n")

    def no_space(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_text", no_space)
    assert main(["fit", str(SAMPLE_TUM), "-o", str(out), "-q", "--force"]) == 1
    _one_line_error(capsys, "could not write (No space left on device); nothing was replaced")
    monkeypatch.undo()
    assert out.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["o.tum"]


def test_silent_bad_values_are_refused_or_said():
    from camsmooth.geometry import rotations as rt

    with pytest.raises(cs.CamsmoothError, match="whole number of pixels"):
        cs.Camera(640.7, 480, 500.0, 500.0, 320.0, 240.0)
    with pytest.raises(cs.CamsmoothError, match="positive size"):
        cs.Camera(-640, 480, 500.0, 500.0, 320.0, 240.0)
    with pytest.raises(cs.CamsmoothError, match="finite"):
        cs.Camera(640, 480, 500.0, 500.0, 320.0, 240.0, "OPENCV", (float("nan"), 0.0, 0.0, 0.0))
    m = np.tile(np.eye(4), (3, 1, 1))
    m[1, 0, 0] = -1.0  # a reflection
    with pytest.raises(cs.CamsmoothError, match="pose 1: its rotation part has determinant -1"):
        cs.Trajectory.from_matrices(np.arange(3.0), m)
    m[1, 0, 0] = 0.0  # singular
    with pytest.raises(cs.CamsmoothError, match="determinant 0"):
        cs.Trajectory.from_matrices(np.arange(3.0), m)
    m[1, :3, :3] = 2.0 * np.eye(3)  # scaled
    with pytest.warns(UserWarning, match=r"pose 1: its rotation part is off a rotation by 3 "):
        traj = cs.Trajectory.from_matrices(np.arange(3.0), m)
    np.testing.assert_allclose(traj.rotation_matrices()[1], np.eye(3), atol=1e-12)
    # near-coincident keys 2 deg apart: the interpolating curve swings; it is said
    t = np.array([0, 1, 1.001, 2, 3.0])
    q = rt.quat_from_euler("ZYX", np.c_[np.radians([0, 10, 12, 20, 30]), np.zeros((5, 2))])
    with pytest.warns(UserWarning, match=r"keys 1 and 2 \(t = 1 and 1.001 s\) are 0.001 s apart"):
        cs.fit(cs.Trajectory(t, q, np.zeros((5, 3))))


@pytest.mark.parametrize("names, fmt, message", [
    (["a b.png", "b.png", "c.png"], "colmap-text", "has white space"),
    (["", "b.png", "c.png"], "colmap", "is empty"),
    (["../../x.png", "b.png", "c.png"], "transforms", "would point outside the dataset"),
    (["/etc/passwd", "b.png", "c.png"], "transforms", "would point outside the dataset"),
])
def test_names_that_would_corrupt_or_escape_an_output_are_refused(tmp_path, names, fmt, message):
    cam = cs.Camera(640, 480, 500.0, 500.0, 320.0, 240.0)
    traj = cs.Trajectory(np.arange(3.0), [[1.0, 0, 0, 0]] * 3, np.zeros((3, 3)), names=names, cameras=cam)
    out = tmp_path / ("transforms.json" if fmt == "transforms" else "model")
    kw = {"text": True} if fmt == "colmap-text" else {}
    with pytest.raises(cs.CamsmoothError, match=message):
        cs.write(traj, out, format=fmt.removesuffix("-text"), **kw)
    assert list(tmp_path.iterdir()) == []


def test_more_unbounded_numbers_and_bad_outputs_are_one_line(tmp_path, capsys):
    gt = tmp_path / "gt.tum"
    cs.write(cs.read(SAMPLE_TUM), gt)
    cases = [
        (["eval", str(gt), "-r", str(gt), "--plot", str(tmp_path / "x.xyz")], "a plot is written as"),
        (["preview", str(gt), "-o", str(tmp_path / "p.png"), "--sheet", "1000x1000"], "at most 400 frames"),
    ]
    for args, message in cases:
        assert main(args) == 1
        _one_line_error(capsys, message)
    for args, message in [(["synth", "orbit", "-o", str(tmp_path / "s"), "--points", "1000000000"],
                           "at most 10,000,000 points"),
                          (["preview", str(gt), "-o", str(tmp_path / "p.mp4"), "--frames", "100000000"],
                           "at most 100,000 frames")]:
        with pytest.raises(SystemExit) as exc:  # argparse: usage and one error line, exit 2
            main(args)
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gt.tum"]


def test_empty_and_oversized_frames_are_skipped_like_truncated_ones():
    import cv2

    from camsmooth.apriltag.detect import TagDetector
    from camsmooth.apriltag.layouts import Layout
    from camsmooth.apriltag.pipeline import png_size, process_frame
    from camsmooth.apriltag.sources import Frame

    cam = cs.Camera(640, 480, 500.0, 500.0, 320.0, 240.0)
    ok, png = cv2.imencode(".png", np.full((480, 640), 200, np.uint8))
    good = png.tobytes()
    huge = bytearray(good)
    huge[16:24] = (30000).to_bytes(4, "big") + (30000).to_bytes(4, "big")  # declares 30000x30000
    assert png_size(huge) == (30000, 30000) and png_size(good) == (640, 480)
    kw = {"detector": TagDetector(), "camera": cam, "layout": Layout.single(0, 0.1, "36h11")}
    for data in (b"", bytes(huge), good[: len(good) // 2], b"not an image"):
        r = process_frame(Frame(0, "x.png", 0.0, data), **kw)
        assert not r.readable
    assert process_frame(Frame(0, "x.png", 0.0, good), **kw).readable
