"""`camsmooth demo`: one small run through the real command line, then its outputs checked."""

from __future__ import annotations

import json
import re
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from camsmooth.demo import MARKER_FILE
from camsmooth.errors import CamsmoothError

ARGS = ["--duration", "2", "--size", "320x180", "--orbit-frames", "12", "--scene-points",
        "4000", "--no-progress"]


def _cli(argv, capfd):
    from camsmooth.cli.main import main

    rc = main(argv)
    cap = capfd.readouterr()
    return rc, cap.out, cap.err


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    from camsmooth.cli.main import main

    out = tmp_path_factory.mktemp("demo") / "demo-out"
    assert main(["demo", "-o", str(out), *ARGS]) == 0
    return out


def test_index_links_only_files_that_exist(demo_dir):
    page = (demo_dir / "index.html").read_text()
    refs = set(re.findall(r'(?:src|href)="([^"#:]+)"', page))
    assert {"orbit.mp4", "follow.mp4", "motion.png", "errors.png", "sheet.png"} <= refs
    for ref in refs:
        assert (demo_dir / ref).exists(), ref


def test_videos_are_h264_with_the_asked_size_and_length(demo_dir):
    orbit = np.stack(list(iio.imiter(demo_dir / "orbit.mp4")))
    assert orbit.shape == (12, 180, 320, 3)
    assert iio.immeta(demo_dir / "orbit.mp4")["codec"] == "h264"
    follow = np.stack(list(iio.imiter(demo_dir / "follow.mp4")))
    report = json.loads((demo_dir / "report.json").read_text())
    fly = json.loads((demo_dir / "flythrough.json").read_text())
    assert follow.shape == (len(fly["poses"]), 180, 320, 3)  # one frame per fly-through pose
    assert report["metrics"]["fps"] == 30.0
    for f in ("orbit.png", "follow.png", "motion.png", "errors.png"):
        img = iio.imread(demo_dir / f)
        assert img.std() > 5.0, f  # not blank


def test_smoothed_path_beats_the_raw_input_and_the_page_shows_the_numbers(demo_dir):
    report = json.loads((demo_dir / "report.json").read_text())
    raw, ours, truth = report["metrics"]["rows"]
    assert truth["trajectory"] == "ground truth"
    assert raw["trajectory"].startswith("raw") and ours["trajectory"] == "camsmooth"
    # errors recomputed here from the files the demo wrote, not taken from its report
    from camsmooth.evaluation import evaluate
    from camsmooth.io import read

    gt = read(demo_dir / "scene" / "gt.tum")
    rep = evaluate(read(demo_dir / "smoothed.tum"), gt, max_diff=1e-6).to_dict()
    assert rep["ape"]["rotation"]["rmse"] == pytest.approx(ours["ape_rotation_rmse_deg"],
                                                           rel=1e-6)
    assert ours["ape_rotation_rmse_deg"] < raw["ape_rotation_rmse_deg"]
    assert ours["angular_jerk_rms_deg_s3"] < 0.1 * raw["angular_jerk_rms_deg_s3"]
    page = (demo_dir / "index.html").read_text()
    assert f"{ours['ape_rotation_rmse_deg']:.4g}" in page


def test_rerun_replaces_a_demo_folder_but_not_a_foreign_one(tmp_path, capfd):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("precious\n")
    rc, so, se = _cli(["demo", "-o", str(foreign), *ARGS], capfd)
    lines = [ln for ln in se.splitlines() if ln.strip()]
    assert rc == 1 and len(lines) == 1 and "not written by 'camsmooth demo'" in lines[0]
    assert (foreign / "thesis.tex").read_text() == "precious\n"
    assert not (foreign / MARKER_FILE).exists()


def test_missing_parent_folder_is_one_line(tmp_path, capfd):
    rc, so, se = _cli(["demo", "-o", str(tmp_path / "no" / "such"), *ARGS], capfd)
    lines = [ln for ln in se.splitlines() if ln.strip()]
    assert rc == 1 and len(lines) == 1 and "does not exist" in lines[0]
    assert not (tmp_path / "no").exists()


def test_demo_folder_can_be_written_again(tmp_path):
    from camsmooth.demo import run_demo

    out = tmp_path / "again"
    kw = dict(duration_s=1.0, size=(160, 90), orbit_frames=4, n_points=1000, progress=False,
              say=lambda s: None)
    run_demo(out, **kw)
    res = run_demo(out, **kw)  # every file its own and unchanged: replaced
    assert res.index_html.exists() and Path(res.out_dir) == out
    (out / "notes.txt").write_text("mine")  # a file of the user's in it: the folder is kept
    with pytest.raises(CamsmoothError, match="not written by 'camsmooth demo'"):
        run_demo(out, **kw)
    assert (out / "notes.txt").read_text() == "mine" and res.index_html.exists()


def test_page_opens_with_the_close_up_and_explains_the_acceleration_plot(demo_dir):
    """The first picture is the close-up of raw against smoothed, and it shows both: the raw
    input's blue and the path's orange (hues measured in the image, legend blanked)."""
    import cv2

    from camsmooth.preview.overlay import LegendEntry, Overlay, legend_box
    from camsmooth.preview.scene import COLORS

    page = (demo_dir / "index.html").read_text()
    assert re.findall(r'<img src="([^"]+)"', page)[0] == "closeup.png"
    caption = page[page.index('src="motion.png"'):].split("</p>", 2)[1]
    assert "C1" in caption and "jumps" in caption and "natural" in caption
    img = iio.imread(demo_dir / "closeup.png")
    h = img.shape[0]
    entries = tuple(LegendEntry(k, COLORS[k]) for k in ("estimate", "reference", "raw"))
    x0, y0, x1, y1 = legend_box(h, Overlay(entries))
    img[y0:y1 + 1, :x1 + 1] = 255
    hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV_FULL).astype(float)
    for name in ("estimate", "raw"):
        want = cv2.cvtColor((np.array(COLORS[name]).reshape(1, 1, 3) * 255).astype(np.uint8),
                            cv2.COLOR_RGB2HSV_FULL).astype(float)[0, 0]
        dh = np.abs(hsv[..., 0] - want[0])
        dh = np.minimum(dh, 256 - dh)
        assert ((dh < 8) & (hsv[..., 1] > 100)).sum() > 50, name
