"""The report behind ``camsmooth report``: one page for the user's own trajectory.

:func:`build_report` reads, smooths, evaluates (given a reference), plots and renders, then
writes ``index.html``: an interactive 3D view (:mod:`camsmooth.report.viewer`, plotly.js
inline, works offline), the smoothing in words (:mod:`camsmooth.report.words`), error tables,
plots and previews (:mod:`camsmooth.report.sections`). :mod:`camsmooth.report.page` holds the
HTML both this page and the demo's are made of. Names are loaded on first use, as in
:mod:`camsmooth`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camsmooth.lazy import lazy_attributes

if TYPE_CHECKING:
    from camsmooth.report.pipeline import ReportResult, build_report

__all__ = ["build_report", "ReportResult"]

_LAZY = {name: "pipeline" for name in __all__}

__getattr__ = lazy_attributes(__name__, _LAZY)
