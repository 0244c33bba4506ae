"""Previews: camera convention against OpenCV's projection, video and PNG read-back, bad input.

Renders are small (at most 320x240) so that the whole file runs in seconds on two cores.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import cv2
import imageio.v3 as iio
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from camsmooth import Camera, CamsmoothError, PointCloud, Trajectory
from camsmooth.geometry import rotations as rt
from camsmooth.io import write_tum
from camsmooth.preview import DEBIAN_PACKAGES, Points, Renderer, RenderError, Scene, preview
from camsmooth.preview import renderer as renderer_mod
from camsmooth.preview.frames import FramePlan, render_frames
from camsmooth.preview.geometry import dashed_tube, frustum_segments, polyline_tube, tube_segments
from camsmooth.preview.output import contact_sheet
from camsmooth.preview.overlay import LegendEntry, Overlay, draw_overlay, legend_box
from camsmooth.preview.scene import COLORS
from camsmooth.preview.views import fit_camera, interpolate_poses, orbit_poses, side_view, view_matrices

W, H = 320, 240


def circle_path(n: int = 60, radius: float = 2.0, z: float = 1.0, offset=(0.0, 0.0, 0.0)):
    """Cameras on a horizontal circle (world z up) looking at the origin."""
    a = np.linspace(0.0, 1.5 * np.pi, n)
    eye = np.stack([radius * np.cos(a), radius * np.sin(a), np.full(n, z)], axis=1) + offset
    m = view_matrices(eye, np.zeros(3), [0.0, 0.0, 1.0])
    return Trajectory(np.linspace(0.0, 3.0, n), rt.quat_from_matrix(m[:, :3, :3]), eye,
                      cameras=Camera.from_fov(640, 480, 50.0))


def _cv_project(X, world_from_cam, cam: Camera):
    """OpenCV's projection of world points, in pixel-index coordinates (centres at integers)."""
    R_wc, c = world_from_cam[:3, :3], world_from_cam[:3, 3]
    R_cw = R_wc.T
    rvec, _ = cv2.Rodrigues(R_cw)
    tvec = -R_cw @ c
    K = cam.K.copy()
    K[0, 2] -= 0.5  # Camera (COLMAP) puts pixel centres at +0.5, OpenCV at integers
    K[1, 2] -= 0.5
    uv, _ = cv2.projectPoints(np.asarray(X, float).reshape(-1, 1, 3), rvec, tvec, K, None)
    return uv.reshape(-1, 2)


def _bright_centroid(img):
    g = img.astype(float).sum(axis=2)
    ys, xs = np.nonzero(g > 1.5 * 255)
    assert len(xs), "the bright point is not in the image"
    return np.array([xs.mean(), ys.mean()])


def _one_point_scene(X):
    # a second, black point far behind gives open3d's view a non-degenerate bounding box
    far = np.asarray(X) * 50.0 + 10.0
    pts = Points(np.array([X, far], float), np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]))
    return Scene(points=(pts,), point_size=3.0, background=(0.0, 0.0, 0.0), lighting=False)


# -- camera convention ------------------------------------------------------------------


@settings(max_examples=6, deadline=None)
@given(
    rotvec=st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3),
    centre=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
    u=st.floats(0.1, 0.9),
    v=st.floats(0.1, 0.9),
    depth=st.floats(1.0, 8.0),
)
def test_bright_point_lands_on_its_projected_pixel(rotvec, centre, u, v, depth):
    cam = Camera.from_fov(W, H, 55.0)
    m = np.eye(4)
    m[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    m[:3, 3] = centre
    # the point that should appear at pixel (u W, v H): back-project, move to the world
    ray = np.linalg.solve(cam.K, [u * W, v * H, 1.0])
    X = m[:3, :3] @ (depth * ray) + m[:3, 3]
    with Renderer(_one_point_scene(X), cam.K, W, H, near=0.05, far=1e4) as r:
        img = r.render(m)
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    np.testing.assert_allclose(_bright_centroid(img), _cv_project(X, m, cam)[0], atol=1.0)


@pytest.mark.parametrize(
    "cam",
    [
        Camera(W, H, 260.0, 260.0, 141.3, 131.7),  # off-centre principal point
        Camera(W, H, 300.0, 240.0, 160.0, 120.0),  # non-square pixels
    ],
)
def test_convention_holds_for_general_intrinsics(cam):
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("xyz", [10, -20, 5], degrees=True).as_matrix()
    m[:3, 3] = [0.3, -0.2, 0.1]
    for uv in ([0.2, 0.25], [0.8, 0.7], [0.5, 0.5]):
        ray = np.linalg.solve(cam.K, [uv[0] * W, uv[1] * H, 1.0])
        X = m[:3, :3] @ (4.0 * ray) + m[:3, 3]
        with Renderer(_one_point_scene(X), cam.K, W, H) as r:
            img = r.render(m)
        assert img.shape == (H, W, 3)
        np.testing.assert_allclose(_bright_centroid(img), _cv_project(X, m, cam)[0], atol=1.0)


def test_too_wide_field_of_view_is_a_clear_error():
    with pytest.raises(CamsmoothError, match="field of view"):
        Renderer(_one_point_scene([0, 0, 2.0]), Camera.from_fov(W, H, 120.0).K, W, H)


# -- geometry -----------------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(
    a=st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    d=st.lists(st.floats(-5, 5), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 1e-2),
    r=st.floats(0.001, 1.0),
)
def test_tube_vertices_lie_on_the_cylinder(a, d, r):
    a = np.array(a)
    b = a + np.array(d)
    m = tube_segments(a[None], b[None], r, (1.0, 0.0, 0.0), sides=8)
    axis = (b - a) / np.linalg.norm(b - a)
    rel = m.vertices - a
    along = rel @ axis
    radial = rel - along[:, None] * axis
    np.testing.assert_allclose(np.linalg.norm(radial, axis=1), r, rtol=1e-9)
    np.testing.assert_allclose(np.sort(np.unique(np.round(along / np.linalg.norm(b - a), 9))),
                               [0.0, 1.0], atol=1e-9)
    # normals: unit, radial (perpendicular to the axis), pointing outwards
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(m.normals @ axis, 0.0, atol=1e-9)
    assert np.all(np.einsum("ij,ij->i", m.normals, radial) > 0)
    assert m.triangles.max() < len(m.vertices) and len(m.triangles) == 16


def test_polyline_tube_counts_and_per_point_colours():
    p = np.random.default_rng(1).normal(size=(10, 3))
    cols = np.linspace(0, 1, 30).reshape(10, 3)
    m = polyline_tube(p, 0.1, cols, sides=6)
    assert len(m.vertices) == 9 * 12 and len(m.triangles) == 9 * 12
    np.testing.assert_allclose(m.colors[:12], np.tile(0.5 * (cols[0] + cols[1]), (12, 1)))
    assert polyline_tube(p[:1], 0.1, (1, 0, 0)).empty


def test_frustum_corners_project_to_the_image_corners():
    cam = Camera.from_fov(640, 480, 50.0)
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("zyx", [30, 10, -5], degrees=True).as_matrix()
    m[:3, 3] = [1.0, 2.0, 3.0]
    s, e = frustum_segments(m[None], 0.7, aspect=640 / 480, vertical_fov_deg=cam.vertical_fov_deg)
    np.testing.assert_allclose(s[:4], np.repeat(m[None, :3, 3], 4, axis=0))  # apex = centre
    uv = _cv_project(e[:4], m, cam) + 0.5  # back to COLMAP corner coordinates
    np.testing.assert_allclose(uv, [[0, 0], [640, 0], [640, 480], [0, 480]], atol=1e-6)


# -- views ---------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    eye=st.lists(st.floats(-10, 10), min_size=3, max_size=3),
    target=st.lists(st.floats(-10, 10), min_size=3, max_size=3),
)
def test_view_matrices_point_the_camera_at_the_target(eye, target):
    eye, target = np.array(eye), np.array(target)
    d = target - eye
    up = np.array([0.0, 0.0, 1.0])
    if np.linalg.norm(d) < 1e-3 or np.linalg.norm(np.cross(d / np.linalg.norm(d), up)) < 1e-3:
        return
    m = view_matrices(eye, target, up)
    R = m[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 2], d / np.linalg.norm(d), atol=1e-12)
    assert R[:, 1] @ up < 0  # camera y (image down) points away from up
    assert abs(R[:, 0] @ up) < 1e-12  # no roll: the image x axis is horizontal


def test_orbit_keeps_distance_and_centres_the_target():
    cam = Camera.from_fov(W, H, 50.0)
    c = np.array([1.0, -2.0, 0.5])
    poses = orbit_poses(c, 3.0, [0, 0, 1], cam, 16, elevation_deg=25.0)
    d = np.linalg.norm(poses[:, :3, 3] - c, axis=1)
    np.testing.assert_allclose(d, d[0])
    for m in poses[::5]:
        np.testing.assert_allclose(_cv_project(c, m, cam)[0] + 0.5, [W / 2, H / 2], atol=1e-6)
    elev = np.degrees(np.arcsin((poses[:, 2, 3] - c[2]) / d))
    np.testing.assert_allclose(elev, 25.0)


def test_interpolated_poses_match_scipy_slerp():
    tr = circle_path(12)
    at = np.linspace(0.0, 3.0, 34)  # three samples per key interval
    m = interpolate_poses(tr.times, tr.quaternions, tr.positions, at)
    ref = Slerp(tr.times, Rotation.from_matrix(tr.rotation_matrices()))(at).as_matrix()
    np.testing.assert_allclose(m[:, :3, :3], ref, atol=1e-9)
    np.testing.assert_allclose(m[::3, :3, 3], tr.positions, atol=1e-12)


def test_fit_camera_keeps_the_vertical_field_of_view():
    cam = Camera(640, 480, 500.0, 500.0, 330.0, 236.0)
    out = fit_camera(cam, 320, 180)
    assert (out.width, out.height) == (320, 180)
    assert out.vertical_fov_deg == pytest.approx(cam.vertical_fov_deg)
    assert out.cy == pytest.approx(236.0 * 180 / 480)


# -- whole previews ------------------------------------------------------------------------


def _hue_mask(img, rgb, tol_deg=12.0):
    hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV_FULL).astype(float)
    target = cv2.cvtColor((np.array(rgb, float).reshape(1, 1, 3) * 255).astype(np.uint8),
                          cv2.COLOR_RGB2HSV_FULL).astype(float)[0, 0]
    dh = np.abs(hsv[..., 0] - target[0])
    dh = np.minimum(dh, 256 - dh) * 360.0 / 256.0
    return (dh < tol_deg) & (hsv[..., 1] > 100) & (hsv[..., 2] > 60)


def test_png_shows_estimate_and_reference_colours(tmp_path):
    est = circle_path(60)
    ref = circle_path(60, radius=2.6, offset=(0, 0, -0.3))
    out = tmp_path / "p.png"
    res = preview(est, out, reference=ref, width=W, height=H, progress=False)
    img = iio.imread(out)
    assert img.shape == (H, W, 3) and res.frames == 1
    assert img.std() > 5.0  # not blank
    # blank out the legend, which shows the colours itself
    entries = tuple(LegendEntry(k, COLORS[k]) for k in ("estimate", "reference"))
    x0, y0, x1, y1 = legend_box(H, Overlay(entries))
    body = img.copy()
    body[y0:y1 + 1, x0:x1 + 1] = 255
    assert _hue_mask(body, COLORS["estimate"]).sum() > 100
    assert _hue_mask(body, COLORS["reference"]).sum() > 30
    # without the reference, its colour is gone (so the count above is the reference's)
    preview(est, out, width=W, height=H, progress=False)
    alone = iio.imread(out)
    alone[y0:y1 + 1, x0:x1 + 1] = 255
    assert _hue_mask(alone, COLORS["reference"]).sum() < 5
    assert _hue_mask(alone, COLORS["estimate"]).sum() > 100


def test_video_reads_back_with_frame_count_and_size(tmp_path):
    est = circle_path(40)
    out = tmp_path / "v.mp4"
    res = preview(est, out, reference=circle_path(40, radius=2.4), frames=12, fps=24,
                  width=W, height=H, workers=1, progress=False)
    assert res.frames == 12
    frames = np.stack(list(iio.imiter(out)))
    assert frames.shape == (12, H, W, 3)
    meta = iio.immeta(out)
    assert meta["codec"] == "h264" and meta["fps"] == pytest.approx(24.0)
    assert frames.std(axis=(1, 2, 3)).min() > 5.0


def test_parallel_frames_equal_serial_frames():
    tr = circle_path(30)
    cam = Camera.from_fov(160, 120, 50.0)
    poses = orbit_poses(np.zeros(3), 3.0, [0, 0, 1], cam, 6)
    from camsmooth.preview.scene import build_scene

    layout = build_scene(tr, marker=True, up=np.array([0.0, 0.0, 1.0]))
    markers = interpolate_poses(tr.times, tr.quaternions, tr.positions, np.linspace(0, 3, 6))
    plan = FramePlan(poses, cam, markers, near=0.01, far=100.0)
    one = list(render_frames(layout.scene, plan, workers=1))
    two = list(render_frames(layout.scene, plan, workers=2))
    assert len(two) == 6
    for a, b in zip(one, two, strict=True):
        assert np.abs(a.astype(int) - b.astype(int)).max() <= 1
    assert np.abs(one[0].astype(int) - one[3].astype(int)).max() > 50  # the view moves


def test_follow_view_uses_the_path_intrinsics(tmp_path):
    tr = circle_path(20)
    rng = np.random.default_rng(0)
    pts = Points(rng.uniform(-1, 1, size=(2000, 3)) * [1, 1, 0.3], rng.uniform(0, 1, (2000, 3)))
    out = tmp_path / "f.png"
    preview(tr, out, points=pts, view="follow", progress=False)
    img = iio.imread(out)
    assert img.shape == (480, 640, 3)  # the path camera's own size
    assert img.std() > 5.0


def test_a_point_cloud_renders_as_its_points_in_their_colours(tmp_path):
    """A trajectory's ``PointCloud`` (uint8 colours) draws exactly like the same points given
    as :class:`Points` with the colours scaled to [0, 1] by hand; other objects are refused."""
    tr = circle_path(20)
    rng = np.random.default_rng(2)
    xyz = rng.uniform(-1, 1, size=(2000, 3)) * [1, 1, 0.3]
    rgb = rng.integers(0, 256, (2000, 3)).astype(np.uint8)
    a, b = tmp_path / "cloud.png", tmp_path / "points.png"
    preview(tr, a, points=PointCloud(xyz, rgb), view="follow", progress=False)
    preview(tr, b, points=Points(xyz, rgb / 255.0), view="follow", progress=False)
    np.testing.assert_array_equal(iio.imread(a), iio.imread(b))
    with pytest.raises(CamsmoothError, match="points must be Points, a PointCloud"):
        preview(tr, tmp_path / "x.png", points=xyz, view="follow", progress=False)


@pytest.mark.parametrize("size", [(160, 90), (320, 180), (480, 270), (960, 540), (1280, 720),
                                  (3840, 2160), (720, 1280)])
def test_caption_and_title_stay_inside_the_frame_with_a_margin(size):
    """The ink of the bottom-left caption (with "g"/"y" tails and the outline) and of the
    top-right title keeps a margin from every edge, at any resolution."""
    w, h = size
    margin = max(2, round(10 * h / 720))
    for text in ("t = 3.98 s", "jgpqy 0.00 s"):
        img = draw_overlay(np.zeros((h, w, 3), np.uint8), Overlay(captions=(text,)), 0)
        ys, xs = np.nonzero(img.max(axis=2))
        assert len(ys) and ys.max() <= h - 1 - margin and xs.min() >= margin, (size, text)
        img = draw_overlay(np.zeros((h, w, 3), np.uint8), Overlay(title=text))
        ys, xs = np.nonzero(img.max(axis=2))
        assert len(ys) and ys.min() >= margin and xs.max() <= w - 1 - margin, (size, text)


def test_dashed_tube_covers_half_the_line():
    line = np.stack([np.linspace(0, 10, 7), np.zeros(7), np.zeros(7)], axis=1)
    m = dashed_tube(line, 0.01, (1, 0, 0), dash=1.0, sides=4)
    # each kept piece is one segment of 2*sides vertices: its two rings at x_start, x_end
    x = m.vertices[:, 0].reshape(-1, 2, 4)[:, :, 0]
    assert np.isclose((x[:, 1] - x[:, 0]).sum(), 5.0)
    assert np.all(np.floor((x[:, 0] + 1e-9) / 1.0) % 2 == 0)  # only the even dashes


def test_side_view_sees_every_position_inside_the_margin():
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(200, 3)) * [5.0, 1.0, 0.3] + [10.0, -4.0, 2.0]
    cam = Camera.from_fov(960, 270, 50.0)
    up = np.array([0.0, 0.0, 1.0])
    eye, target = side_view(pos, [0.0, 1.0, 0.0], up, cam, elevation_deg=25.0, margin=1.15)
    m = view_matrices(eye, target, up)
    # projected with scipy's rotation, not the module's own helpers
    xc = Rotation.from_matrix(m[:3, :3]).inv().apply(pos - eye)
    uv = (xc @ cam.K.T)[:, :2] / xc[:, 2:3]
    assert np.all(xc[:, 2] > 0)
    half = np.array([cam.width, cam.height]) / 2.0
    assert np.all(np.abs(uv - half) <= half / 1.15 + 1e-6)
    assert (np.abs(uv - half) / (half / 1.15)).max() > 0.99  # as close as fits
    assert xc[:, 2].mean() > 0 and np.dot(eye - target, [0.0, 1.0, 0.0]) < 0  # behind the cameras


def test_scene_points_are_grey_where_paths_are_drawn(tmp_path):
    """Points of the reference's own colour: in a still with paths they are drawn grey, so
    the reference's hue shows only where the reference is; the follow view keeps colours."""
    est = circle_path(60)
    rng = np.random.default_rng(0)
    xyz = rng.uniform(-2, 2, size=(4000, 3)) * [1, 1, 0.1]
    pts = Points(xyz, np.tile(COLORS["reference"], (4000, 1)))
    out = tmp_path / "p.png"
    preview(est, out, points=pts, width=W, height=H, progress=False)
    img = iio.imread(out)
    x0, y0, x1, y1 = legend_box(H, Overlay((LegendEntry("estimate", COLORS["estimate"]),)))
    img[y0:y1 + 1, x0:x1 + 1] = 255
    assert _hue_mask(img, COLORS["reference"]).sum() < 5
    assert _hue_mask(img, COLORS["estimate"]).sum() > 50
    preview(est, out, points=pts, view="follow", progress=False)
    assert _hue_mask(iio.imread(out), COLORS["reference"]).sum() > 100


def test_contact_sheet_tiles():
    ims = [np.full((10, 20, 3), k, np.uint8) for k in range(5)]
    sheet = contact_sheet(ims, 3, gap=2)
    assert sheet.shape == (22, 64, 3)
    assert sheet[12, 0, 0] == 3 and sheet[0, 22, 0] == 1


# -- bad input -----------------------------------------------------------------------------


def test_no_egl_names_the_debian_packages(monkeypatch):
    o3d = renderer_mod.import_open3d()
    monkeypatch.setattr(o3d.visualization.Visualizer, "create_window",
                        lambda self, **kw: False)
    with pytest.raises(RenderError) as err:
        Renderer(_one_point_scene([0, 0, 2.0]), Camera.from_fov(W, H, 50).K, W, H)
    assert DEBIAN_PACKAGES in str(err.value) and "\n" not in str(err.value)


def test_open3d_import_failure_names_the_debian_packages(monkeypatch):
    class Broken:  # open3d installed, a system library missing: its import raises OSError
        def find_spec(self, name, path=None, target=None):
            if name == "open3d":
                raise OSError("libusb-1.0.so.0: cannot open shared object file")

    monkeypatch.delitem(sys.modules, "open3d", raising=False)
    monkeypatch.setattr(sys, "meta_path", [Broken(), *sys.meta_path])
    want = "libusb-1.0-0 libgl1 libegl1 libegl-mesa0 libgl1-mesa-dri"
    with pytest.raises(RenderError, match=want):
        renderer_mod.import_open3d()


def _cli(argv, capfd):
    from camsmooth.cli.main import main

    rc = main(argv)
    cap = capfd.readouterr()  # file-descriptor level: open3d's C++ output would show here
    return rc, cap.out, cap.err


@pytest.fixture()
def good_tum(tmp_path):
    p = tmp_path / "path.tum"
    write_tum(circle_path(20), p)
    return p


def test_cli_writes_a_png(tmp_path, good_tum, capfd):
    out = tmp_path / "cli.png"
    rc, so, se = _cli(["preview", str(good_tum), "-o", str(out), "--size", "160x120"], capfd)
    assert rc == 0, se
    assert out.exists() and iio.imread(out).shape == (120, 160, 3)
    assert str(out) in so


CASES = ["empty", "one_pose", "bad_ply", "truncated_ply", "unwritable", "odd_size"]


@pytest.mark.parametrize("case", CASES)
def test_cli_bad_input_is_one_line_and_nonzero(tmp_path, good_tum, capfd, case):
    out = tmp_path / "out.mp4"
    args = ["preview", str(good_tum), "-o", str(out), "--frames", "2", "--size", "64x48"]
    if case == "empty":
        p = tmp_path / "empty.tum"
        p.write_text("# nothing here\n")
        args[1] = str(p)
    elif case == "one_pose":
        p = tmp_path / "one.tum"
        p.write_text("0.0 1 2 3 0 0 0 1\n")
        args[1] = str(p)
    elif case == "bad_ply":
        p = tmp_path / "bad.ply"
        p.write_text("this is not a ply file\n")
        args += ["--points", str(p)]
    elif case == "truncated_ply":  # open3d itself returns garbage points for this one
        p = tmp_path / "bad.ply"
        p.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                     "property float y\nproperty float z\nend_header\n1 2 3\n4 5\n")
        args += ["--points", str(p)]
    elif case == "unwritable":
        if os.geteuid() == 0:  # root writes through file modes; /proc refuses new files
            out = Path("/proc/camsmooth-test-out.mp4")
        else:
            d = tmp_path / "ro"
            d.mkdir()
            d.chmod(0o500)
            out = d / "out.mp4"
        args[3] = str(out)
    elif case == "odd_size":
        args[-1] = "65x48"
    rc, so, se = _cli(args, capfd)
    assert so == ""
    lines = [ln for ln in se.splitlines() if ln.strip()]
    assert rc == 1
    assert len(lines) == 1 and lines[0].startswith("camsmooth preview: error:"), se
    assert "Traceback" not in se
    assert not out.exists()
    if case.endswith("_ply"):
        assert "bad.ply" in lines[0]
    if case == "unwritable":
        assert "not writable" in lines[0]


# -- real data -------------------------------------------------------------------------------


def test_colmap_points_render_where_pycolmap_projects_them(shared_data):
    """A real COLMAP model (splatam): its 3D points, rendered through one image's pose as
    camsmooth reads it, land where pycolmap projects them (distortion left out: previews
    render pinhole)."""
    import pycolmap

    from camsmooth.io import read

    model = shared_data / "colmap" / "splatam" / "sparse" / "0"
    rec = pycolmap.Reconstruction(str(model))
    traj = read(model)
    img = rec.images[sorted(rec.images)[10]]
    cam = rec.cameras[img.camera_id]
    pin = pycolmap.Camera(model="PINHOLE", width=cam.width, height=cam.height,
                          params=list(cam.params[:4]))
    i = traj.names.index(img.name)
    K = traj.cameras[i].K
    ids = [p.point3D_id for p in img.points2D if p.has_point3D()]
    checked = 0
    for pid in ids[:: max(1, len(ids) // 3)][:3]:
        X = rec.points3D[pid].xyz
        uv = pin.img_from_cam(np.array([img.cam_from_world() * X]))[0]  # COLMAP pixel coords
        if not (2 < uv[0] < cam.width - 2 and 2 < uv[1] < cam.height - 2):
            continue
        with Renderer(_one_point_scene(X), K, cam.width, cam.height) as r:
            rendered = r.render(traj.matrices()[i])
        np.testing.assert_allclose(_bright_centroid(rendered) + 0.5, uv, atol=1.0)
        checked += 1
    assert checked >= 2


def test_cli_previews_a_colmap_model_with_its_points(shared_data, tmp_path, capfd):
    model = shared_data / "colmap" / "splatam" / "sparse" / "0"
    out = tmp_path / "splatam.png"
    rc, so, se = _cli(["preview", str(model), "-o", str(out), "--size", "320x240",
                       "--sheet", "2x1"], capfd)
    assert rc == 0, se
    img = iio.imread(out)
    assert img.shape == (240, 2 * 320 + 4, 3) and img.std() > 5.0
    assert _hue_mask(img[60:], COLORS["estimate"]).sum() > 20  # the path, below the legend


def test_cli_top_view_video_with_keys_raw_and_speed_colours(tmp_path, good_tum, capfd):
    keys = tmp_path / "keys.tum"
    write_tum(circle_path(20).select(slice(None, None, 5)), keys)
    out = tmp_path / "top.mp4"
    rc, so, se = _cli(["preview", str(good_tum), "-o", str(out), "--view", "top", "--frames",
                       "6", "--size", "160x120", "--keys", str(keys), "--raw", str(good_tum),
                       "--color-by", "speed", "--workers", "1"], capfd)
    assert rc == 0, se
    frames = np.stack(list(iio.imiter(out)))
    assert frames.shape == (6, 120, 160, 3)
    # the camera stands still in the top view; only the marker moves
    diff = np.abs(frames[0].astype(int) - frames[-1].astype(int)).sum(axis=2)
    assert 0 < (diff > 60).mean() < 0.2


@pytest.mark.parametrize("env", [{"__EGL_VENDOR_LIBRARY_DIRS": "/nonexistent"},
                                 {"LIBGL_DRIVERS_PATH": "/nonexistent"}])
def test_machine_without_egl_gets_one_line_naming_the_packages(tmp_path, good_tum, env):
    """A real failure, not a mock: EGL made unusable for a fresh process."""
    import subprocess

    out = tmp_path / "x.png"
    r = subprocess.run(
        [sys.executable, "-m", "camsmooth", "preview", str(good_tum), "-o", str(out),
         "--size", "64x48"],
        env={**os.environ, **env}, capture_output=True, text=True, timeout=120,
    )
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 1, r.stderr
    assert len(lines) == 1 and DEBIAN_PACKAGES in lines[0], r.stderr
    assert r.stdout == "" and not out.exists()
