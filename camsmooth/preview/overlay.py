"""Text drawn onto rendered frames with OpenCV: the legend, a speed colour bar, captions.

Images are ``(H, W, 3)`` uint8 RGB; colours are RGB in [0, 1]. Sizes scale with the image
height so that a 720-line frame and a 360-line one look alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from camsmooth.lazy import optional_import

__all__ = ["LegendEntry", "Overlay", "draw_overlay", "draw_segments", "text_origin", "LEGEND_MARGIN"]

LEGEND_MARGIN = 10  # pixels at 720 lines between the image edge and the legend box


@dataclass(frozen=True)
class LegendEntry:
    """One legend row: a colour swatch and a label."""

    label: str
    color: tuple[float, float, float]


@dataclass(frozen=True)
class Overlay:
    """What to draw on each frame.

    ``entries``: legend rows (top-left box); ``colorbar``: ``(label, vmin, vmax, cmap)`` for a
    speed colour bar under the legend, or ``None``; ``title``: a line at the top right;
    ``captions``: one string per frame (bottom left), e.g. the time.
    """

    entries: tuple[LegendEntry, ...] = ()
    colorbar: tuple[str, float, float, str] | None = None
    title: str = ""
    captions: tuple[str, ...] = ()
    dark_text: bool = True


def _rgb255(c: tuple[float, float, float]) -> tuple[int, int, int]:
    return tuple(int(round(255 * min(max(v, 0.0), 1.0))) for v in c)  # type: ignore[return-value]


def _text(img: NDArray[np.uint8], text: str, org: tuple[int, int], scale: float,
          color: tuple[int, int, int], outline: tuple[int, int, int]) -> None:
    cv2 = optional_import("cv2", "rendering previews", "preview")

    th = max(1, int(round(scale * 1.6)))
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, outline, th + 2, cv2.LINE_AA)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color, th, cv2.LINE_AA)


def text_origin(shape: tuple[int, ...], text: str, corner: str) -> tuple[int, int]:
    """Where :func:`draw_overlay` puts ``text`` (its OpenCV origin, the left end of the
    baseline) in an image of ``shape`` ``(H, W, ...)``: in the ``corner`` ``"top-right"`` or
    ``"bottom-left"``, the whole text with its outline, ascent and descent (the tails of
    "g", "y") inside the image by the legend's margin, at any resolution."""
    cv2 = optional_import("cv2", "rendering previews", "preview")

    h, w = shape[0], shape[1]
    k = h / 720.0
    scale = 0.6 * k
    th = max(1, int(round(scale * 1.6)))
    (tw, asc), desc = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, th + 2)
    m = max(2, int(round(LEGEND_MARGIN * k))) + (th + 2) // 2 + 1  # outline half-width
    if corner == "top-right":
        return max(m, w - tw - m), m + asc
    if corner == "bottom-left":
        return m, max(m + asc, h - m - desc)
    raise ValueError(f"unknown corner {corner!r}")


def legend_box(height: int, overlay: Overlay) -> tuple[int, int, int, int]:
    """``(x0, y0, x1, y1)`` of the legend box in an image ``height`` lines tall (may be empty)."""
    cv2 = optional_import("cv2", "rendering previews", "preview")

    k = height / 720.0
    scale = 0.6 * k
    pad = int(round(8 * k))
    row = int(round(26 * k))
    m = int(round(LEGEND_MARGIN * k))
    widths = [cv2.getTextSize(e.label, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0]
              for e in overlay.entries]
    rows = len(overlay.entries) + (2 if overlay.colorbar else 0)
    if rows == 0:
        return (m, m, m, m)
    w = max(widths + [int(220 * k)] if overlay.colorbar else widths) + int(40 * k) + 2 * pad
    return (m, m, m + w, m + 2 * pad + rows * row)


def draw_overlay(
    img: NDArray[np.uint8], overlay: Overlay, index: int | None = None
) -> NDArray[np.uint8]:
    """Draw ``overlay`` (and frame ``index``'s caption) onto a copy of ``img``."""
    cv2 = optional_import("cv2", "rendering previews", "preview")

    out = np.ascontiguousarray(img).copy()
    h = out.shape[0]
    k = h / 720.0
    scale = 0.6 * k
    pad = int(round(8 * k))
    row = int(round(26 * k))
    ink = (20, 20, 20) if overlay.dark_text else (240, 240, 240)
    halo = (255, 255, 255) if overlay.dark_text else (0, 0, 0)
    x0, y0, x1, y1 = legend_box(h, overlay)
    if y1 > y0:
        box = out[y0:y1, x0:x1].astype(np.float32)
        out[y0:y1, x0:x1] = (0.25 * box + 0.75 * np.array(halo, np.float32)).astype(np.uint8)
        cv2.rectangle(out, (x0, y0), (x1 - 1, y1 - 1), (128, 128, 128), 1)
        y = y0 + pad
        sw = int(round(28 * k))
        for e in overlay.entries:
            yc = y + row // 2
            hh = max(2, int(4 * k))
            cv2.rectangle(out, (x0 + pad, yc - hh), (x0 + pad + sw, yc + hh), _rgb255(e.color), -1)
            _text(out, e.label, (x0 + 2 * pad + sw, yc + int(7 * k)), scale, ink, halo)
            y += row
        if overlay.colorbar:
            label, lo, hi, cmap = overlay.colorbar
            matplotlib = optional_import("matplotlib", "rendering previews", "preview")

            bw = x1 - x0 - 2 * pad
            ramp = matplotlib.colormaps[cmap](np.linspace(0.0, 1.0, bw))[:, :3]
            bar = (ramp * 255).astype(np.uint8)[None, :, :]
            yb = y + int(4 * k)
            out[yb:yb + int(12 * k), x0 + pad:x0 + pad + bw] = bar
            org = (x0 + pad, yb + int(12 * k) + row - int(6 * k))
            _text(out, f"{label}: {lo:.3g} .. {hi:.3g}", org, 0.5 * k, ink, halo)
    if overlay.title:
        _text(out, overlay.title, text_origin(out.shape, overlay.title, "top-right"), scale, ink,
              halo)
    if index is not None and index < len(overlay.captions) and overlay.captions[index]:
        cap = overlay.captions[index]
        _text(out, cap, text_origin(out.shape, cap, "bottom-left"), scale, ink, halo)
    return out


def draw_segments(
    img: NDArray[np.uint8],
    starts: NDArray[np.float64],
    ends: NDArray[np.float64],
    world_from_cam: NDArray[np.float64],
    K: NDArray[np.float64],
    color: tuple[float, float, float],
    thickness: int = 2,
    near: float = 1e-6,
) -> NDArray[np.uint8]:
    """Draw world segments projected through the pinhole camera (``K`` as in
    :class:`camsmooth.Camera`: pixel centres at +0.5), in place; segments reaching behind
    ``near`` are clipped to it. No occlusion: the lines are drawn over the image."""
    cv2 = optional_import("cv2", "rendering previews", "preview")

    R, c = world_from_cam[:3, :3], world_from_cam[:3, 3]
    a = (starts - c) @ R  # camera coordinates (R^T (X - c), row-wise)
    b = (ends - c) @ R
    za, zb = a[:, 2], b[:, 2]
    keep = (za > near) | (zb > near)
    a, b, za, zb = a[keep], b[keep], za[keep], zb[keep]
    # clip to the near plane
    s = np.clip((near - za) / np.where(zb != za, zb - za, 1.0), 0.0, 1.0)
    a = np.where((za < near)[:, None], a + s[:, None] * (b - a), a)
    s = np.clip((near - zb) / np.where(za != zb, za - zb, 1.0), 0.0, 1.0)
    b = np.where((zb < near)[:, None], b + s[:, None] * (a - b), b)
    shift = 4  # sub-pixel precision for cv2.line
    scale = float(1 << shift)

    def px(x: NDArray[np.float64]) -> NDArray[np.int64]:
        uv = (x @ K.T)[:, :2] / x[:, 2:3] - 0.5  # to OpenCV's integer pixel centres
        return np.round(np.clip(uv, -1e5, 1e5) * scale).astype(np.int64)

    pa, pb = px(a), px(b)
    col = _rgb255(color)
    for p, q in zip(pa, pb, strict=True):  # a marker has a dozen edges
        cv2.line(img, (int(p[0]), int(p[1])), (int(q[0]), int(q[1])), col, thickness,
                 cv2.LINE_AA, shift)
    return img
