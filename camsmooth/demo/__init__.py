"""The demo behind ``camsmooth demo``: the whole product on one synthetic scene and the
embedded real sample, shown on one page.

:func:`run_demo` runs the steps of :mod:`camsmooth.demo.pipeline`; :mod:`camsmooth.demo.stills`
frames the close-up and the real sample's still; :mod:`camsmooth.demo.page` fills the page
template ``index.html`` (package data). Names are loaded on first use, as in :mod:`camsmooth`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camsmooth.lazy import lazy_attributes

if TYPE_CHECKING:
    from camsmooth.demo.pipeline import MARKER_FILE, DemoResult, MetricsRow, run_demo

__all__ = ["run_demo", "DemoResult", "MetricsRow", "MARKER_FILE"]

_LAZY = {name: "pipeline" for name in __all__}

__getattr__ = lazy_attributes(__name__, _LAZY)
