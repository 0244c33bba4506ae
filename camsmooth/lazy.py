"""Package attributes loaded on first use (PEP 562), so that importing a package front door
costs nothing until a name in it is asked for (the command line's ``--help`` needs no numpy)."""

from __future__ import annotations

import sys
from collections.abc import Callable
from importlib import import_module
from typing import Any


def lazy_attributes(package: str, table: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package``: ``table`` maps each attribute name to the
    submodule (relative to ``package``) that defines it; the value is cached in the package
    once loaded."""

    def __getattr__(name: str) -> Any:
        if name not in table:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(f"{package}.{table[name]}"), name)
        setattr(sys.modules[package], name, value)
        return value

    return __getattr__
