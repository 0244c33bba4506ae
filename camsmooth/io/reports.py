"""What an import read and what it left out, as a typed object.

The COLMAP reader builds an :class:`ImportReport` and hands it on as the trajectory's
``import_report``: it travels with the trajectory through ``select``/``replace`` (the counts
describe the model as it was read; a later ``select`` does not change them). camsmooth JSON
files keep it as the keys of their ``metadata`` object (:meth:`ImportReport.to_dict`, the
record these files have always held), and :meth:`ImportReport.from_record` reads it back
from there; no other code reads the keys by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from camsmooth.summaries import summary_repr, summary_str
from camsmooth.wording import count

__all__ = ["ImportReport"]

SHOWN_NAMES = 3  # skipped image names a summary lists before "and N more"


@dataclass(frozen=True)
class ImportReport:
    """A COLMAP import: ``num_imported`` of the model's ``num_images`` images became poses.

    The others were skipped as ``skipped_unregistered_names`` (images with no pose, natural
    name order) or ``skipped_other_sensors`` (images of rig sensors other than the one read).
    ``order``: how the poses were ordered and timed (``"name"``, ``"tour"`` or
    ``"time_from_name"``); ``fps``: frames per second of the index times (``None`` for
    times from names). ``source`` (the model folder), ``layout`` (``"binary"`` or
    ``"text"``) and ``num_points3D`` are ``None`` where unknown: a reconstruction in memory
    has no folder, and points are counted only when they are read.
    """

    order: str
    num_images: int
    num_imported: int
    skipped_unregistered_names: tuple[str, ...]
    skipped_other_sensors: int
    num_cameras: int
    fps: float | None = None
    source: str | None = None
    layout: str | None = None
    num_points3D: int | None = None  # noqa: N815 (the metadata key's spelling)
    format: str = "colmap"

    @property
    def skipped_unregistered(self) -> int:
        """How many images were skipped for having no pose."""
        return len(self.skipped_unregistered_names)

    def to_dict(self) -> dict[str, Any]:
        """The record's keys (JSON values), in the order camsmooth JSON files have always
        held them; unknown fields (``None``) are left out."""
        d: dict[str, Any] = {
            "format": self.format,
            "order": self.order,
            "num_images": self.num_images,
            "num_imported": self.num_imported,
            "skipped_unregistered": self.skipped_unregistered,
            "skipped_unregistered_names": list(self.skipped_unregistered_names),
            "skipped_other_sensors": self.skipped_other_sensors,
            "num_cameras": self.num_cameras,
            "fps": self.fps,
            "source": self.source,
            "layout": self.layout,
            "num_points3D": self.num_points3D,
        }
        return {k: v for k, v in d.items() if v is not None}

    @classmethod
    def from_record(cls, meta: dict[str, Any]) -> ImportReport | None:
        """The report a camsmooth JSON file's ``metadata`` object holds (:meth:`to_dict`), or
        ``None`` if it holds none."""
        if meta.get("format") != "colmap" or "num_imported" not in meta:
            return None
        return cls(
            order=str(meta["order"]),
            num_images=int(meta["num_images"]),
            num_imported=int(meta["num_imported"]),
            skipped_unregistered_names=tuple(meta.get("skipped_unregistered_names", ())),
            skipped_other_sensors=int(meta.get("skipped_other_sensors", 0)),
            num_cameras=int(meta.get("num_cameras", 0)),
            fps=None if meta.get("fps") is None else float(meta["fps"]),
            source=meta.get("source"),
            layout=meta.get("layout"),
            num_points3D=None if meta.get("num_points3D") is None else int(meta["num_points3D"]),
        )

    def summary(self) -> str:
        """One line of what was imported, and a second of what was skipped and why (only if
        anything was)."""
        how = {"name": "ordered by name", "tour": "ordered by a tour over the views",
               "time_from_name": "timed by their names"}.get(self.order, f"order {self.order}")
        model = f"{self.layout} COLMAP model" if self.layout else "COLMAP reconstruction"
        extra = [how, count(self.num_cameras, "camera")]
        if self.num_points3D is not None:
            extra.append(f"{self.num_points3D} 3D points")
        lines = [f"imported {self.num_imported} of {self.num_images} images from the {model} "
                 f"({', '.join(extra)})"]
        skipped = []
        if self.skipped_unregistered:
            names = list(self.skipped_unregistered_names[:SHOWN_NAMES])
            more = self.skipped_unregistered - len(names)
            listed = ", ".join(names) + (f" and {more} more" if more else "")
            skipped.append(f"{self.skipped_unregistered} unregistered (no pose: {listed})")
        if self.skipped_other_sensors:
            skipped.append(f"{self.skipped_other_sensors} of other rig sensors (not the camera read)")
        if skipped:
            lines.append("skipped " + "; ".join(skipped))
        return "\n".join(lines)

    __repr__ = summary_repr  # the summary on one line, never the names
    __str__ = summary_str
