"""The values of a nerfstudio ``config.yml``, read without building any of its objects.

ns-train saves its config objects with PyYAML's ``yaml.dump``: python tags
(``!!python/object:CLASS``, ``!!python/object/apply:pathlib.PosixPath``), anchors and
aliases. Loading that with PyYAML's unsafe loader would import nerfstudio and run its
constructors; the safe loader refuses the tags. So the document is only *composed*
(``yaml.compose`` with the safe loader: the node graph with each node's tag, aliases
resolved, nothing constructed or executed) and the nodes are read here:

* a ``null`` scalar (``null``, ``~``, nothing) is ``None``;
* a ``pathlib`` path (``!!python/object/apply:pathlib.PosixPath`` and its Windows and
  ``Pure`` relatives, the list of its parts) is a :class:`YamlPath`;
* any other ``!!python/object:CLASS`` is a :class:`YamlTag` holding ``CLASS``, and any other
  tagged node a :class:`YamlTag` holding its tag: the object itself is never built;
* every other scalar is its text (``str``; numbers and booleans are not converted).

Keys are dotted names from the root (``pipeline.datamanager.data``), found through nested
mappings (not through lists); each comes with the line of its key (from 1), for messages.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from camsmooth.errors import InputError

__all__ = ["YamlPath", "YamlTag", "config_values"]

_TAGS = "tag:yaml.org,2002:"  # what ``!!`` stands for
_PATH_TAG = re.compile(re.escape(_TAGS) + r"python/object/apply:pathlib\.(?:Pure)?(?:Posix|Windows)?Path")
_OBJECT_TAG = _TAGS + "python/object:"
_NULL_TAG = _TAGS + "null"


class YamlPath(tuple):
    """A ``pathlib`` path as PyYAML dumps it: the tuple of its parts."""


class YamlTag(str):
    """A tagged node other than a path (``!!python/object:CLASS`` gives ``CLASS``): its tag,
    as text; the object itself is never built."""


def config_values(text: str, path: Path) -> dict[str, tuple[Any, int]]:
    """``{dotted key: (value, line)}`` of a config.yml's text (see the module notes); empty
    when the document is not a mapping. YAML that does not parse is an :class:`InputError`
    naming ``path`` and the line."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        why = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(f"not valid YAML: {why}", path, None if mark is None else mark.line + 1) from None
    out: dict[str, tuple[Any, int]] = {}
    if isinstance(root, yaml.MappingNode):
        _walk(root, "", out)
    return out


def _walk(node: yaml.MappingNode, prefix: str, out: dict[str, tuple[Any, int]]) -> None:
    for key, value in node.value:
        if not isinstance(key, yaml.ScalarNode):
            continue  # a complex key: nothing nerfstudio writes
        name = prefix + key.value
        out[name] = (_value(value), key.start_mark.line + 1)
        if isinstance(value, yaml.MappingNode):
            _walk(value, name + ".", out)


def _value(node: yaml.Node) -> Any:
    tag = node.tag or ""
    if _PATH_TAG.fullmatch(tag):
        items = node.value if isinstance(node, yaml.SequenceNode) else []
        return YamlPath(str(v.value) for v in items if isinstance(v, yaml.ScalarNode))
    if tag.startswith(_OBJECT_TAG):
        return YamlTag(tag[len(_OBJECT_TAG):])
    core = tag.startswith(_TAGS) and not tag.startswith(_TAGS + "python/")
    if tag == _NULL_TAG or (core and not isinstance(node, yaml.ScalarNode)):
        return None  # nothing, or a plain mapping or list: no value of its own
    if core:
        return node.value  # a plain, quoted or core-tagged scalar: its text
    return YamlTag(tag.replace(_TAGS, "!!", 1))  # another tag: kept as text, never constructed
