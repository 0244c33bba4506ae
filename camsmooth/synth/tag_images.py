"""Render tag image sequences with ground truth, for scoring ``camsmooth detect`` end to end.

Each tag is a texture (the official tag image, with its white quiet-zone border of one cell)
mapped into the image by the plane-induced homography ``H = K [r1 r2 t]`` of its tag plane,
rendered ``supersample`` times larger and box-filtered down (anti-aliasing), then blurred
(Gaussian, ``blur_px`` sigma in output pixels) and given Gaussian grey-level noise
(``noise_std`` in 0..255 units). Pixel convention: the centre of the top-left pixel is (0, 0).

OpenCV 5.1.0's ``generateImageMarker`` draws AprilTag codes rotated by 180 degrees from the
official images (:data:`camsmooth.apriltag.detect.OPENCV_CORNER_SHIFT`); the texture is turned
back so the rendered tags are the official ones (pupil-apriltags reads them as such).

Poses are world_from_cam (OpenCV camera axes); the camera is pinhole (distortion ignored).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from camsmooth.apriltag.detect import CELLS, OPENCV_CORNER_SHIFT, family_name, opencv_dictionary
from camsmooth.apriltag.layouts import Layout, read_layout, write_layout
from camsmooth.errors import CamsmoothError
from camsmooth.lazy import optional_import
from camsmooth.synth.tags import TAG_CAMERA, wall_layout
from camsmooth.trajectory import Camera, Trajectory

cv2 = optional_import("cv2", "rendering tag images")

__all__ = ["tag_texture", "render_frame", "write_tag_sequence", "default_layout"]


def default_layout() -> Layout:
    """One 10 cm tag36h11, id 0, on the wall ``x = 0`` facing +x (:func:`.tags.wall_layout`)."""
    return wall_layout()


def tag_texture(tag_id: int, family: str = "36h11", cell_px: int = 16) -> tuple[NDArray, float]:
    """The official tag image with a one-cell white border, and the texture's scale.

    Returns ``(texture (S, S) uint8, black_fraction)``: the black square (the tag's ``size``)
    spans ``black_fraction`` of the texture's edge, centred.
    """
    fam = family_name(family)
    cells = CELLS[fam]
    try:
        marker = cv2.aruco.generateImageMarker(opencv_dictionary(fam), int(tag_id), cells * cell_px)
    except cv2.error:
        raise CamsmoothError(f"tag id {tag_id} does not exist in family {fam}") from None
    if OPENCV_CORNER_SHIFT == 2:
        marker = marker[::-1, ::-1]
    tex = np.full(((cells + 2) * cell_px,) * 2, 255, np.uint8)
    tex[cell_px:-cell_px, cell_px:-cell_px] = marker
    return np.ascontiguousarray(tex), cells / (cells + 2)


def render_frame(world_from_cam: NDArray[np.float64], camera: Camera, layout: Layout, *,
                 supersample: int = 3, background: int = 110,
                 textures: dict[int, tuple[NDArray, float]] | None = None,
                 drawn: list[int] | None = None) -> NDArray[np.float32]:
    """One noiseless grey image (float32, 0..255) of ``layout`` seen from ``world_from_cam``.

    ``drawn``, when given, receives the ids of the tags that were drawn (facing the camera,
    in front of it and at least partly in the image).
    """
    ss = int(supersample)
    W, H = camera.width * ss, camera.height * ss
    img = np.full((H, W), float(background), np.float32)
    R_wc, c = world_from_cam[:3, :3], world_from_cam[:3, 3]
    K = camera.K
    textures = textures if textures is not None else {}
    family = layout.family or "36h11"
    for row, tid in enumerate(layout.ids):
        if int(tid) not in textures:
            textures[int(tid)] = tag_texture(int(tid), family)
        tex, frac = textures[int(tid)]
        S = tex.shape[0]
        T_wt = layout.world_from_tag[row]
        # cam_from_tag
        R_ct = R_wc.T @ T_wt[:3, :3]
        t_ct = R_wc.T @ (T_wt[:3, 3] - c)
        if R_ct[2, 2] >= 0:  # tag z (out of the face) must point towards the camera
            continue
        half = 0.5 * layout.sizes[row] / frac  # half edge of the whole texture, metres
        quad = np.array([[-half, half], [half, half], [half, -half], [-half, -half]])
        pc = quad @ R_ct[:, :2].T + t_ct
        if (pc[:, 2] <= 1e-3).any():
            continue
        uv = (pc[:, :2] / pc[:, 2:]) * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
        dst = (uv * ss + (ss - 1) / 2.0).astype(np.float32)
        src = np.array([[-0.5, -0.5], [S - 0.5, -0.5], [S - 0.5, S - 0.5], [-0.5, S - 0.5]],
                       np.float32)
        Hm = cv2.getPerspectiveTransform(src, dst)
        x0, y0 = np.floor(dst.min(axis=0)).astype(int) - 2
        x1, y1 = np.ceil(dst.max(axis=0)).astype(int) + 2
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
        if x1 <= x0 or y1 <= y0:
            continue
        shift = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1]], np.float64)
        Hs = shift @ Hm
        size = (int(x1 - x0), int(y1 - y0))
        warped = cv2.warpPerspective(tex.astype(np.float32), Hs, size, flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        mask = cv2.warpPerspective(np.ones_like(tex, np.float32), Hs, size,
                                   flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                                   borderValue=0)
        sub = img[y0:y1, x0:x1]
        sub[...] = sub * (1.0 - mask) + warped
        if drawn is not None:
            drawn.append(int(tid))
    out = cv2.resize(img, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
    return out


MAX_BLUR_PX = 100.0  # a blur's sigma; wider, a tag is gone and OpenCV's kernel takes minutes
MAX_RENDER_SIDE = 8192  # pixels; the command line's largest image side too


def _finish(img: NDArray[np.float32], blur_px: float, noise_std: float,
            rng: np.random.Generator) -> NDArray[np.uint8]:
    if blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_px)
    if noise_std > 0:
        img = img + rng.normal(0.0, noise_std, img.shape).astype(np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def render_sequence(trajectory: Trajectory, camera: Camera, layout: Layout, *, seed: int = 0,
                    blur_px: float = 0.5, noise_std: float = 2.0, supersample: int = 3):
    """Yield ``(grey uint8 frame, ids drawn)`` per pose, reproducibly by ``seed``."""
    rng = np.random.default_rng(seed)
    textures: dict[int, tuple[NDArray, float]] = {}
    for m in trajectory.matrices():  # one image per pose: the work is per image, not per sample
        drawn: list[int] = []
        img = render_frame(m, camera, layout, supersample=supersample, textures=textures,
                           drawn=drawn)
        yield _finish(img, blur_px, noise_std, rng), drawn


def write_tag_sequence(trajectory: Trajectory, out_dir: str | os.PathLike[str], *,
                       layout_path: str | os.PathLike[str] | None = None,
                       camera: Camera | None = None, seed: int = 0, blur_px: float = 0.5,
                       noise_std: float = 2.0, tag_size: float | None = None,
                       progress: bool = False) -> dict[str, Any]:
    """Render ``trajectory`` as tag images under ``out_dir``, with intrinsics, layout and gt.

    Writes (each atomically; the image folder appears whole or not at all)::

        out_dir/images/frame_000000.png ...   8-bit grey PNG, one per pose
        out_dir/intrinsics.yaml               OpenCV YAML of the camera
        out_dir/layout.json                   the tag layout (camsmooth simple JSON)
        out_dir/gt.tum                        the trajectory (world_from_cam), TUM

    ``layout_path``: a layout file (default: one 10 cm tag36h11 id 0 at the origin, on the
    wall ``x = 0`` facing +x, as in the ``tags`` scene);
    ``camera``: default the trajectory's camera, else :data:`~.tags.TAG_CAMERA`; ``tag_size``
    is needed for WPILib layouts. Returns a dict of the paths (str) and counts, with
    ``visible_frames`` (poses that saw at least one tag face-on enough to be drawn).
    """
    from camsmooth.apriltag.intrinsics import write_intrinsics
    from camsmooth.io.atomic import atomic_dir
    from camsmooth.io.tum import write_tum

    out = Path(out_dir)
    if not out.is_dir():
        raise CamsmoothError(f"{out}: output folder does not exist")
    if len(trajectory) == 0:
        raise CamsmoothError("cannot render an empty trajectory")
    if blur_px < 0 or noise_std < 0:
        raise CamsmoothError("blur_px and noise_std must be >= 0")
    if not blur_px <= MAX_BLUR_PX:  # OpenCV's kernel grows with sigma, in C code no signal stops
        raise CamsmoothError(f"`blur_px` {blur_px:g} is more than {MAX_BLUR_PX:g} pixels: the "
                             "renders would be flat grey")
    layout = read_layout(layout_path, tag_size) if layout_path is not None else default_layout()
    cam = camera or trajectory.camera or TAG_CAMERA
    if max(cam.width, cam.height) > MAX_RENDER_SIDE:  # rendered 3x supersampled in float32
        raise CamsmoothError(f"a {cam.width}x{cam.height} camera is larger than {MAX_RENDER_SIDE} "
                             "pixels a side: too large to render")
    traj = trajectory.replace(cameras=[cam] * len(trajectory))
    names = []
    visible = 0
    from camsmooth.parallel import ProgressReport

    with atomic_dir(out / "images", force=True) as tmp, \
            ProgressReport("rendering tags", len(traj), unit="images", enabled=progress) as bar:
        frames = render_sequence(traj, cam, layout, seed=seed, blur_px=blur_px,
                                 noise_std=noise_std)
        for i, (img, drawn) in enumerate(frames):
            name = f"frame_{i:06d}.png"
            if not cv2.imwrite(str(tmp / name), img):
                raise CamsmoothError(f"{out / 'images' / name}: could not write the image")
            visible += bool(drawn)
            names.append(name)
            bar.advance()
    write_intrinsics(cam, out / "intrinsics.yaml")
    write_layout(layout, out / "layout.json")
    write_tum(traj.replace(names=names), out / "gt.tum",
              header="ground truth of the rendered tag images (world_from_cam)")
    return {
        "images": str(out / "images"),
        "intrinsics": str(out / "intrinsics.yaml"),
        "layout": str(out / "layout.json"),
        "gt": str(out / "gt.tum"),
        "frames": len(traj),
        "visible_frames": visible,
        "tag_ids": [int(i) for i in layout.ids],
        "tag_size": float(layout.sizes[0]),
        "family": layout.family or "36h11",
    }
