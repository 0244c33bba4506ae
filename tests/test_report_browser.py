"""The demo's page in a real browser: headless Chromium (Debian's ``chromium`` package) loads
``index.html`` from a local HTTP server, and a wrapper page reports what the browser itself
found: every image loaded (``complete``, ``naturalWidth > 0``), every video
decoded a frame (H.264 in MP4; ``readyState >= 2``, no media error), nothing wider than a
1280 px window. A screenshot of the first screen is taken as well (in pytest's temporary
folder)."""

from __future__ import annotations

import functools
import http.server
import json
import re
import shutil
import subprocess
import threading
from pathlib import Path

import imageio.v3 as iio
import pytest
import test_demo

demo_dir = test_demo.demo_dir  # the same small demo run as tests/test_demo.py (a fixture)

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium not installed (Debian: apt-get install chromium)"
)
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--mute-audio", "--hide-scrollbars"]
WIDTH = 1280

# Loads the report in an iframe of the window's width (same origin: both served by the
# test's server) and writes what it found, as JSON, into <pre id="result">.
CHECK_PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>check</title>
<style>body {{ margin: 0 }} iframe {{ border: 0; width: {w}px; height: 1200px }}</style>
</head><body><pre id="result">pending</pre>
<iframe id="f" src="index.html"></iframe>
<script>
const f = document.getElementById("f");
function report(decoded) {{
  const d = f.contentDocument, w = f.contentWindow;
  const out = {{
    title: d.title,
    images: [...d.images].map((i, k) => [i.getAttribute("src"), decoded[k], i.naturalWidth]),
    videos: [...d.querySelectorAll("video")].map(v =>
      [v.getAttribute("src"), v.readyState, v.error ? v.error.code : null, v.videoWidth]),
    scrollWidth: d.documentElement.scrollWidth,
    innerWidth: w.innerWidth,
  }};
  document.getElementById("result").textContent = JSON.stringify(out);
}}
f.addEventListener("load", () => {{
  const vids = [...f.contentDocument.querySelectorAll("video")];
  const ready = vids.map(v => new Promise(res => {{
    if (v.readyState >= 2 || v.error) return res();
    v.addEventListener("loadeddata", res);
    v.addEventListener("error", res);
    v.muted = true; v.preload = "auto"; v.load();
  }}));
  const waited = Promise.race([Promise.all(ready), new Promise(r => setTimeout(r, 15000))]);
  waited.then(() => report([...f.contentDocument.images].map(i => i.complete)));
}});
</script></body></html>
"""


class _Handler(http.server.SimpleHTTPRequestHandler):
    def do_GET(self) -> None:  # noqa: N802 (the stdlib's name)
        if self.path == "/__check.html":
            body = CHECK_PAGE.format(w=WIDTH).encode()
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)
            return
        super().do_GET()

    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture(scope="module")
def served(demo_dir):
    handler = functools.partial(_Handler, directory=str(demo_dir))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def _chromium(tmp_path: Path, *args: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    profile = tmp_path / "profile"
    profile.mkdir(exist_ok=True)
    return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def browser_report(served, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("chromium")
    r = _chromium(tmp, f"--window-size={WIDTH},1400", "--virtual-time-budget=20000",
                  "--dump-dom", f"{served}/__check.html")
    m = re.search(r'<pre id="result">(.*?)</pre>', r.stdout, re.S)
    assert m and m.group(1) != "pending", (r.stdout[-2000:], r.stderr[-2000:])
    import html

    return json.loads(html.unescape(m.group(1)))


def test_page_loads_and_every_image_decodes(browser_report, demo_dir):
    assert browser_report["title"].startswith("camsmooth demo")
    srcs = {s for s, _, _ in browser_report["images"]}
    page = (demo_dir / "index.html").read_text()
    assert srcs == set(re.findall(r'<img src="([^"]+)"', page))  # every <img> was checked
    assert {"closeup.png", "motion.png"} <= srcs
    for src, decoded, width in browser_report["images"]:
        assert decoded and width > 0, src


def test_every_video_decodes_a_frame(browser_report):
    """H.264 in MP4, as the demo writes it, plays in Debian's Chromium (its ffmpeg has the
    codec); a build without it reports MEDIA_ERR_SRC_NOT_SUPPORTED (4) here."""
    videos = browser_report["videos"]
    assert {v[0] for v in videos} == {"orbit.mp4", "follow.mp4"}
    for src, ready, error, width in videos:
        assert error is None and ready >= 2 and width > 0, (src, ready, error)


def test_nothing_overflows_a_1280_px_window(browser_report):
    assert browser_report["scrollWidth"] <= browser_report["innerWidth"] == WIDTH


def test_screenshot_of_the_first_screen(served, tmp_path):
    shot = tmp_path / "report.png"
    r = _chromium(tmp_path, f"--window-size={WIDTH},2000", f"--screenshot={shot}",
                  "--virtual-time-budget=10000", f"{served}/index.html")
    assert shot.exists(), r.stderr[-2000:]
    img = iio.imread(shot)
    assert img.shape[:2] == (2000, WIDTH)
    assert img[:, :, :3].std() > 20.0  # text and pictures, not a blank or error page
