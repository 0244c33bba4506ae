"""ROS bags (camsmooth.io.rosbag): small bags written with rosbags itself, read back.

Covers the three storages (ROS 1 .bag, ROS 2 sqlite3 .db3 and .mcap), the pose message types,
a tf tree composed through a static link, exact nanosecond stamps near 1.7e18, duplicate and
unordered stamps, topic selection errors and damaged files.
"""

from __future__ import annotations

import shutil
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

pytest.importorskip("rosbags", reason="the 'ros' extra (rosbags) is not installed")

from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

from camsmooth.errors import CamsmoothError, InputError  # noqa: E402
from camsmooth.io.rosbag import list_pose_topics, read_bag  # noqa: E402
from camsmooth.io.tum import read_tum  # noqa: E402

T0 = 1_700_000_000_123_456_789  # ns: beyond float64's exact integers (2**53 ~ 9e15)
MS = 1_000_000

STORAGES = ("bag", "db3", "mcap")


@pytest.fixture(scope="module")
def stores():
    ros1 = get_typestore(Stores.ROS1_NOETIC)
    # Noetic's store in rosbags has no tf2_msgs; its definition is one line.
    ros1.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    return {"bag": ros1, "ros2": get_typestore(Stores.ROS2_HUMBLE)}


# -- building messages and bags ------------------------------------------------------------------


def _header(ts, ns: int, frame: str):
    T = ts.types
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
    Header = T["std_msgs/msg/Header"]
    if "seq" in Header.__dataclass_fields__:  # ROS 1
        return Header(seq=0, stamp=stamp, frame_id=frame)
    return Header(stamp=stamp, frame_id=frame)


def _pose(ts, p, q_xyzw):
    T = ts.types
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2])),
        orientation=T["geometry_msgs/msg/Quaternion"](*map(float, q_xyzw)),
    )


def pose_msg(ts, msgtype: str, ns: int, p, q_xyzw, frame: str = "map"):
    T = ts.types
    hdr, pose = _header(ts, ns, frame), _pose(ts, p, q_xyzw)
    if msgtype == "geometry_msgs/msg/PoseStamped":
        return T[msgtype](header=hdr, pose=pose)
    cov = T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36))
    if msgtype == "geometry_msgs/msg/PoseWithCovarianceStamped":
        return T[msgtype](header=hdr, pose=cov)
    zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    twist = T["geometry_msgs/msg/TwistWithCovariance"](
        twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=np.zeros(36)
    )
    return T[msgtype](header=hdr, child_frame_id="base_link", pose=cov, twist=twist)


def tf_msg(ts, links):
    """``links``: ``(ns, parent, child, t, q_xyzw)`` per transform, in one TFMessage."""
    T = ts.types
    out = []
    for ns, parent, child, t, q in links:
        tr = T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=float(t[0]), y=float(t[1]), z=float(t[2])),
            rotation=T["geometry_msgs/msg/Quaternion"](*map(float, q)),
        )
        out.append(T["geometry_msgs/msg/TransformStamped"](
            header=_header(ts, ns, parent), child_frame_id=child, transform=tr))
    return T["tf2_msgs/msg/TFMessage"](transforms=out)


def write_bag(root: Path, storage: str, stores, topics) -> Path:
    """A bag of ``topics`` (``{topic: (msgtype, [(record_ns, message), ...])}``); returns what to
    read: the .bag file, or the ROS 2 folder."""
    if storage == "bag":
        path, ts = root / "run.bag", stores["bag"]
        with Writer1(path) as w:
            for topic, (msgtype, msgs) in topics.items():
                conn = w.add_connection(topic, msgtype, typestore=ts)
                for rec, msg in msgs:
                    w.write(conn, rec, ts.serialize_ros1(msg, msgtype))
        return path
    path, ts = root / "run", stores["ros2"]
    plugin = StoragePlugin.SQLITE3 if storage == "db3" else StoragePlugin.MCAP
    with Writer2(path, version=9, storage_plugin=plugin) as w:
        for topic, (msgtype, msgs) in topics.items():
            conn = w.add_connection(topic, msgtype, typestore=ts)
            for rec, msg in msgs:
                w.write(conn, rec, ts.serialize_cdr(msg, msgtype))
    return path


def store(stores, storage):
    return stores["bag" if storage == "bag" else "ros2"]


def random_poses(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    stamps = T0 + np.cumsum(rng.integers(30 * MS, 40 * MS, n)) + rng.integers(0, 1000, n)
    return [int(s) for s in stamps], rng.normal(size=(n, 3)), Rotation.random(n, random_state=seed).as_quat()


def pose_bag(root, storage, stores, msgtype="geometry_msgs/msg/PoseStamped", topic="/orb/pose", n=6):
    stamps, p, q = random_poses(n)
    ts = store(stores, storage)
    msgs = [(s, pose_msg(ts, msgtype, s, p[i], q[i])) for i, s in enumerate(stamps)]
    return write_bag(root, storage, stores, {topic: (msgtype, msgs)}), stamps, p, q


def assert_rotations(q_wxyz, expected: Rotation, tol=1e-12):
    got = Rotation.from_quat(np.asarray(q_wxyz)[:, [1, 2, 3, 0]])
    assert np.max((expected.inv() * got).magnitude()) < tol


# -- pose topics ---------------------------------------------------------------------------------


@pytest.mark.parametrize("storage", STORAGES)
def test_pose_stamped_exact_stamps_and_poses(tmp_path, stores, storage):
    path, stamps, p, q = pose_bag(tmp_path, storage, stores)
    traj = read_bag(path)
    assert traj.time_origin.nanoseconds == stamps[0] and traj.times[0] == 0.0
    assert traj.time_origin.absolute_nanoseconds(traj.times).tolist() == stamps
    np.testing.assert_array_equal(traj.positions, p)
    assert_rotations(traj.quaternions, Rotation.from_quat(q))
    # xyzw -> wxyz at the boundary: the scalar is first (compared with its sign).
    np.testing.assert_allclose(np.abs(traj.quaternions[:, 0]), np.abs(q[:, 3]), atol=1e-15)
    assert traj.metadata == {
        "source": str(path), "format": "bag", "topic": "/orb/pose", "parent_frame": "map",
    }


@pytest.mark.parametrize("storage", ("db3", "mcap"))
def test_ros2_storage_file_itself(tmp_path, stores, storage):
    path, stamps, _, _ = pose_bag(tmp_path, storage, stores)
    inside = next(path.glob(f"*.{storage}"))
    assert read_bag(inside).time_origin.absolute_nanoseconds(read_bag(inside).times).tolist() == stamps
    alone = tmp_path / f"alone.{storage}"  # no metadata.yaml beside it: rosbags reads the file
    shutil.copy(inside, alone)
    traj = read_bag(alone)
    assert traj.time_origin.absolute_nanoseconds(traj.times).tolist() == stamps


@pytest.mark.parametrize("storage", ("bag", "mcap"))
def test_odometry_and_pose_with_covariance(tmp_path, stores, storage):
    ts = store(stores, storage)
    stamps, p, q = random_poses(5, seed=3)
    odom = [(s, pose_msg(ts, "nav_msgs/msg/Odometry", s, p[i], q[i], "odom")) for i, s in enumerate(stamps)]
    amcl = [(s, pose_msg(ts, "geometry_msgs/msg/PoseWithCovarianceStamped", s, -p[i], q[i]))
            for i, s in enumerate(stamps[:3])]
    path = write_bag(tmp_path, storage, stores, {
        "/odom": ("nav_msgs/msg/Odometry", odom),
        "/amcl_pose": ("geometry_msgs/msg/PoseWithCovarianceStamped", amcl),
    })
    traj = read_bag(path, topic="/odom")
    np.testing.assert_array_equal(traj.positions, p)
    assert_rotations(traj.quaternions, Rotation.from_quat(q))
    assert traj.metadata["parent_frame"] == "odom" and traj.metadata["child_frame"] == "base_link"
    traj = read_bag(path, topic="/amcl_pose")
    np.testing.assert_array_equal(traj.positions, -p[:3])
    assert list_pose_topics(path) == [
        ("/amcl_pose", "geometry_msgs/msg/PoseWithCovarianceStamped", 3),
        ("/odom", "nav_msgs/msg/Odometry", 5),
    ]


def test_duplicate_and_unordered_stamps(tmp_path, stores):
    ts = stores["ros2"]
    offsets = [0, 10, 10, 30, 20]  # ms: message 3 repeats message 2, message 5 goes back
    msgs = [(T0 + i * MS, pose_msg(ts, "geometry_msgs/msg/PoseStamped", T0 + o * MS, (i, 0, 0), (0, 0, 0, 1)))
            for i, o in enumerate(offsets)]
    path = write_bag(tmp_path, "db3", stores, {"/pose": ("geometry_msgs/msg/PoseStamped", msgs)})
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        traj = read_bag(path)
    text = [str(x.message) for x in w]
    assert len(text) == 2
    assert text[0].startswith(f"{path}:3: duplicate timestamp {T0 + 10 * MS}") and "kept the first" in text[0]
    assert text[1].startswith(f"{path}:5: ") and "sorted" in text[1]
    np.testing.assert_array_equal(traj.positions[:, 0], [0, 1, 4, 3])  # message 2 kept, not 3
    ns = traj.time_origin.absolute_nanoseconds(traj.times).tolist()
    assert ns == [T0 + o * MS for o in (0, 10, 20, 30)]
    assert traj.metadata["dropped_duplicate_stamps"] == 1
    with pytest.raises(InputError, match=r":3: duplicate timestamp"):
        read_bag(path, strict=True)


def test_non_unit_quaternions_warn_once(tmp_path, stores):
    ts = stores["ros2"]
    msgtype = "geometry_msgs/msg/PoseStamped"
    msgs = [(T0 + i * MS, pose_msg(ts, msgtype, T0 + i * MS, (0, 0, 0), (0, 0, 0, 2.0))) for i in range(4)]
    path = write_bag(tmp_path, "mcap", stores, {"/pose": ("geometry_msgs/msg/PoseStamped", msgs)})
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        traj = read_bag(path)
    assert len(w) == 1 and "normalised (and 3 more" in str(w[0].message)
    np.testing.assert_array_equal(traj.quaternions, np.tile([1.0, 0, 0, 0], (4, 1)))


# -- tf trees ------------------------------------------------------------------------------------


def tf_bag(root, storage, stores):
    """map -> odom (slow, 10 Hz, 0.01 .. 0.91 s), odom -> base_link (50 Hz, 0 .. 1 s), a
    static base_link -> camera, and a distracting odom -> wheel link."""
    ts = store(stores, storage)
    rng = np.random.default_rng(7)
    mo_ns = [T0 + 10 * MS + j * 100 * MS for j in range(10)]
    mo_t = rng.normal(size=(10, 3))
    mo_r = Rotation.from_rotvec(0.2 * rng.normal(size=(10, 3))) * Rotation.from_rotvec([0.3, 0, 1.0])
    ob_ns = [T0 + k * 20 * MS + 7 for k in range(51)]
    ob_t = rng.normal(size=(51, 3))
    ob_r = Rotation.random(51, random_state=8)
    bc_t, bc_r = np.array([0.1, -0.02, 0.3]), Rotation.from_euler("xyz", [-90, 0, -90], degrees=True)
    tf = [(s, tf_msg(ts, [(s, "map", "odom", mo_t[j], mo_r[j].as_quat())])) for j, s in enumerate(mo_ns)]
    tf += [(s, tf_msg(ts, [(s, "odom", "base_link", ob_t[k], ob_r[k].as_quat()),
                           (s, "odom", "wheel", ob_t[k], (0, 0, 0, 1))])) for k, s in enumerate(ob_ns)]
    tf.sort(key=lambda m: m[0])
    static = [(T0, tf_msg(ts, [(0, "base_link", "camera", bc_t, bc_r.as_quat())]))]
    path = write_bag(root, storage, stores, {
        "/tf": ("tf2_msgs/msg/TFMessage", tf), "/tf_static": ("tf2_msgs/msg/TFMessage", static),
    })
    return path, (mo_ns, mo_t, mo_r), (ob_ns, ob_t, ob_r), (bc_t, bc_r)


@pytest.mark.parametrize("storage", ("bag", "db3"))
def test_tf_chain_composed_through_the_tree(tmp_path, stores, storage):
    path, (mo_ns, mo_t, mo_r), (ob_ns, ob_t, ob_r), (bc_t, bc_r) = tf_bag(tmp_path, storage, stores)
    with pytest.warns(UserWarning, match=r"6 of 51 poses of odom->base_link lie outside"):
        traj = read_bag(path, topic="/tf", parent_frame="/map", child_frame="camera")
    # One pose per odom->base_link stamp within map->odom's 0.01 .. 0.91 s (k = 1 .. 45).
    inside = [k for k, s in enumerate(ob_ns) if mo_ns[0] <= s <= mo_ns[-1]]
    assert inside == list(range(1, 46))
    ns = np.array([ob_ns[k] for k in inside])
    assert traj.time_origin.absolute_nanoseconds(traj.times).tolist() == ns.tolist()
    # By hand: map->odom interpolated (slerp, linear), then composed with the other two links.
    x = (ns - mo_ns[0]) / 1e9
    xs = (np.array(mo_ns) - mo_ns[0]) / 1e9
    r_mo = Slerp(xs, mo_r)(x)
    t_mo = np.column_stack([np.interp(x, xs, mo_t[:, a]) for a in range(3)])
    r_ob, t_ob = ob_r[inside], ob_t[inside]
    r = r_mo * r_ob * bc_r
    c = t_mo + r_mo.apply(t_ob + r_ob.apply(bc_t))
    assert_rotations(traj.quaternions, r, tol=1e-9)
    np.testing.assert_allclose(traj.positions, c, atol=1e-9)
    assert traj.metadata == {
        "source": str(path), "format": "bag", "topic": "/tf", "parent_frame": "map", "child_frame": "camera",
        "timing_link": "odom->base_link", "static_topic": "/tf_static",
    }
    # Against the tree: camera -> odom is the inverse of odom -> camera, at every base_link stamp
    # (the only moving link on that way); camera -> wheel goes up to odom and down to wheel.
    back = read_bag(path, parent_frame="camera", child_frame="odom")  # topic defaults to /tf
    assert back.time_origin.absolute_nanoseconds(back.times).tolist() == ob_ns
    r_oc = ob_r * bc_r
    assert_rotations(back.quaternions, r_oc.inv(), tol=1e-9)
    np.testing.assert_allclose(back.positions, -r_oc.inv().apply(ob_t + ob_r.apply(bc_t)), atol=1e-9)
    wheel = read_bag(path, parent_frame="camera", child_frame="wheel")
    assert wheel.metadata["timing_link"] == "odom->wheel" and len(wheel) == 51


def test_tf_frame_errors(tmp_path, stores):
    path = tf_bag(tmp_path, "mcap", stores)[0]
    with pytest.raises(InputError) as e:
        read_bag(path, topic="/tf", parent_frame="map", child_frame="cam")
    assert str(e.value) == (
        f"{path}: no frame 'cam' in /tf or /tf_static; frames there: base_link, camera, map, odom, wheel"
    )
    with pytest.raises(InputError, match="needs a parent and a child frame"):
        read_bag(path, topic="/tf")
    with pytest.raises(InputError, match="every link from base_link to camera is static"):
        read_bag(path, parent_frame="base_link", child_frame="camera")
    with pytest.raises(InputError, match="only static links"):
        read_bag(path, topic="/tf_static", parent_frame="base_link", child_frame="camera")
    with pytest.raises(InputError, match=r"no pose topics .* `topic` /tf and "
                                         r"`read_bag\(parent_frame, child_frame\)`"):
        read_bag(path)
    assert list_pose_topics(path) == [("/tf", "tf2_msgs/msg/TFMessage", 61)]


# -- topic selection and bad input ---------------------------------------------------------------


def test_topic_selection_errors(tmp_path, stores, capsys):
    ts = stores["bag"]
    stamps, p, q = random_poses(4)
    orb = [(s, pose_msg(ts, "geometry_msgs/msg/PoseStamped", s, p[i], q[i])) for i, s in enumerate(stamps)]
    odom = [(s, pose_msg(ts, "nav_msgs/msg/Odometry", s, p[i], q[i])) for i, s in enumerate(stamps[:3])]
    hdr = [(s, _header(ts, s, "x")) for s in stamps]
    path = write_bag(tmp_path, "bag", stores, {
        "/orb/pose": ("geometry_msgs/msg/PoseStamped", orb),
        "/odom": ("nav_msgs/msg/Odometry", odom),
        "/hdr": ("std_msgs/msg/Header", hdr),
    })
    with pytest.raises(InputError) as e:
        read_bag(path)
    assert str(e.value) == (
        f"{path}: 2 pose topics; choose one with `topic`: /odom (Odometry, 3), /orb/pose (PoseStamped, 4)"
    )
    from camsmooth.cli.main import main

    assert main(["fit", str(path), "-o", str(tmp_path / "o.tum")]) == 1  # the CLI names its flag
    assert capsys.readouterr().err.strip() == (
        f"camsmooth fit: error: {path}: 2 pose topics; choose one with --topic: /odom (Odometry, 3), "
        "/orb/pose (PoseStamped, 4)"
    )
    with pytest.raises(InputError) as e:
        read_bag(path, topic="/nope")
    assert str(e.value) == (
        f"{path}: no topic '/nope'; topics there: "
        "/hdr (Header, 4), /odom (Odometry, 3), /orb/pose (PoseStamped, 4)"
    )
    with pytest.raises(InputError, match=r"topic /hdr is std_msgs/msg/Header, not a pose"):
        read_bag(path, topic="/hdr")
    with pytest.raises(CamsmoothError, match="frames apply to a tf topic"):
        read_bag(path, topic="/odom", parent_frame="map", child_frame="base_link")
    with pytest.raises(InputError, match="no tf topic"):
        read_bag(path, parent_frame="map", child_frame="base_link")
    assert len(read_bag(path, topic="/orb/pose")) == 4


@pytest.mark.parametrize("storage", STORAGES)
@pytest.mark.parametrize("keep", [0.5, 0.9])
def test_truncated_bag_is_a_one_line_input_error(tmp_path, stores, storage, keep):
    path = pose_bag(tmp_path, storage, stores, n=40)[0]
    data = path if path.is_file() else next(path.glob(f"*.{storage}"))
    raw = data.read_bytes()
    data.write_bytes(raw[: int(len(raw) * keep)])
    with pytest.raises(InputError) as e:
        read_bag(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: cannot read the ROS bag (") and "\n" not in msg


def test_not_a_bag(tmp_path):
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(InputError, match="not a ROS bag"):
        read_bag(tmp_path / "notes.txt")
    with pytest.raises(InputError, match="no metadata.yaml"):
        read_bag(tmp_path)
    with pytest.raises(InputError, match="no such file"):
        list_pose_topics(tmp_path / "missing.bag")


def test_missing_rosbags_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)  # import now raises ImportError
    with pytest.raises(CamsmoothError) as e:
        read_bag(tmp_path / "run.bag")
    assert str(e.value) == ("reading ROS bags needs rosbags, which is not installed: "
                            "pip install 'camsmooth[ros]'")


def test_cli_fit_a_bag_by_topic_and_by_tf(tmp_path, stores, capsys):
    """``camsmooth fit run.bag --topic ...`` and ``--tf map:camera``, as a user runs them."""
    from camsmooth.cli.main import main

    path, stamps, p, _ = pose_bag(tmp_path, "bag", stores, n=8)
    out = tmp_path / "run.csv"  # EuRoC out: the bag's nanoseconds back exactly
    assert main(["fit", str(path), "--topic", "/orb/pose", "-o", str(out), "-q"]) == 0
    from camsmooth.io.euroc import read_euroc

    back = read_euroc(out)
    assert back.time_origin.absolute_nanoseconds(back.times).tolist() == stamps
    np.testing.assert_allclose(back.positions, p, atol=1e-12)
    assert main(["fit", str(path), "--topic", "/nope", "-o", str(tmp_path / "x.tum")]) != 0
    err = capsys.readouterr().err.strip()
    assert "no topic '/nope'" in err and "/orb/pose" in err and "\n" not in err
    (tmp_path / "tf").mkdir()
    tf = tf_bag(tmp_path / "tf", "db3", stores)[0]
    assert main(["fit", str(tf), "--tf", "map:camera", "-o", str(tmp_path / "cam.tum"), "-q"]) == 0
    assert len(read_tum(tmp_path / "cam.tum")) > 10
    assert main(["fit", str(tf), "--tf", "map", "-o", str(tmp_path / "y.tum")]) != 0
    assert "--tf: expected PARENT:CHILD" in capsys.readouterr().err
