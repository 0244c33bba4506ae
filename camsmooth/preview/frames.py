"""Rendering a sequence of frames, in this process or in several, in order.

A :class:`FramePlan` says what each frame shows (camera pose, optional marker pose) and how
to caption it; :func:`render_frames` yields the finished ``(H, W, 3)`` uint8 RGB frames in
order. With ``workers > 1`` each worker process opens its own offscreen window and renders
frames handed out in chunks. Workers are forked while this process has never rendered, else
spawned (then a calling script needs the ``if __name__ == "__main__"`` guard).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.preview.geometry import frustum_segments
from camsmooth.preview.overlay import Overlay, draw_overlay, draw_segments
from camsmooth.preview.renderer import Renderer, Scene
from camsmooth.trajectory import Camera

__all__ = ["FramePlan", "render_frames", "auto_workers"]


@dataclass(frozen=True)
class FramePlan:
    """Per-frame cameras: ``poses`` (N, 4, 4) world_from_cam, ``markers`` (N, 4, 4) or None,
    ``camera`` the intrinsics (output size), ``near``/``far`` clipping in scene units."""

    poses: NDArray[np.float64]
    camera: Camera
    markers: NDArray[np.float64] | None = None
    near: float = 0.01
    far: float = 1e4

    def __len__(self) -> int:
        return len(self.poses)


def auto_workers(n_frames: int) -> int:
    """Processes worth starting for ``n_frames``.

    Measured on 2 cores (benchmarks/bench_preview.py): open3d's llvmpipe already spreads one
    render over both cores, and the H.264 encoder needs CPU too, so a second process gave
    no gain for video there; so: one process below 4 cores or for short jobs (a worker takes
    about a second to start), else one per two cores, at most 4.
    """
    cores = os.cpu_count() or 1
    if n_frames < 60 or cores < 4:
        return 1
    return min(4, cores // 2)


def _render_one(renderer: Renderer, scene: Scene, plan: FramePlan, overlay: Overlay | None,
                i: int) -> NDArray:
    img = renderer.render(plan.poses[i])
    if scene.marker is not None and plan.markers is not None:
        mk = scene.marker
        s, e = frustum_segments(plan.markers[i][None], mk.size, aspect=mk.aspect,
                                vertical_fov_deg=mk.vertical_fov_deg)
        thick = max(2, int(round(plan.camera.height / 240)))
        draw_segments(img, s, e, plan.poses[i], plan.camera.K, mk.color, thick, plan.near)
    return draw_overlay(img, overlay, i) if overlay is not None else img


# -- worker side ---------------------------------------------------------------------------

_STATE: dict[str, Any] = {}


def _init(scene: Scene, plan: FramePlan, overlay: Overlay | None) -> None:
    _STATE.update(scene=scene, plan=plan, overlay=overlay, renderer=None)


def _work(i: int) -> tuple[int, NDArray]:
    if _STATE["renderer"] is None:  # opened lazily: an error here reaches the parent
        p = _STATE["plan"]
        _STATE["renderer"] = Renderer(_STATE["scene"], p.camera.K, p.camera.width,
                                      p.camera.height, near=p.near, far=p.far)
    return i, _render_one(_STATE["renderer"], _STATE["scene"], _STATE["plan"], _STATE["overlay"],
                          i)


# -- parent side ---------------------------------------------------------------------------


def _start_method() -> str:
    """``fork`` where it works (Linux, and this process has never opened an EGL window: a
    forked child of one cannot create its own): fast, and it does not re-import the caller's
    ``__main__``, which ``spawn`` does (scripts then need ``if __name__ == "__main__"``).
    Otherwise ``spawn``."""
    if sys.platform.startswith("linux") and not Renderer.ever_opened:
        return "fork"
    return "spawn"


def render_frames(
    scene: Scene,
    plan: FramePlan,
    overlay: Overlay | None = None,
    *,
    workers: int = 1,
    progress: Any = None,
) -> Iterator[NDArray[np.uint8]]:
    """Yield the frames of ``plan`` in order; ``progress`` is a callable ``advance(n)`` or None.

    ``workers`` processes render (1: this process). Errors in workers (for example a machine
    without EGL) are raised here as :class:`CamsmoothError`.
    """
    n = len(plan)
    if n == 0:
        raise CamsmoothError("no frames to render")
    workers = max(1, min(int(workers), n))
    if workers == 1:
        with Renderer(scene, plan.camera.K, plan.camera.width, plan.camera.height,
                      near=plan.near, far=plan.far) as r:
            for i in range(n):
                img = _render_one(r, scene, plan, overlay, i)
                if progress is not None:
                    progress(1)
                yield img
        return
    ctx = mp.get_context(_start_method())
    chunk = max(1, min(8, n // (4 * workers)))
    # an executor, not a Pool: a worker that dies (or cannot start) breaks it with an error
    # instead of being replaced for ever
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init,
                               initargs=(scene, plan, overlay))
    try:
        for _, img in pool.map(_work, range(n), chunksize=chunk):
            if progress is not None:
                progress(1)
            yield img
    except BrokenProcessPool:
        raise CamsmoothError(
            "the render worker processes stopped; render with one process (`workers` 1), or "
            "in a script put the call under  if __name__ == '__main__':"
        ) from None
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
