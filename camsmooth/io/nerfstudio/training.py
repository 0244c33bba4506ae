"""A trained nerfstudio model's outputs folder: which data it was trained on, and where.

ns-train writes ``config.yml`` and ``dataparser_transforms.json`` into one folder,
``{output_dir}/{experiment_name}/{method_name}/{timestamp}``; :func:`read_ns_config` finds
from them the files whose world chain ``ns-render --load-config`` renders in (see
:mod:`camsmooth.io.nerfstudio.world`), without running any of the config.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from camsmooth.errors import InputError
from camsmooth.io.nerfstudio.config import YamlPath, YamlTag, config_values

__all__ = ["NerfstudioRun", "read_ns_config"]


# Where config.yml names the data, in the order the datamanager reads them: ns-train copies
# its top-level `--data` into the datamanager's, which overrides the dataparser's.
_DATA_KEYS = ("pipeline.datamanager.data", "data", "pipeline.datamanager.dataparser.data")


@dataclass(frozen=True)
class NerfstudioRun:
    """What a trained model's ``outputs/.../config.yml`` says about the world it renders in.

    ``config``: the config.yml; ``dataparser_transforms``: the ``dataparser_transforms.json``
    ns-train wrote beside it; ``data``: the dataset the dataparser read (a folder or a
    ``.json``), resolved to an existing path; ``transforms``: its ``transforms.json`` when it
    has one (the nerfstudio dataparser's; a COLMAP dataparser reads the model itself);
    ``data_key``: the config key ``data`` came from; ``dataparser``: the dataparser's config
    class (e.g. ``nerfstudio.data.dataparsers.colmap_dataparser.ColmapDataParserConfig``).
    """

    config: Path
    dataparser_transforms: Path
    data: Path
    transforms: Path | None
    data_key: str
    dataparser: str | None

    def to_dict(self) -> dict[str, Any]:
        tj = None if self.transforms is None else str(self.transforms)
        return {"config": str(self.config), "dataparser_transforms": str(self.dataparser_transforms),
                "data": str(self.data), "transforms": tj, "data_key": self.data_key,
                "dataparser": self.dataparser}


def read_ns_config(config: str | os.PathLike[str], *, cwd: str | os.PathLike[str] | None = None
                   ) -> NerfstudioRun:
    """The files of a trained nerfstudio model, from its ``config.yml`` (what
    ``ns-render --load-config`` takes), read without running any of it.

    ns-train writes ``config.yml`` and ``dataparser_transforms.json`` into one folder,
    ``{output_dir}/{experiment_name}/{method_name}/{timestamp}``. The dataset is the
    ``data`` path of ``pipeline.datamanager`` (else the top-level ``data``, else the
    dataparser's), relative to the folder ns-train ran in: that folder is found from the
    config's own place (the config's folder less those four parts), else ``cwd`` (default:
    the current folder). A missing or unreadable file, a missing key or a dataset that is
    not there is one :class:`InputError` naming the file and key.
    """
    from camsmooth.io.text import read_text

    cfg = Path(config)
    if cfg.is_dir():
        cfg = cfg / "config.yml"
    try:
        text = read_text(cfg, "config.yml", "no such file (give the config.yml of a trained model)")
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", cfg) from None
    values = config_values(text, cfg)
    if not values:
        raise InputError("not a nerfstudio config.yml: no 'key: value' lines", cfg)
    dp_file = cfg.parent / "dataparser_transforms.json"
    if not dp_file.is_file():
        raise InputError(f"no dataparser_transforms.json beside it (ns-train writes {dp_file} when "
                         "training starts)", cfg)
    found = [(k, *values[k]) for k in _DATA_KEYS if k in values]
    if not found:
        raise InputError("no 'data' key (pipeline.datamanager.dataparser.data): not a nerfstudio "
                         "config.yml", cfg)
    named = [(k, v, line) for k, v, line in found if v is not None]
    if not named:
        raise InputError(f"'{found[0][0]}' is null: the config does not say which data it was "
                         "trained on", cfg, found[0][2])
    key, value, line = named[0]
    if isinstance(value, YamlPath):
        data = Path(*value) if len(value) else Path(".")
    elif isinstance(value, str) and not isinstance(value, YamlTag) and value:
        data = Path(value)
    else:
        raise InputError(f"'{key}' is not a path: {value!r}", cfg, line)
    candidates = [data] if data.is_absolute() else []
    if not data.is_absolute():
        root = _training_folder(cfg, values)
        candidates += ([root / data] if root is not None else []) + [Path(cwd or ".") / data]
    where = next((p for p in candidates if p.exists()), None)
    if where is None:
        tried = " nor ".join(str(p) for p in dict.fromkeys(candidates))
        raise InputError(f"'{key}' is {data}, which is not at {tried}: run from the folder ns-train "
                         "ran in, or give `dataparser_transforms` instead", cfg, line)
    tj = where if where.is_file() else where / "transforms.json"
    dataparser = values.get("pipeline.datamanager.dataparser", (None, 0))[0]
    return NerfstudioRun(cfg, dp_file, where, tj if tj.is_file() else None, key,
                         str(dataparser) if isinstance(dataparser, YamlTag) else None)


def _training_folder(cfg: Path, values: dict[str, tuple[Any, int]]) -> Path | None:
    """The folder ns-train ran in: ``cfg``'s folder less ``output_dir / experiment_name /
    method_name / timestamp`` when it ends with them (``None`` otherwise)."""
    parts: list[str] = []
    for k in ("output_dir", "experiment_name", "method_name", "timestamp"):
        v = values.get(k, (None, 0))[0]
        if isinstance(v, YamlPath):
            parts += list(v)
        elif isinstance(v, str) and not isinstance(v, YamlTag):
            parts.append(v)
        else:
            return None
    rel = Path(*parts)
    if rel.is_absolute() or not rel.parts:
        return None
    here = cfg.parent.resolve()
    if here.parts[-len(rel.parts):] != rel.parts:
        return None
    return Path(*here.parts[: -len(rel.parts)])
