"""Robot logs in eval, preview and fit: evo's bag forms, --topic/--tf everywhere, tf ids.

Small real bags are written with rosbags' own writers (ROS 1 .bag, ROS 2 sqlite3 folder and
mcap) and the numbers are checked against evo's, which reads the same bags through rosbags.
evo reads tf trajectories only through ROS's tf2_py; where that is missing the tf cases are
checked against evo on TUM files of the poses the tf tree was built from.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip("rosbags", reason="the 'ros' extra (rosbags) is not installed")
pytest.importorskip("evo", reason="evo (the test extra) is not installed")

from test_rosbag import MS, T0, pose_msg, store, stores, tf_msg, write_bag  # noqa: E402, F401

from camsmooth.cli.main import main  # noqa: E402

N = 120


def _motion(seed: int):
    """A ground truth (smooth, Unix-nanosecond stamps) and a noisy estimate of it."""
    rng = np.random.default_rng(seed)
    ns = [T0 + k * 33 * MS + int(rng.integers(0, 1000)) for k in range(N)]
    t = np.arange(N) / 30.0
    p = np.c_[np.cos(t), np.sin(1.3 * t), 0.2 * t]
    r = Rotation.from_rotvec(np.c_[0.3 * np.sin(t), 0.2 * t, 0.1 * np.cos(2 * t)])
    pe = p + rng.normal(scale=0.02, size=p.shape)
    re = r * Rotation.from_rotvec(rng.normal(scale=0.01, size=(N, 3)))
    return ns, (p, r.as_quat()), (pe, re.as_quat())


def _pose_msgs(ts, ns, pq, msgtype="geometry_msgs/msg/PoseStamped"):
    p, q = pq
    return msgtype, [(s, pose_msg(ts, msgtype, s, p[i], q[i])) for i, s in enumerate(ns)]


@pytest.fixture(params=("bag", "db3", "mcap"))
def two_topic_bag(request, tmp_path, stores):  # noqa: F811
    """evo's example layout: a ground truth and an estimate topic in one bag (evo's
    ROS_example.bag names them groundtruth and S-PTAM); the estimate as Odometry."""
    storage = request.param
    ts = store(stores, storage)
    ns, gt, est = _motion(3)
    topics = {"groundtruth": _pose_msgs(ts, ns, gt),
              "S-PTAM": _pose_msgs(ts, ns, est, "nav_msgs/msg/Odometry")}
    return storage, write_bag(tmp_path, storage, stores, topics)


def _evo_open(path: Path, storage: str):
    if storage == "bag":
        from rosbags.rosbag1 import Reader
    else:
        from rosbags.rosbag2 import Reader
    return Reader(path)


def _evo_bag(path: Path, storage: str, ref_topic: str, est_topic: str):
    """evo_ape's reading of a bag (common_ape_rpe.load_trajectories) and its association."""
    from evo.core import sync
    from evo.tools import file_interface

    reader = _evo_open(path, storage)
    reader.open()
    try:
        ref = file_interface.read_bag_trajectory(reader, ref_topic)
        est = file_interface.read_bag_trajectory(reader, est_topic)
    finally:
        reader.close()
    return sync.associate_trajectories(ref, est, max_diff=0.01)


def _evo_ape_rpe(ref, est, *, align=True, scale=False, delta=1.0, unit="frames", all_pairs=False):
    from evo import main_ape, main_rpe
    from evo.core import metrics
    from evo.core.metrics import PoseRelation, Unit

    ape = main_ape.ape(copy.deepcopy(ref), copy.deepcopy(est), PoseRelation.translation_part,
                       align=align, correct_scale=scale)
    rpe = main_rpe.rpe(copy.deepcopy(ref), copy.deepcopy(est), PoseRelation.translation_part,
                       delta=delta, delta_unit=getattr(Unit, unit), all_pairs=all_pairs,
                       align=align, correct_scale=scale)
    assert metrics  # evo's module is what gives the names above
    return ape.stats, rpe.stats


def _ours(argv, capsys) -> dict:
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _close(ours: float, theirs: float) -> None:
    assert abs(ours - theirs) <= 1e-9 * max(1.0, abs(theirs)), (ours, theirs)


def test_evo_bag_form_gives_evo_ape_and_rpe(two_topic_bag, capsys):
    storage, bag = two_topic_bag
    word = "bag" if storage == "bag" else "bag2"
    d = _ours(["eval", word, str(bag), "groundtruth", "S-PTAM", "-a"], capsys)
    ref, est = _evo_bag(bag, storage, "groundtruth", "S-PTAM")
    ape, rpe = _evo_ape_rpe(ref, est)
    assert d["matched"] == ref.num_poses == N
    for k in ("rmse", "mean", "max"):
        _close(d["ape"]["translation"][k], ape[k])
        _close(d["rpe"]["translation"][k], rpe[k])


def test_topics_by_flag_and_the_slash_evo_leaves_out(tmp_path, stores, capsys):  # noqa: F811
    """ESTIMATE --reference GT with --topic/--ref-topic (the same bag twice), ROS 1 topics
    named with their slash and given without it, as evo's examples write them."""
    ts = store(stores, "bag")
    ns, gt, est = _motion(4)
    bag = write_bag(tmp_path, "bag", stores, {"/groundtruth": _pose_msgs(ts, ns, gt),
                                              "/orb/pose": _pose_msgs(ts, ns, est)})
    d = _ours(["eval", str(bag), "--topic", "orb/pose", "--reference", str(bag),
               "--ref-topic", "groundtruth", "-a"], capsys)
    ref, e = _evo_bag(bag, "bag", "/groundtruth", "/orb/pose")
    ape, _ = _evo_ape_rpe(ref, e)
    _close(d["ape"]["translation"]["rmse"], ape["rmse"])


def test_a_topic_that_is_not_there_is_one_line_listing_what_is(two_topic_bag, capsys):
    storage, bag = two_topic_bag
    assert main(["eval", "bag", str(bag), "groundtruth", "ORB-SLAM"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert ("no topic 'ORB-SLAM'; topics there: S-PTAM (Odometry, 120), groundtruth (PoseStamped, 120)"
            in err[0])


def test_the_reference_s_hints_name_its_own_flags(tmp_path, stores, capsys):  # noqa: F811
    ts = store(stores, "mcap")
    ns, gt, est = _motion(5)
    bag = write_bag(tmp_path, "mcap", stores, {"/a": _pose_msgs(ts, ns, gt), "/b": _pose_msgs(ts, ns, est)})
    assert main(["eval", str(bag), "--topic", "/a", "--reference", str(bag)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "2 pose topics; choose one with --ref-topic: /a (PoseStamped" in err[0], err


# -- tf trees ------------------------------------------------------------------------------------


@pytest.fixture(params=("bag", "mcap"))
def tf_and_pose_bag(request, tmp_path, stores):  # noqa: F811
    """/tf: map -> odom (static, on /tf_static) -> camera (moving, the ground truth's poses
    relative to odom); /orb/pose: the estimate. Also the ground truth in map and the estimate
    as TUM files, for evo."""
    storage = request.param
    ts = store(stores, storage)
    ns, (p, q), est = _motion(6)
    off_r = Rotation.from_euler("z", 30, degrees=True)
    off_t = np.array([0.5, -1.0, 0.2])
    odom_r = off_r.inv() * Rotation.from_quat(q)  # camera in odom, so that map -> camera is (p, q)
    odom_t = off_r.inv().apply(p - off_t)
    dyn = [(s, tf_msg(ts, [(s, "odom", "camera", odom_t[i], odom_r[i].as_quat())])) for i, s in enumerate(ns)]
    static = [(ns[0], tf_msg(ts, [(0, "map", "odom", off_t, off_r.as_quat())]))]
    topics = {"/tf": ("tf2_msgs/msg/TFMessage", dyn), "/tf_static": ("tf2_msgs/msg/TFMessage", static),
              "/orb/pose": _pose_msgs(ts, ns, est)}
    bag = write_bag(tmp_path, storage, stores, topics)
    tums = []
    for name, (pp, qq) in (("gt.tum", (p, q)), ("est.tum", est)):
        lines = [f"{s // 1_000_000_000}.{s % 1_000_000_000:09d} "
                 + " ".join(f"{v:.17g}" for v in (*pp[i], *qq[i])) for i, s in enumerate(ns)]
        (tmp_path / name).write_text("\n".join(lines) + "\n")
        tums.append(tmp_path / name)
    return storage, bag, tums


def test_evo_tf_ids_in_the_bag_form(tf_and_pose_bag, capsys):
    storage, bag, (gt_tum, est_tum) = tf_and_pose_bag
    word = "bag" if storage == "bag" else "bag2"
    d = _ours(["eval", word, str(bag), "/tf:map.camera", "/orb/pose", "-a"], capsys)
    d_static = _ours(["eval", word, str(bag), "/tf:map.camera:/tf_static", "/orb/pose", "-a"], capsys)
    try:  # evo itself, where ROS's tf2_py is there
        import tf2_py  # noqa: F401

        ref, est = _evo_bag(bag, storage, "/tf:map.camera", "/orb/pose")
    except ImportError:  # evo's tf needs ROS; the tree's poses as TUM files instead
        from evo.core import sync
        from evo.tools import file_interface

        ref, est = sync.associate_trajectories(file_interface.read_tum_trajectory_file(str(gt_tum)),
                                               file_interface.read_tum_trajectory_file(str(est_tum)),
                                               max_diff=0.01)
    ape, rpe = _evo_ape_rpe(ref, est)
    for got in (d, d_static):
        assert got["matched"] == N
        _close(got["ape"]["translation"]["rmse"], ape["rmse"])
        _close(got["rpe"]["translation"]["rmse"], rpe["rmse"])


def test_tf_errors_are_one_line_listing_what_is_there(tf_and_pose_bag, capsys):
    _, bag, _ = tf_and_pose_bag
    cases = [
        (["/tf:map.base_link", "/orb/pose"],
         "no frame 'base_link' in /tf or /tf_static; frames there: camera, map, odom"),
        (["/tf:map.camera:/tf_latched", "/orb/pose"], "no tf topic '/tf_latched' for the static links; "
         "tf topics there: /tf (TFMessage, 120), /tf_static (TFMessage, 1)"),
        (["/tf:map", "/orb/pose"],
         "'/tf:map': the child frame is missing; expected a tf id as evo writes them"),
    ]
    for ids, expected in cases:
        assert main(["eval", "bag", str(bag), *ids]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and expected in err[0], (ids, err)


def test_fit_and_preview_take_the_tf_id_and_the_topic(tf_and_pose_bag, tmp_path, capsys):
    _, bag, (gt_tum, _) = tf_and_pose_bag
    out = tmp_path / "camera.tum"
    assert main(["fit", str(bag), "--topic", "/tf:map.camera", "-o", str(out)]) == 0
    got = np.loadtxt(out)
    want = np.loadtxt(gt_tum)
    np.testing.assert_allclose(got[:, 1:4], want[:, 1:4], atol=1e-9)  # through the static link
    capsys.readouterr()
    # preview reads PATH and --reference with their own flags before any rendering
    assert main(["preview", str(bag), "-o", str(tmp_path / "p.png"), "--topic", "/nope"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "no topic '/nope'; topics there: /orb/pose (PoseStamped, 120), /tf (TFMessage" in err[0]
    assert main(["preview", str(gt_tum), "-o", str(tmp_path / "p.png"), "--reference", str(bag),
                 "--ref-tf", "map:nowhere"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "no frame 'nowhere' in /tf or /tf_static; frames there: camera, map, odom" in err[0]
    assert main(["preview", str(gt_tum), "-o", str(tmp_path / "p.png"), "--topic", "/orb/pose"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith(f"--topic/--tf: only for ROS bags; {gt_tum} is tum"), err


def test_report_takes_the_topics_of_its_input_and_reference(two_topic_bag, tmp_path, capsys):
    """camsmooth report reads a trajectory, so it takes --topic/--tf (and --ref-topic/--ref-tf
    for its reference) as fit, eval and preview do; the page then scores the estimate topic
    against the ground-truth topic of the same bag."""
    pytest.importorskip("open3d")
    storage, bag = two_topic_bag
    if storage != "bag":
        pytest.skip("one storage is enough for the report")
    out = tmp_path / "page"
    assert main(["report", str(bag), "--topic", "S-PTAM", "--reference", str(bag), "--ref-topic",
                 "groundtruth", "-o", str(out), "--no-video", "--size", "160x90", "-q"]) == 0
    page = json.loads((out / "report.json").read_text())
    assert page["poses"] == N and "camsmooth" in page["reports"]
    assert main(["report", str(bag), "-o", str(tmp_path / "none"), "-q"]) == 1  # two pose topics
    assert "S-PTAM" in capsys.readouterr().err
    assert main(["report", str(bag), "--topic", "S-PTAM", "--ref-topic", "groundtruth",
                 "-o", str(tmp_path / "x"), "-q"]) == 1
    assert "give --reference" in capsys.readouterr().err
