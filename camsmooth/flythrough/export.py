"""What a fly-through's output file needs beside its frames: the writer's options per format.

:func:`write_options` gives ``camsmooth.write``'s keyword options for a fly-through of
``source`` (the input trajectory) written in a format: a nerfstudio ``camera_path.json``
in the trained model's world (its ``transforms.json``, ``dataparser_transforms.json`` or
``config.yml``), a Blender script with the scene's points beside the camera, a COLMAP model
with the input model's 3D points. An option given for a format that does not take it is an
error rather than silently ignored, and a ``camera_path.json`` of a COLMAP model written
without the model's world is warned: ns-render would place every camera wrong.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from typing import Any

from camsmooth.errors import CamsmoothError
from camsmooth.trajectory import Trajectory

__all__ = ["ExportOptions", "write_options"]

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class ExportOptions:
    """The choices of a fly-through's output, by format.

    nerfstudio ``camera_path.json``: ``transforms`` (the ``transforms.json`` the model was
    trained from), ``dataparser_transforms`` (the trained model's
    ``dataparser_transforms.json``), ``ns_config`` (its ``config.yml``, instead of both);
    ``legacy``: whether the dataparser transform excludes the ``applied_transform`` (older
    nerfstudio), ``None`` to decide from the training cameras. COLMAP model: ``colmap_text``
    (``.txt`` files instead of binary), ``colmap_points`` (keep the input model's 3D points),
    ``force`` (replace a folder camsmooth did not write).
    """

    transforms: PathLike | None = None
    dataparser_transforms: PathLike | None = None
    ns_config: PathLike | None = None
    legacy: bool | None = None
    colmap_text: bool = False
    colmap_points: bool = True
    force: bool = False


def write_options(fmt: str, source: Trajectory, options: ExportOptions) -> dict[str, Any]:
    """Keyword options for ``camsmooth.write(frames, output, format=fmt, **options)``."""
    opts: dict[str, Any] = {}
    world_files = {"transforms": options.transforms, "dataparser_transforms": options.dataparser_transforms,
                   "ns_config": options.ns_config}
    if fmt == "nerfstudio":
        opts["transforms"] = options.transforms
        opts["dataparser_transforms"] = options.dataparser_transforms
        if options.ns_config is not None:
            opts["ns_config"] = options.ns_config
        if source.metadata.get("format") == "colmap" and not any(world_files.values()):
            warnings.warn("camera_path.json in the COLMAP model's own world: a trained nerfstudio "
                          "model lives in its dataparser's world, so give `ns_config` "
                          "outputs/.../config.yml, or `dataparser_transforms` "
                          "outputs/.../dataparser_transforms.json (with `transforms`, its data's "
                          "transforms.json, for a model from an older nerfstudio), for ns-render "
                          "to place the cameras right", stacklevel=2)
        if options.legacy is not None:
            opts["legacy"] = options.legacy
    else:
        wrong = [f"`{k}`" for k, v in world_files.items() if v is not None]
        if wrong:
            raise CamsmoothError(f"{', '.join(wrong)}: only for nerfstudio camera_path.json output")
    if fmt == "blender" and source.points is not None:
        opts["points"] = source.points  # the scene's points as a mesh beside the camera
    if fmt == "colmap":
        opts["text"] = bool(options.colmap_text)
        opts["force"] = bool(options.force)
        cloud = source.points
        if options.colmap_points and cloud is not None and len(cloud):
            opts["points"] = cloud.xyz
            opts["colors"] = cloud.rgb
    elif options.colmap_text:
        raise CamsmoothError("`colmap_text`: only for COLMAP output")
    return opts
