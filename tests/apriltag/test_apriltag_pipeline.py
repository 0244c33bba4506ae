"""End to end: rendered tag sequences -> detect -> poses against ground truth; the CLI;
workers and dask; bad input; real photos (dt-apriltags)."""

from __future__ import annotations

import argparse
import json
import warnings

import cv2
import numpy as np
import pytest

from camsmooth.apriltag.ambiguity import rotation_angle
from camsmooth.apriltag.detect import TagDetector
from camsmooth.apriltag.layouts import Layout, read_layout
from camsmooth.apriltag.pipeline import detect_trajectory
from camsmooth.apriltag.pose import tag_candidates
from camsmooth.apriltag.sources import ImageSource
from camsmooth.errors import CamsmoothError
from camsmooth.io import read_tum
from camsmooth.synth.tag_images import write_tag_sequence
from camsmooth.synth.tags import tag_trajectory
from camsmooth.trajectory import Camera

SMALL = Camera(1280, 720, 1000.0, 1000.0, 639.5, 359.5)  # the 720p (few frames)


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    """12 rendered 1280x720 frames of the `tags` motion (10 cm tag, 0.5-2 m)."""
    out = tmp_path_factory.mktemp("seq")
    gt = tag_trajectory(12, 4.0, seed=3, camera=SMALL)
    info = write_tag_sequence(gt, out, camera=SMALL, seed=1)
    return out, info


def _errors(est, gt):
    idx = [gt.names.index(n) for n in est.names]
    rot = np.degrees(rotation_angle(gt.rotation_matrices()[idx], est.rotation_matrices()))
    dist = np.linalg.norm(gt.positions[idx], axis=1)
    trans = np.linalg.norm(gt.positions[idx] - est.positions, axis=1) / dist
    return rot, trans


def test_write_tag_sequence_outputs(sequence):
    out, info = sequence
    assert info["frames"] == 12 and info["visible_frames"] == 12
    assert len(list((out / "images").glob("*.png"))) == 12
    gt = read_tum(out / "gt.tum")
    assert len(gt) == 12
    lay = read_layout(out / "layout.json")
    assert lay.ids.tolist() == [0] and lay.sizes[0] == pytest.approx(0.10)
    assert not any(p.name.startswith(".") for p in out.iterdir())  # no temporary leftovers


def test_detect_meets_accuracy_targets(sequence):
    """Issue target: median rotation error <= 0.3 deg, translation <= 1 % of distance."""
    out, _ = sequence
    from camsmooth.apriltag.intrinsics import read_intrinsics

    cam = read_intrinsics(out / "intrinsics.yaml")
    src = ImageSource(out / "images", fps=4.0)
    res = detect_trajectory(src, cam, read_layout(out / "layout.json"), workers=1,
                            progress=False)
    gt = read_tum(out / "gt.tum")
    gt = gt.replace(names=[f"frame_{i:06d}.png" for i in range(len(gt))])
    assert res.summary["posed"] == 12 and res.summary["gaps"] == 0
    rot, trans = _errors(res.trajectory, gt)
    assert np.median(rot) <= 0.3 and np.median(trans) <= 0.01, (rot, trans)
    np.testing.assert_allclose(res.trajectory.times, np.arange(12) / 4.0)


def _cli(argv):
    from camsmooth.cli import cmd_detect

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    cmd_detect.register(sub)
    args = parser.parse_args(["detect", *argv])
    return args.func(args)


def test_cli_single_tag_mode_and_diagnostics(sequence, tmp_path, capsys):
    out, _ = sequence
    dst = tmp_path / "poses.tum"
    rc = _cli([str(out / "images"), "-o", str(dst), "--intrinsics", str(out / "intrinsics.yaml"),
               "--tag-id", "0", "--tag-size", "0.1", "--fps", "4", "--workers", "1",
               "--no-progress"])
    assert rc == 0
    est = read_tum(dst)
    assert len(est) == 12
    diag = json.loads((tmp_path / "poses.diagnostics.json").read_text())
    assert diag["summary"]["frames"] == 12 and len(diag["frames"]) == 12
    f0 = diag["frames"][0]
    assert f0["status"] == "pose" and f0["tags_used"] == [0]
    assert {"reprojection_px", "chosen", "margin", "candidate_rms_px"} <= set(f0)
    # single-tag mode: the world is the tag's frame; the camera is in front (+z) of the tag
    assert (est.positions[:, 2] > 0.4).all()
    err = capsys.readouterr().err
    assert "12 of 12 frames posed" in err
    assert "--smooth-frame camera" in err  # the advice for single-tag poses
    # ... a command that runs as printed
    import shlex

    from camsmooth.cli.main import main

    advice = next(ln for ln in err.splitlines() if ln.startswith("to smooth: "))
    argv = shlex.split(advice.removeprefix("to smooth: "))
    assert argv[:2] == ["camsmooth", "fit"]
    assert main(argv[1:] + ["-q"]) == 0
    assert len(read_tum(tmp_path / "poses.smooth.tum")) == 12


def test_workers_give_the_same_result(sequence):
    out, _ = sequence
    lay = read_layout(out / "layout.json")
    one = detect_trajectory(ImageSource(out / "images"), SMALL, lay, workers=1, progress=False)
    two = detect_trajectory(ImageSource(out / "images"), SMALL, lay, workers=2, progress=False)
    np.testing.assert_array_equal(one.trajectory.quaternions, two.trajectory.quaternions)
    assert one.trajectory.names == two.trajectory.names


def test_dask_local_cluster(sequence):
    distributed = pytest.importorskip("distributed")
    out, _ = sequence
    lay = read_layout(out / "layout.json")
    ref = detect_trajectory(ImageSource(out / "images"), SMALL, lay, workers=1, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None, protocol="tcp") as cluster:
        with distributed.Client(cluster) as client:
            got = detect_trajectory(ImageSource(out / "images"), SMALL, lay,
                                    executor=client.get_executor(), progress=False)
        np.testing.assert_array_equal(got.trajectory.quaternions, ref.trajectory.quaternions)
        from camsmooth.parallel import executor_from_spec

        spec = "dask://" + cluster.scheduler_address.removeprefix("tcp://")
        with executor_from_spec(spec) as ex:
            got2 = detect_trajectory(ImageSource(out / "images"), SMALL, lay, executor=ex,
                                     progress=False)
        np.testing.assert_array_equal(got2.trajectory.positions, ref.trajectory.positions)


def test_unreadable_image_is_warned_counted_and_skipped(sequence, tmp_path):
    out, _ = sequence
    imgs = tmp_path / "imgs"
    imgs.mkdir()
    for p in sorted((out / "images").glob("*.png"))[:4]:
        (imgs / p.name).write_bytes(p.read_bytes())
    (imgs / "frame_000002.png").write_bytes(b"not a png")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        res = detect_trajectory(ImageSource(imgs), SMALL, read_layout(out / "layout.json"),
                                workers=1, progress=False)
    assert any("frame_000002.png" in str(x.message) for x in w)
    assert res.summary["unreadable"] == 1 and res.summary["posed"] == 3
    assert res.summary["gap_frames"] == [2]
    assert [f["status"] for f in res.frames] == ["pose", "pose", "unreadable", "pose"]


def test_video_input(sequence, tmp_path):
    imageio = pytest.importorskip("imageio.v2")
    out, _ = sequence
    video = tmp_path / "clip.mp4"
    frames = [cv2.imread(str(p)) for p in sorted((out / "images").glob("*.png"))[:6]]
    with imageio.get_writer(str(video), fps=5, codec="libx264", quality=9,
                            macro_block_size=8) as wr:
        for f in frames:
            wr.append_data(f[:, :, ::-1])
    dst = tmp_path / "v.tum"
    rc = _cli([str(video), "-o", str(dst), "--intrinsics", str(out / "intrinsics.yaml"),
               "--layout", str(out / "layout.json"), "--workers", "1", "--no-progress"])
    assert rc == 0
    est = read_tum(dst)
    assert len(est) == 6
    np.testing.assert_allclose(est.times, np.arange(6) / 5.0, atol=1e-3)


@pytest.mark.parametrize("extra,match", [
    (["--tag-size", "0", "--tag-id", "0"], "tag-size"),
    (["--tag-id", "0"], "needs --tag-size"),
])
def test_cli_bad_options(sequence, tmp_path, extra, match):
    out, _ = sequence
    dst = tmp_path / "p.tum"
    with pytest.raises(CamsmoothError, match=match):
        _cli([str(out / "images"), "-o", str(dst), "--intrinsics", str(out / "intrinsics.yaml"),
              "--workers", "1", "--no-progress", *extra])
    assert not dst.exists()


def test_cli_bad_files(sequence, tmp_path):
    out, _ = sequence
    base = ["-o", str(tmp_path / "p.tum"), "--tag-id", "0", "--tag-size", "0.1",
            "--workers", "1", "--no-progress"]
    bad_intr = tmp_path / "k.json"
    bad_intr.write_text("{oops")
    with pytest.raises(CamsmoothError, match="k.json:1: invalid JSON"):
        _cli([str(out / "images"), "--intrinsics", str(bad_intr), *base])
    bad_video = tmp_path / "broken.mp4"
    bad_video.write_bytes(b"\x00" * 100)
    with pytest.raises(CamsmoothError, match="cannot open the video"):
        _cli([str(bad_video), "--intrinsics", str(out / "intrinsics.yaml"), *base])
    blank = tmp_path / "blank"
    blank.mkdir()
    for i in range(2):
        cv2.imwrite(str(blank / f"b{i}.png"), np.full((720, 1280), 128, np.uint8))
    with pytest.raises(CamsmoothError, match="no known tags found in any of the 2 frames") as nothing:
        _cli([str(blank), "--intrinsics", str(out / "intrinsics.yaml"), *base])
    # which family was tried, and which others there are (FRC 2023 fields use 16h5)
    assert "tried family 36h11; the others are 16h5, 25h9, 36h10 (`family`)" in str(nothing.value)
    with pytest.raises(CamsmoothError, match="tags seen: 0"):
        _cli([str(out / "images"), "--intrinsics", str(out / "intrinsics.yaml"),
              "-o", str(tmp_path / "p.tum"), "--tag-id", "5", "--tag-size", "0.1",
              "--workers", "1", "--no-progress"])
    assert not (tmp_path / "p.tum").exists() and not (tmp_path / "p.diagnostics.json").exists()


def test_wrong_image_size_for_intrinsics(sequence):
    out, _ = sequence
    big = Camera(640, 360, 500.0, 500.0, 319.5, 179.5)
    with pytest.raises(CamsmoothError, match="1280x720 but the intrinsics are for 640x360"):
        detect_trajectory(ImageSource(out / "images"), big, Layout.single(0, 0.1), workers=1,
                          progress=False)


# -- real photos ------------------------------------------------------------------------


def _dt_info(shared_data):
    yaml = pytest.importorskip("yaml")
    folder = shared_data / "apriltag" / "dt-apriltags"
    return folder, yaml.safe_load((folder / "test_info.yaml").read_text())


def test_real_rotation_series(shared_data):
    """10 degree steps about one axis, with the K that comes with the photos: every detected
    consecutive pair within 2 degrees of 10, except the two steps next to the frontal view
    (7.7 and 6.4 degrees with every detector here: OpenCV edges/subpix/apriltag and pupil).
    That K is off (its principal point by ~25 px: the RMS error is 0.6 px where the corners
    fit to 0.15 px with the refined K); with --refine-intrinsics every step is within 2
    degrees (next test). Without it, those two must still be within 4 degrees."""
    folder, info = _dt_info(shared_data)
    test = info["rotation_test"]
    K = np.array(test["K"]).reshape(3, 3)
    det = TagDetector()
    angles = list(range(-70, 80, 10))
    R = {}
    for a in angles:
        ids, corners = det.detect(cv2.imread(str(folder / f"test_image_rotation_{a}.png")))
        if len(ids):
            Rct, _, _ = tag_candidates(corners[:1], np.array([test["tag_size"]]), K)
            R[a] = Rct[0, 0]
    assert len(R) >= 14  # all but +70 (README)
    steps = {a: np.degrees(rotation_angle(R[a], R[a + 10])) for a in angles if a in R
             and a + 10 in R}
    near_frontal = {-10, 0}
    for a, s in steps.items():
        tol = 4.0 if a in near_frontal else 2.0
        assert abs(s - 10.0) <= tol, (a, s)
    assert np.median(list(steps.values())) == pytest.approx(10.0, abs=0.5)


def test_real_multi_tag_photos_consistent(shared_data):
    """All tags in one photo stand upright on one table: with a layout built from the first
    photo's tags, every other photo of the same arrangement must give one camera pose that
    the tags agree with (no rejections, low error); and within a photo the tags' up axes
    agree where the views are not ambiguous."""
    folder, info = _dt_info(shared_data)
    test = info["multiple_tags_test"]
    K = np.array(test["K"]).reshape(3, 3)
    cam = Camera(test["width"], test["height"], K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    det = TagDetector()
    spreads = []
    for name in test["files"]:
        ids, corners = det.detect(cv2.imread(str(folder / name)))
        assert len(ids) >= 3, name
        Rct, tct, err = tag_candidates(corners, np.full(len(ids), test["tag_size"]), K)
        sure = err[:, 1] > 3 * err[:, 0]  # only clearly unambiguous tags
        if sure.sum() < 3:
            continue
        up = -Rct[sure, 0, :, 1]  # each tag's +y (up) axis in the camera
        mean = up.mean(axis=0) / np.linalg.norm(up.mean(axis=0))
        spreads.append(np.degrees(np.arccos(np.clip(up @ mean, -1, 1))).max())
        # one joint pose from all tags, with the layout taken from this photo's own poses
        # shifted by a known camera motion: all tags must agree with it
        T = np.tile(np.eye(4), (len(ids), 1, 1))
        T[:, :3, :3] = Rct[:, 0]
        T[:, :3, 3] = tct[:, 0]
        lay = Layout(ids, T, np.full(len(ids), test["tag_size"]))
        from camsmooth.apriltag.pose import layout_candidates

        cand = layout_candidates(ids, corners, lay, cam, reject_px=4.0)
        assert len(cand.rejected) <= 1, (name, cand.rejected)
        assert np.degrees(rotation_angle(cand.R_wc[0], np.eye(3))) < 3.0, name
        assert np.linalg.norm(cand.c[0]) < 0.05, name
    assert len(spreads) >= 4
    assert np.median(spreads) < 10.0, spreads


def test_refine_intrinsics_repairs_a_wrong_camera(sequence, tmp_path, capsys):
    """Intrinsics 4 % off in fx and 15 px off in cy bias every pose (degrees, percent); with
    --refine-intrinsics pinhole the sequence itself restores the accuracy targets, the
    refined camera is reported, written with --intrinsics-out and read back."""
    from dataclasses import replace

    from camsmooth.apriltag.intrinsics import read_intrinsics, write_intrinsics

    out, _ = sequence
    wrong = replace(SMALL, fx=SMALL.fx * 1.04, cy=SMALL.cy + 15.0)
    lay = read_layout(out / "layout.json")
    gt = read_tum(out / "gt.tum")
    gt = gt.replace(names=[f"frame_{i:06d}.png" for i in range(len(gt))])
    plain = detect_trajectory(ImageSource(out / "images"), wrong, lay, workers=1, progress=False)
    rot0, trans0 = _errors(plain.trajectory, gt)
    assert np.median(rot0) > 1.0 and np.median(trans0) > 0.02  # the wrong camera shows
    fixed = detect_trajectory(ImageSource(out / "images"), wrong, lay, workers=1, progress=False,
                              refine_intrinsics="pinhole")
    rec = fixed.summary["intrinsics"]
    assert rec["accepted"], rec["reason"]
    assert rec["rms_after_px"] < rec["rms_before_px"]
    rot, trans = _errors(fixed.trajectory, gt)
    assert np.median(rot) <= 0.3 and np.median(trans) <= 0.01, (rot, trans)
    cam = fixed.trajectory.cameras[0]
    assert cam.fx == pytest.approx(SMALL.fx, rel=0.01) and cam.cy == pytest.approx(SMALL.cy, abs=5)
    # the same through the CLI
    write_intrinsics(wrong, tmp_path / "wrong.yaml")
    rc = _cli([str(out / "images"), "-o", str(tmp_path / "p.tum"), "--intrinsics",
               str(tmp_path / "wrong.yaml"), "--layout", str(out / "layout.json"),
               "--refine-intrinsics", "pinhole", "--intrinsics-out", str(tmp_path / "k.yaml"),
               "--workers", "1", "--no-progress"])
    assert rc == 0
    assert "intrinsics refined from" in capsys.readouterr().err
    back = read_intrinsics(tmp_path / "k.yaml")
    assert back.fx == pytest.approx(cam.fx) and back.cy == pytest.approx(cam.cy)
    diag = json.loads((tmp_path / "p.diagnostics.json").read_text())
    assert diag["summary"]["intrinsics"]["accepted"]


def test_real_rotation_series_with_refined_intrinsics(shared_data):
    """The photos' own K compresses the two steps beside the frontal view (above); refining
    fx, fy, cx, cy from the 14 photos themselves brings every step within 2 degrees of 10
    (measured 8.2-11.4) and the median reprojection error from 0.6 px to 0.1 px."""
    from camsmooth.apriltag.sources import Frame

    folder, info = _dt_info(shared_data)
    test = info["rotation_test"]
    K = np.array(test["K"]).reshape(3, 3)
    cam = Camera(test["width"], test["height"], K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    angles = list(range(-70, 80, 10))
    frames = [Frame(i, str(a), float(i), (folder / f"test_image_rotation_{a}.png").read_bytes())
              for i, a in enumerate(angles)]
    lay = Layout.single(76, test["tag_size"])
    given = detect_trajectory(frames, cam, lay, workers=1, progress=False)
    res = detect_trajectory(frames, cam, lay, workers=1, progress=False,
                            refine_intrinsics="pinhole")
    assert res.summary["intrinsics"]["accepted"], res.summary["intrinsics"]["reason"]
    assert res.summary["median_reprojection_px"] < 0.5 * given.summary["median_reprojection_px"]
    R = dict(zip((int(n) for n in res.trajectory.names), res.trajectory.rotation_matrices(),
                 strict=True))
    assert len(R) >= 14
    steps = [np.degrees(rotation_angle(R[a], R[a + 10])) for a in angles if a in R and a + 10 in R]
    assert len(steps) >= 13
    assert np.all(np.abs(np.array(steps) - 10.0) <= 2.0), np.round(steps, 2)


def test_smoothing_halves_the_single_tag_errors():
    """Issue target, as benchmarks/bench_tag_accuracy.py measures it: 2 rendered 720p
    sequences x 150 frames (10 cm tag at 0.5-2 m), per-frame errors pooled; after
    fit(smooth='auto', position_frame='camera') -- what `detect` advises for single-tag
    poses -- the median rotation and translation errors are at most half (measured 0.41x
    and 0.47x). Shorter runs gain less (100-120 frames: 0.50-0.59x with the best fixed level
    too), so the target is stated for these lengths."""
    import camsmooth
    from camsmooth.apriltag.sources import Frame
    from camsmooth.synth.tag_images import render_sequence
    from camsmooth.synth.tags import TAG_CAMERA, wall_layout

    lay = wall_layout()
    before, after = [], []
    for seed in (0, 1):
        gt = tag_trajectory(150, 30.0, seed=seed)
        frames = [Frame(i, f"{i:03d}", float(t), img) for i, (t, (img, _)) in
                  enumerate(zip(gt.times, render_sequence(gt, TAG_CAMERA, lay, seed=seed),
                                strict=True))]
        est = detect_trajectory(frames, TAG_CAMERA, lay, workers=1, progress=False).trajectory
        gt = gt.replace(names=[f"{i:03d}" for i in range(len(gt))])
        smooth = camsmooth.fit(est, smooth="auto", position_frame="camera").sample(times=est.times)
        before.append(_errors(est, gt))
        after.append(_errors(smooth.replace(names=est.names), gt))
    for k, what in enumerate(("rotation", "translation")):
        b = np.median(np.concatenate([e[k] for e in before]))
        a = np.median(np.concatenate([e[k] for e in after]))
        assert a <= 0.5 * b, (what, a / b)


def test_cli_tag_id_auto_takes_the_tag_seen_most_and_a_missing_tag_lists_what_was_seen(
        sequence, tmp_path, capsys):
    out, _ = sequence
    common = ["--intrinsics", str(out / "intrinsics.yaml"), "--tag-size", "0.1", "--fps", "4",
              "--workers", "1", "--no-progress"]
    assert _cli([str(out / "images"), "-o", str(tmp_path / "auto.tum"), "--tag-id", "auto", *common]) == 0
    err = capsys.readouterr().err
    assert "--tag-id auto: tag 0, the one seen in the most frames" in err  # the scene's one tag
    assert _cli([str(out / "images"), "-o", str(tmp_path / "zero.tum"), "--tag-id", "0", *common]) == 0
    capsys.readouterr()
    auto, zero = read_tum(tmp_path / "auto.tum"), read_tum(tmp_path / "zero.tum")
    np.testing.assert_array_equal(auto.quaternions, zero.quaternions)
    np.testing.assert_array_equal(auto.positions, zero.positions)
    with pytest.raises(CamsmoothError) as e:
        _cli([str(out / "images"), "-o", str(tmp_path / "seven.tum"), "--tag-id", "7", *common])
    assert "the layout has tag 7; tags seen: 0 in 12 frames" in str(e.value)
    assert not (tmp_path / "seven.tum").exists()


def test_the_tag_seen_in_the_most_frames_wins_and_ties_take_the_lower_id():
    from types import SimpleNamespace

    from camsmooth.apriltag.layouts import Layout
    from camsmooth.apriltag.pipeline import _most_seen_tag, _seen_counts

    def frames(*ids_per_frame):
        return [SimpleNamespace(ids=np.array(ids, dtype=np.int64)) for ids in ids_per_frame]

    placeholder = Layout.single(0, 0.16, "36h11")
    # tag 5 is in three frames (twice in one: counted once), tag 2 in two, tag 9 in one
    got, best = _most_seen_tag(frames([5, 5, 2], [5], [2, 9], [5], []), placeholder, 5, "36h11")
    assert best == 5 and list(got.ids) == [5] and got.sizes[0] == 0.16
    _, tie = _most_seen_tag(frames([8], [3], [8, 3]), placeholder, 3, "36h11")
    assert tie == 3
    assert _seen_counts(frames([5, 2], [5]), "36h11") == "tags seen: 5 in 2 frames, 2 in 1 frame"
    with pytest.raises(CamsmoothError, match="no tag was detected in any of the 2 frames: tried family "
                       "16h5; the others are 25h9, 36h10, 36h11"):
        _most_seen_tag(frames([], []), placeholder, 2, "16h5")
    with pytest.raises(CamsmoothError, match="no tag was detected in the 1 frame"):
        _most_seen_tag(frames([]), placeholder, 1, "36h11")


def test_a_failed_write_is_the_only_line_detect_says(sequence, tmp_path, capsys, monkeypatch):
    """detect speaks after its outputs are written: when the last write fails (a full disk,
    simulated), its error is the one line on stderr, with no success line before it."""
    from camsmooth.cli.main import main
    from camsmooth.io import atomic

    out, _ = sequence

    def full_disk(path, text, *args, **kwargs):
        raise CamsmoothError(f"{path}: no space left on the device")

    monkeypatch.setattr(atomic, "write_text", full_disk)
    rc = main(["detect", str(out / "images"), "-o", str(tmp_path / "auto.tum"), "--intrinsics",
               str(out / "intrinsics.yaml"), "--tag-id", "auto", "--tag-size", "0.1", "--input-fps", "4",
               "--workers", "1", "--no-progress"])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert rc == 1 and len(lines) == 1 and "no space left" in lines[0], lines
