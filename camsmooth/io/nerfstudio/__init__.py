"""nerfstudio and instant-ngp files: ``camera_path.json`` (for ``ns-render camera-path``) and
``transforms.json`` (the data format), with nerfstudio's chain of world transforms.

One concern a module: :mod:`.world` (the chain from the COLMAP world to a trained model's,
and the OpenGL camera axes), :mod:`.camera_path` (``camera_path.json``), :mod:`.viewer`
(the viewer's keyframes written beside it), :mod:`.transforms` (``transforms.json``),
:mod:`.ns_cameras` (``ns-export cameras`` lists), :mod:`.training` (what a trained model's
outputs folder says about its data) and :mod:`.config` (reading its ``config.yml``). This
front door names the public API and loads it on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camsmooth.lazy import lazy_attributes

if TYPE_CHECKING:
    from camsmooth.io.nerfstudio.camera_path import camera_path_dict, read_camera_path, write_nerfstudio
    from camsmooth.io.nerfstudio.ns_cameras import read_ns_cameras
    from camsmooth.io.nerfstudio.training import NerfstudioRun, read_ns_config
    from camsmooth.io.nerfstudio.transforms import read_transforms, transforms_dict, write_transforms
    from camsmooth.io.nerfstudio.world import (
        GL_FROM_CV,
        NS_PROCESS_DATA_TRANSFORM,
        gl_camera_to_world,
        load_applied_transform,
        load_dataparser_transform,
        nerfstudio_world,
    )

__all__ = [
    "GL_FROM_CV",
    "NS_PROCESS_DATA_TRANSFORM",
    "nerfstudio_world",
    "NerfstudioRun",
    "read_ns_config",
    "load_applied_transform",
    "load_dataparser_transform",
    "gl_camera_to_world",
    "camera_path_dict",
    "write_nerfstudio",
    "read_camera_path",
    "read_ns_cameras",
    "transforms_dict",
    "write_transforms",
    "read_transforms",
]

_LAZY = {
    "GL_FROM_CV": "world", "NS_PROCESS_DATA_TRANSFORM": "world", "nerfstudio_world": "world",
    "load_applied_transform": "world", "load_dataparser_transform": "world",
    "gl_camera_to_world": "world",
    "NerfstudioRun": "training", "read_ns_config": "training",
    "camera_path_dict": "camera_path", "write_nerfstudio": "camera_path", "read_camera_path": "camera_path",
    "read_ns_cameras": "ns_cameras",
    "transforms_dict": "transforms", "write_transforms": "transforms", "read_transforms": "transforms",
}

__getattr__ = lazy_attributes(__name__, _LAZY)
