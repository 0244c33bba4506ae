"""`camsmooth synth` and `camsmooth eval` end to end: files, COLMAP model (read back and
reprojected with pycolmap), JSON report, plots, and bad input as one line without output."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from camsmooth.geometry.rotations import xyzw_from_quat
from camsmooth.io import read_tum


def _main(argv: list[str]) -> int:
    from camsmooth.cli.main import main

    return main(argv)


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("synth") / "orbit"
    rc = _main(["synth", "orbit", "-o", str(out), "--fps", "10", "--duration", "6",
                "--seed", "5", "--points", "3000", "--rot-noise", "0.5", "--pos-noise", "0.02",
                "--drop", "0.1", "--sign-flips", "0.2", "--width", "640", "--height", "480"])
    assert rc == 0
    return out


def test_synth_writes_every_file(scene_dir: Path) -> None:
    for f in ("gt.tum", "noisy.tum", "points.ply", "scene.json", "sparse/0"):
        assert (scene_dir / f).exists(), f
    info = json.loads((scene_dir / "scene.json").read_text())
    assert info["scene"] == "orbit" and info["fps"] == 10 and info["seed"] == 5
    assert info["frames"] == 61 and info["camera"]["width"] == 640
    assert info["noise"]["rotation_deg"] == 0.5 and info["noise"]["position_m"] == 0.02
    assert info["noise"]["drop_fraction"] == 0.1
    gt, noisy = read_tum(scene_dir / "gt.tum"), read_tum(scene_dir / "noisy.tum")
    assert len(gt) == 61 and len(noisy) == 61 - info["counts"]["dropped"]
    assert len(info["labels"]["dropped_frames"]) == info["counts"]["dropped"]
    # the same seed gives the same files
    again = scene_dir.parent / "again"
    _main(["synth", "orbit", "-o", str(again), "--fps", "10", "--duration", "6", "--seed", "5",
           "--points", "3000", "--rot-noise", "0.5", "--pos-noise", "0.02", "--drop", "0.1",
           "--sign-flips", "0.2", "--width", "640", "--height", "480", "--no-colmap"])
    assert (again / "noisy.tum").read_text() == (scene_dir / "noisy.tum").read_text()
    assert not (again / "sparse").exists()


def test_points_ply_reads_back_with_open3d(scene_dir: Path) -> None:
    o3d = pytest.importorskip("open3d")
    pcd = o3d.io.read_point_cloud(str(scene_dir / "points.ply"))
    assert len(pcd.points) == 3000 and pcd.has_colors()


def test_colmap_model_reprojects(scene_dir: Path) -> None:
    """pycolmap reads the model; its images hold the noisy poses; the observations are where
    the *true* cameras see the points, so with the true poses they reproject exactly and with
    the noisy ones they do not."""
    pycolmap = pytest.importorskip("pycolmap")
    rec = pycolmap.Reconstruction(str(scene_dir / "sparse" / "0"))
    gt, noisy = read_tum(scene_dir / "gt.tum"), read_tum(scene_dir / "noisy.tum")
    info = json.loads((scene_dir / "scene.json").read_text())
    kept = np.setdiff1d(np.arange(len(gt)), info["labels"]["dropped_frames"])
    assert rec.num_reg_images() == len(noisy) and rec.num_points3D() == 3000
    images = sorted(rec.images.values(), key=lambda im: im.image_id)
    xyz = {pid: p.xyz for pid, p in rec.points3D.items()}
    q_cw_gt, t_cw_gt = gt.cam_from_world()
    q_cw_n, t_cw_n = noisy.cam_from_world()
    errs_true, errs_noisy = [], []
    for k, im in enumerate(images):
        cam = rec.cameras[im.camera_id]
        pose = im.cam_from_world()
        np.testing.assert_allclose(np.asarray(pose.translation), t_cw_n[k], atol=1e-9)
        q = np.asarray(pose.rotation.quat)  # xyzw
        c = xyzw_from_quat(q_cw_n[k])
        assert min(np.abs(q - c).max(), np.abs(q + c).max()) < 1e-9
        pts = [(p.xy, xyz[p.point3D_id]) for p in im.points2D if p.has_point3D()]
        assert len(pts) > 20
        xy = np.array([a for a, _ in pts])
        X = np.array([b for _, b in pts])
        true = pycolmap.Rigid3d(pycolmap.Rotation3d(xyzw_from_quat(q_cw_gt[kept[k]])),
                                t_cw_gt[kept[k]])
        for pose_, errs in ((true, errs_true), (pose, errs_noisy)):
            Xc = np.array([pose_ * x for x in X])
            proj = np.array(cam.img_from_cam(Xc))[:, :2]
            errs.append(np.linalg.norm(proj - xy, axis=1).max())
    assert max(errs_true) < 1e-6
    assert np.median(errs_noisy) > 1.0


def test_eval_json_against_itself_and_noisy(scene_dir: Path, capsys: pytest.CaptureFixture
                                            ) -> None:
    gt = str(scene_dir / "gt.tum")
    assert _main(["eval", gt, "--reference", gt, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["matched"] == 61
    for block in ("ape", "rpe"):
        for part in ("translation", "rotation"):
            assert d[block][part]["rmse"] == pytest.approx(0, abs=1e-9)
            for k in ("mean", "median", "max"):
                assert k in d[block][part]
    noisy = str(scene_dir / "noisy.tum")
    report = scene_dir.parent / "report.json"
    assert _main(["eval", noisy, "-r", gt, "--json", "--align", "se3", "-o", str(report)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert json.loads(report.read_text())["ape"] == d["ape"]
    # 0.5 deg per axis: RMS angle sqrt(3) * 0.5; 2 cm per axis: RMS distance sqrt(3) * 2 cm
    assert d["ape"]["rotation"]["rmse"] == pytest.approx(np.sqrt(3) * 0.5, rel=0.35)
    assert d["ape"]["translation"]["rmse"] == pytest.approx(np.sqrt(3) * 0.02, rel=0.35)
    assert d["alignment"]["kind"] == "se3"
    assert d["association"]["unmatched_reference"] == 61 - d["matched"]


def test_eval_table_and_plot(scene_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture
                             ) -> None:
    png = tmp_path / "eval.png"
    gt, noisy = str(scene_dir / "gt.tum"), str(scene_dir / "noisy.tum")
    assert _main(["eval", noisy, "-r", gt, "--plot", str(png), "--associate", "interpolate",
                  "--delta", "0.5", "--delta-unit", "seconds"]) == 0
    out = capsys.readouterr().out
    assert "APE translation" in out and "RPE rotation" in out and "interpolate" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image

    img = matplotlib.image.imread(png)
    assert img.shape[0] > 300 and img.shape[1] > 600
    assert img[..., :3].std() > 0.05  # something was drawn


def test_plot_motion_with_trajectories_and_a_path(scene_dir: Path, tmp_path: Path) -> None:
    from camsmooth.evaluation import plots

    gt, noisy = read_tum(scene_dir / "gt.tum"), read_tum(scene_dir / "noisy.tum")
    motions: dict = {"raw": noisy, "reference": gt}
    try:
        from camsmooth import fit

        motions["estimate"] = fit(noisy)
    except ImportError:
        pass
    plots.plot_motion(motions, tmp_path / "m.png", title="motion")
    assert (tmp_path / "m.png").read_bytes()[:4] == b"\x89PNG"
    t, v = plots.motion_series(gt, "angular_speed")
    assert len(t) == len(gt) - 1 and np.all(v >= 0)


def _fails(argv: list[str], capsys: pytest.CaptureFixture, match: str) -> str:
    assert _main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1
    assert match in err, err
    return err


def test_eval_bad_input(scene_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    gt = scene_dir / "gt.tum"
    far = tmp_path / "far.tum"
    lines = [ln for ln in gt.read_text().splitlines() if not ln.startswith("#")]
    far.write_text("\n".join(f"{float(ln.split()[0]) + 1000} {' '.join(ln.split()[1:])}"
                             for ln in lines) + "\n")
    _fails(["eval", str(far), "-r", str(gt)], capsys, "no time overlap")
    two = tmp_path / "two.tum"
    two.write_text("\n".join(lines[:2]) + "\n")
    _fails(["eval", str(two), "-r", str(gt)], capsys, "only 2 poses associated")
    bad = tmp_path / "bad.tum"
    bad.write_text(lines[0] + "\n1 2 3\n")
    _fails(["eval", str(bad), "-r", str(gt)], capsys, "bad.tum:2:")
    png = tmp_path / "never.png"
    _fails(["eval", str(far), "-r", str(gt), "--plot", str(png)], capsys, "no time overlap")
    assert not png.exists()


def test_synth_bad_input_leaves_nothing(tmp_path: Path, capsys: pytest.CaptureFixture,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    _fails(["synth", "nope", "-o", str(tmp_path / "x")], capsys, "unknown scene")
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "keep.txt").write_text("mine")
    _fails(["synth", "orbit", "-o", str(busy)], capsys, "keep.txt, which camsmooth did not write")
    assert (busy / "keep.txt").read_text() == "mine"
    # a failure half way (here: the COLMAP writer) leaves no folder behind
    import camsmooth.io.colmap as colmap
    from camsmooth.errors import CamsmoothError

    def boom(*a, **k):  # noqa: ANN002, ANN003, ANN202
        raise CamsmoothError("disk full")

    monkeypatch.setattr(colmap, "write_colmap", boom)
    _fails(["synth", "orbit", "-o", str(tmp_path / "half"), "--frames", "5", "--points", "50"],
           capsys, "disk full")
    assert not (tmp_path / "half").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["busy"]


def test_eval_key_hits_and_path_association(scene_dir: Path, tmp_path: Path,
                                            capsys: pytest.CaptureFixture) -> None:
    camsmooth = pytest.importorskip("camsmooth")
    if not hasattr(camsmooth, "fit"):
        pytest.skip("camsmooth.fit not available yet")
    from camsmooth.io import write_tum

    gt = read_tum(scene_dir / "gt.tum")
    keys = gt.select(slice(0, None, 5))
    write_tum(keys, tmp_path / "keys.tum")
    path = camsmooth.fit(keys)
    write_tum(path.sample(times=gt.times[: 5 * (len(keys) - 1) + 1]), tmp_path / "est.tum")
    assert _main(["eval", str(tmp_path / "est.tum"), "-r", str(scene_dir / "gt.tum"),
                  "--keys", str(tmp_path / "keys.tum"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["key_hit"]["keys"] == len(keys)
    assert d["key_hit"]["rotation_max_deg"] < 1e-6 and d["key_hit"]["position_max_m"] < 1e-6
    assert d["ape"]["rotation"]["max"] > 1e-4  # between the keys it is not the truth
    noisy = str(scene_dir / "noisy.tum")
    assert _main(["eval", noisy, "-r", str(scene_dir / "gt.tum"), "--keys",
                  str(tmp_path / "keys.tum"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["key_hit"]["rotation_rms_deg"] > 0.2
    # the reference evaluated as a camsmooth path at the estimate's times
    assert _main(["eval", noisy, "-r", str(scene_dir / "gt.tum"), "--associate", "path",
                  "--json"]) == 0
    p = json.loads(capsys.readouterr().out)
    assert p["association"]["method"] == "path"
    assert p["ape"]["rotation"]["rmse"] == pytest.approx(np.sqrt(3) * 0.5, rel=0.35)


def test_synth_images(tmp_path: Path) -> None:
    pytest.importorskip("camsmooth.synth.tag_images")
    out = tmp_path / "tags"
    assert _main(["synth", "tags", "-o", str(out), "--frames", "3", "--images",
                  "--no-colmap", "--points", "100"]) == 0
    assert len(list((out / "images").glob("*.png"))) == 3
    info = json.loads((out / "scene.json").read_text())
    assert "images/" in info["files"] and info["images"]["frames"] == 3
