"""The HTML of camsmooth's pages, shared by ``camsmooth report`` and ``camsmooth demo``.

One shell (:func:`shell`: the style, plotly.js inline when the page has a 3D view), one
colour legend for every picture on the page (:func:`legend`: the previews' ``COLORS`` by
role), and the pieces both pages are made of: figures with captions, videos, tables. Every
text is escaped as HTML here; callers pass plain strings (and HTML only where a parameter
says so). Numbers are shown to 4 significant digits, a missing one as a dash.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Sequence
from typing import Any

__all__ = ["shell", "legend", "figure", "video", "table", "shown", "ROLE_NAMES", "CSS"]

#: the legend's words for each colour role, in the order shown
ROLE_NAMES = {
    "raw": "raw input (a dot per frame)",
    "estimate": "camsmooth path",
    "reference": "reference / ground truth (dashed)",
    "flythrough": "fly-through",
    "marker": "current pose (videos, 3D view)",
}

CSS = """
body { font-family: system-ui, sans-serif; max-width: 1040px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
video, img { max-width: 100%; border: 1px solid #ccc; }
table { border-collapse: collapse; margin: 1em 0; display: block; max-width: 100%; overflow-x: auto; }
td, th { border: 1px solid #ccc; padding: 4px 8px; text-align: right; }
td:first-child, th:first-child { text-align: left; }
.caption { color: #444; font-size: 95%; }
.legend { display: flex; flex-wrap: wrap; gap: .4em 1.4em; padding: .5em .8em; border: 1px solid #ddd;
          border-radius: 4px; background: #fafafa; position: sticky; top: 0; z-index: 5; }
.legend span.swatch { display: inline-block; width: 1.6em; height: .5em; margin-right: .4em;
                      vertical-align: middle; border-radius: 2px; }
.view3d { border: 1px solid #ccc; }
.slider { margin: .3em .8em; display: flex; gap: .8em; align-items: center; }
.slider input { flex: 1; }
.words li { margin: .2em 0; }
code { background: #f3f3f3; padding: 0 .2em; }
"""


def shown(v: Any, digits: int = 4) -> str:
    """A table cell: a float to ``digits`` significant digits, ``None`` or not finite a dash."""
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}g}" if math.isfinite(v) else "–"
    return html.escape(str(v))


def legend(roles: Iterable[str]) -> str:
    """The page's one colour legend: a swatch and :data:`ROLE_NAMES` for each role shown."""
    from camsmooth.preview.scene import hex_color

    items = "".join(f'<span><span class="swatch" style="background:{hex_color(r)}"></span>'
                    f"{html.escape(ROLE_NAMES[r])}</span>" for r in ROLE_NAMES if r in set(roles))
    return f'<div class="legend" id="legend">{items}</div>'


def figure(src: str, alt: str, caption: str = "") -> str:
    """An image and its caption (plain text)."""
    cap = f'<p class="caption">{html.escape(caption)}</p>' if caption else ""
    return f'<p><img src="{html.escape(src)}" alt="{html.escape(alt)}"></p>{cap}'


def video(src: str, poster: str | None = None, *, autoplay: bool = False) -> str:
    """A looping, muted H.264 video with controls."""
    extra = f' poster="{html.escape(poster)}"' if poster else ""
    play = " autoplay" if autoplay else ""
    return f'<video src="{html.escape(src)}"{extra} controls{play} muted loop playsinline></video>'


def table(head: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A table: ``head`` the column titles, each row's cells through :func:`shown`."""
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{shown(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def shell(title: str, body_html: str, *, with_3d: bool = False) -> str:
    """A whole page: ``title`` (plain text), ``body_html`` (HTML), and plotly.js inline when
    ``with_3d`` (the page then works offline, from any folder)."""
    script = ""
    if with_3d:
        from camsmooth.report.viewer import plotly_script

        script = f'<script type="text/javascript">{plotly_script()}</script>'
    return (f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8">\n'
            f"<title>{html.escape(title)}</title>\n<style>{CSS}</style>\n{script}</head><body>\n"
            f"{body_html}\n</body></html>\n")
