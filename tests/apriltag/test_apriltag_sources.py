"""Frame sources: ordering, times from names, globs, errors; the ordered parallel map."""

from __future__ import annotations

import numpy as np
import pytest

from camsmooth.apriltag.sources import ImageSource, open_source, time_from_name
from camsmooth.errors import CamsmoothError
from camsmooth.parallel import executor_from_spec, ordered_map


def _touch(folder, names):
    folder.mkdir(exist_ok=True)
    for n in names:
        (folder / n).write_bytes(b"x")


@pytest.mark.parametrize("name,t", [
    ("frame_12.5.png", 12.5),
    ("img_0003.jpg", 3.0),
    ("1403636579763555584.png", 1403636579.763555584),
    ("cam0_1.250000.png", 1.25),
    ("rotation_-10.png", -10.0),  # a sign after a separator
    ("sweep_-0.25.png", -0.25),
    ("t=-3.png", -3.0),
    ("-4.5.png", -4.5),
    ("img-3.png", 3.0),  # a dash after a letter separates: image 3
    ("run2-10.png", 10.0),
])
def test_time_from_name(name, t):
    assert time_from_name(name) == pytest.approx(t, rel=1e-15)


def test_signed_name_times_order_the_frames_by_time(tmp_path):
    folder = tmp_path / "sweep"
    _touch(folder, ["rotation_-10.png", "rotation_-5.png", "rotation_0.png", "rotation_5.png"])
    src = ImageSource(folder, use_name_times=True)
    assert list(src.times) == [-10.0, -5.0, 0.0, 5.0]
    assert src.names == ["rotation_-10.png", "rotation_-5.png", "rotation_0.png", "rotation_5.png"]


def test_time_from_name_needs_a_number():
    with pytest.raises(CamsmoothError, match="no number"):
        time_from_name("frame.png")


def test_natural_order_and_fps(tmp_path):
    _touch(tmp_path / "a", ["img10.png", "img2.png", "img1.png", "notes.txt"])
    src = ImageSource(tmp_path / "a", fps=10.0)
    assert src.names == ["img1.png", "img2.png", "img10.png"]
    np.testing.assert_allclose(src.times, [0.0, 0.1, 0.2])
    frames = list(src)
    assert [f.index for f in frames] == [0, 1, 2] and frames[0].data == b"x"


def test_name_times_sort_and_duplicates(tmp_path):
    _touch(tmp_path / "b", ["t_0.30.png", "t_0.10.png", "t_0.20.png"])
    src = ImageSource(tmp_path / "b", use_name_times=True)
    np.testing.assert_allclose(src.times, [0.1, 0.2, 0.3])
    _touch(tmp_path / "c", ["a_1.png", "b_1.png"])
    with pytest.raises(CamsmoothError, match="same time"):
        ImageSource(tmp_path / "c", use_name_times=True)


def test_glob_and_errors(tmp_path):
    _touch(tmp_path / "d", ["x1.png", "x2.png", "y1.png"])
    src = open_source(str(tmp_path / "d" / "x*.png"))
    assert src.names == ["x1.png", "x2.png"]
    with pytest.raises(CamsmoothError, match="no such file"):
        open_source(tmp_path / "missing")
    with pytest.raises(CamsmoothError, match="no images"):
        open_source(str(tmp_path / "d" / "z*.png"))
    (tmp_path / "e.txt").write_text("x")
    with pytest.raises(CamsmoothError, match="not an image or a video"):
        open_source(tmp_path / "e.txt")


def _square(x: int) -> int:
    return x * x


@pytest.mark.parametrize("workers,batch", [(1, 4), (2, 1), (2, 3)])
def test_ordered_map_keeps_order(workers, batch):
    got = list(ordered_map(_square, iter(range(37)), workers=workers, batch_size=batch,
                           progress=False))
    assert got == [i * i for i in range(37)]


def _pid(_: int) -> int:
    import os

    return os.getpid()


def test_ordered_map_caller_works_beside_the_pool():
    """workers=2 without an executor: one pool process and this one share the work."""
    import os

    pids = list(ordered_map(_pid, range(64), workers=2, batch_size=2, progress=False))
    assert len(pids) == 64
    assert os.getpid() in pids  # the caller took batches (the pool had enough queued)
    assert len(set(pids)) == 2  # and exactly one pool process did the rest


def test_executor_spec_errors():
    with pytest.raises(CamsmoothError, match="unknown executor"):
        with executor_from_spec("ray://x"):
            pass
    with executor_from_spec(None, workers=1) as ex:
        assert ex is None
