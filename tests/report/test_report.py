"""`camsmooth report`: the page for the user's own file, through the real command line; the
framing of previews on the path's extent; the smoothing report in words."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
HANDHELD = REPO / "samples" / "handheld.tum"
EUROC = REPO.parent / "shared" / "data" / "trajectories" / "euroc-v1_02-vislam"
ARGS = ["--size", "320x180", "--no-progress"]


def _cli(argv, capfd):
    from camsmooth.cli.main import main

    rc = main(argv)
    cap = capfd.readouterr()
    return rc, cap.out, cap.err


def with_outlier(tmp_path: Path) -> Path:
    """The handheld sample with one frame moved 30 cm: the fit rejects it."""
    from camsmooth.io import read, write

    tr = read(HANDHELD)
    p = tr.positions.copy()
    p[60] += [0.0, 0.3, 0.0]
    out = tmp_path / "outlier.tum"
    write(tr.replace(positions=p), out)
    return out


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    from camsmooth.cli.main import main

    tmp = tmp_path_factory.mktemp("report")
    out = tmp / "report-out"
    assert main(["report", str(with_outlier(tmp)), "-o", str(out), *ARGS]) == 0
    return out


def test_page_links_only_files_that_exist_and_needs_no_network(report_dir):
    page = (report_dir / "index.html").read_text()
    refs = set(re.findall(r'(?:src|href)="([^"#:]+)"', page))
    assert {"poses.png", "motion.png", "orbit.png", "orbit.mp4", "smoothed.tum"} <= refs
    for ref in refs:
        assert (report_dir / ref).exists(), ref
    assert not re.search(r'<script[^>]+src=|<link', page)  # plotly.js is inline
    assert 'id="view3d"' in page and 'id="view3d-time"' in page


def test_the_smoothing_is_said_from_the_report_fields(report_dir):
    doc = json.loads((report_dir / "report.json").read_text())
    smoothing = doc["fit"]["smoothing"]
    assert 60 in smoothing["rejected_frames"]
    page = (report_dir / "index.html").read_text()
    words = page[page.index('<ul class="words">'):].split("</ul>")[0]
    assert "rejected as outliers (frames 60" in words
    assert f"{smoothing['rotation_level_s']:.3g} s" in words or "held back" in words


def test_poses_plot_marks_the_rejected_frames(tmp_path):
    """The red crosses of plot_poses sit at the rejected frame's own values."""
    from matplotlib.figure import Figure

    from camsmooth.evaluation import plots
    from camsmooth.io import read

    tr = read(HANDHELD)
    seen = {}
    orig = Figure.savefig

    def keep(fig, *a, **k):
        seen["fig"] = fig
        return orig(fig, *a, **k)

    Figure.savefig = keep
    try:
        plots.plot_poses({"raw": tr}, tmp_path / "p.png", rejected=tr.select([5, 40]))
    finally:
        Figure.savefig = orig
    ax = seen["fig"].axes[0]
    crosses = [ln for ln in ax.get_lines() if ln.get_marker() == "x"]
    assert len(crosses) == 1
    np.testing.assert_allclose(crosses[0].get_ydata(), tr.positions[[5, 40], 0])
    assert (tmp_path / "p.png").stat().st_size > 10_000


def test_user_mistakes_are_one_line_and_a_foreign_folder_is_kept(tmp_path, capfd):
    rc, _, err = _cli(["report", str(tmp_path / "missing.tum"), "-o", str(tmp_path / "o"), *ARGS], capfd)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 1 and len(lines) == 1 and "missing.tum" in lines[0]
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious\n")
    rc, _, err = _cli(["report", str(HANDHELD), "-o", str(mine), *ARGS], capfd)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 1 and len(lines) == 1 and "--force" in lines[0]
    assert (mine / "notes.txt").read_text() == "precious\n"


def test_a_report_folder_is_replaced_by_the_next_report(tmp_path, capfd):
    out = tmp_path / "again"
    for _ in range(2):
        rc, so, err = _cli(["report", str(HANDHELD), "-o", str(out), "--no-video", *ARGS], capfd)
        assert rc == 0, err
    assert (out / "index.html").exists() and not (out / "orbit.mp4").exists()
    assert "open" in so and "index.html" in so


@pytest.mark.skipif(not EUROC.is_dir(), reason=f"shared trajectories not here ({EUROC})")
def test_real_slam_keyframes_against_motion_capture(tmp_path, capfd):
    out = tmp_path / "euroc"
    rc, _, err = _cli(["report", str(EUROC / "stamped_ba_estimate0.txt"), "--reference",
                       str(EUROC / "stamped_groundtruth.txt"), "--align", "se3", "--no-video",
                       "-o", str(out), *ARGS], capfd)
    assert rc == 0, err
    doc = json.loads((out / "report.json").read_text())
    raw = doc["reports"]["raw input"]["ape"]["translation"]["rmse"]
    assert 0.005 < raw < 0.1  # aligned: centimetres, as evo finds on these runs
    page = (out / "index.html").read_text()
    assert "Errors against the reference" in page and f"{raw:.4g}" in page


@pytest.mark.parametrize("view", ["orbit", "top"])
def test_previews_fill_the_frame_with_the_path(view):
    """Projected through the view's cameras, the paths' extent spans at least 70 % of the
    picture's width or height in every frame (a bounding sphere left it 30-40 %)."""
    from camsmooth.io import read
    from camsmooth.preview.api import plan_view
    from camsmooth.preview.scene import build_scene

    tr = read(HANDHELD)
    layout = build_scene(tr, frame="paths")
    plan, _ = plan_view(layout, tr, view, 24, width=640, height=360)
    cam = plan.camera
    for pose in plan.poses:
        local = (tr.positions - pose[:3, 3]) @ pose[:3, :3]
        u = cam.fx * local[:, 0] / local[:, 2] + cam.cx
        v = cam.fy * local[:, 1] / local[:, 2] + cam.cy
        assert u.min() >= 0 and u.max() <= cam.width and v.min() >= 0 and v.max() <= cam.height
        fill = max(np.ptp(u) / cam.width, np.ptp(v) / cam.height)
        assert fill >= 0.7, fill


def test_quiet_says_nothing(tmp_path, capfd):
    """-q: nothing but errors, the steps' timings included."""
    rc, so, err = _cli(["report", str(HANDHELD), "-o", str(tmp_path / "q"), "--no-video", "-q", *ARGS],
                       capfd)
    assert rc == 0 and so == "" and err == "", (so, err)
    assert (tmp_path / "q" / "index.html").exists()
