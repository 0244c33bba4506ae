"""The pages in a real browser: the demo's and a report of a real TUM file (the shared EuRoC
SLAM keyframes against motion capture where they are here, else samples/handheld.tum).

Headless Chromium (Debian's ``chromium`` package) loads ``index.html`` from a local HTTP
server, with a first script that records every error and ``console.error`` (served only to
the test), and a wrapper page reports what the browser itself found: every image loaded
(``complete``, ``naturalWidth > 0``), every video decoded a frame (H.264 in MP4;
``readyState >= 2``, no media error), nothing wider than a 1280 px window, the 3D view drew
(its WebGL scene as an image through ``Plotly.toImage``, non-white pixels counted), and the
time slider, moved by script, moved the markers. A screenshot of the first screen is taken
as well (in pytest's temporary folder)."""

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
import test_report

demo_dir = test_demo.demo_dir  # the same small demo run as tests/report/test_demo.py (a fixture)

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium not installed (Debian: apt-get install chromium)"
)
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--mute-audio", "--hide-scrollbars", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
WIDTH = 1280

# Loads the report in an iframe of the window's width (same origin: both served by the
# test's server) and writes what it found, as JSON, into <pre id="result">.
CHECK_PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>check</title>
<style>body {{ margin: 0 }} iframe {{ border: 0; width: {w}px; height: 1200px }}</style>
</head><body><pre id="result">pending</pre>
<iframe id="f" src="index.html?check"></iframe>
<script>
const f = document.getElementById("f");
async function view3d(w, d) {{
  const gd = d.getElementById("view3d");
  if (!gd || !w.Plotly) return null;
  const url = await w.Plotly.toImage(gd, {{format: "png", width: 600, height: 400}});
  const img = new Image();
  img.src = url;
  await img.decode();
  const c = document.createElement("canvas");
  c.width = img.width; c.height = img.height;
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0);
  const px = g.getImageData(0, 0, c.width, c.height).data;
  let inked = 0;
  for (let k = 0; k < px.length; k += 4) if (px[k] + px[k + 1] + px[k + 2] < 600) inked++;
  const markers = () => gd.data.filter(t => t.name.endsWith(" now")).map(t => [t.x[0], t.y[0], t.z[0]]);
  const before = markers();
  const slider = d.getElementById("view3d-time");
  slider.value = String(Math.round(slider.max / 2));
  slider.dispatchEvent(new Event("input"));
  await new Promise(r => setTimeout(r, 300));
  return {{inked: inked, before: before, after: markers(),
           label: d.getElementById("view3d-time-label").textContent}};
}}
async function report(decoded) {{
  const d = f.contentDocument, w = f.contentWindow;
  let view = null;
  try {{ view = await view3d(w, d); }} catch (e) {{ w.__errors.push("view check: " + e); }}
  const out = {{
    title: d.title,
    images: [...d.images].map((i, k) => [i.getAttribute("src"), decoded[k], i.naturalWidth]),
    videos: [...d.querySelectorAll("video")].map(v =>
      [v.getAttribute("src"), v.readyState, v.error ? v.error.code : null, v.videoWidth]),
    links: [...d.querySelectorAll("a[href]")].map(a => a.getAttribute("href")),
    scrollWidth: d.documentElement.scrollWidth,
    innerWidth: w.innerWidth,
    errors: w.__errors || ["the error recorder did not run"],
    view: view,
  }};
  document.getElementById("result").textContent = JSON.stringify(out);
  // the test's server waits for this (real time: WebGL readbacks outlast a virtual-time budget)
  fetch("/__result", {{method: "POST", body: JSON.stringify(out)}});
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
  waited.then(() => report([...f.contentDocument.images].map(i => i.complete)))
    .catch(e => fetch("/__result", {{method: "POST", body: JSON.stringify({{failed: String(e)}})}}));
}});
</script></body></html>
"""


# Put first in the page's <head>: records what the browser reports as errors.
RECORDER = """<script>window.__errors = [];
addEventListener("error", e => __errors.push(String(e.message || e.type)), true);
addEventListener("unhandledrejection", e => __errors.push("unhandled: " + String(e.reason)));
const __ce = console.error; console.error = (...a) => { __errors.push(a.join(" ")); __ce(...a); };
</script>"""


class _Handler(http.server.SimpleHTTPRequestHandler):
    results: list[dict] = []  # what the check page POSTed (one per browser run)
    arrived = threading.Event()

    def do_POST(self) -> None:  # noqa: N802 (the stdlib's name)
        body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
        type(self).results.append(json.loads(body))
        type(self).arrived.set()
        self.send_response(204)
        self.end_headers()

    def do_GET(self) -> None:  # noqa: N802 (the stdlib's name)
        if self.path in ("/__check.html", "/index.html?check"):
            if self.path == "/__check.html":
                body = CHECK_PAGE.format(w=WIDTH).encode()
            else:
                page = (Path(self.directory) / "index.html").read_text(encoding="utf-8")
                body = page.replace("<head>", "<head>" + RECORDER, 1).encode()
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
def report_dir(tmp_path_factory):
    """A report of a real TUM file: EuRoC SLAM keyframes against Vicon where the shared data
    is here, else the handheld sample."""
    from camsmooth.cli.main import main

    out = tmp_path_factory.mktemp("report") / "report-out"
    euroc = test_report.EUROC
    if euroc.is_dir():
        args = [str(euroc / "stamped_ba_estimate0.txt"), "--reference",
                str(euroc / "stamped_groundtruth.txt"), "--align", "se3"]
    else:
        args = [str(test_report.HANDHELD)]
    assert main(["report", *args, "-o", str(out), *test_report.ARGS]) == 0
    return out


@pytest.fixture(scope="module", params=["demo", "report"])
def page_dir(request):
    return request.getfixturevalue(f"{request.param}_dir")


@pytest.fixture(scope="module")
def served(page_dir):
    handler = functools.partial(_Handler, directory=str(page_dir))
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
    """Chromium opens the check page and stays open until the page POSTs what it found."""
    tmp = tmp_path_factory.mktemp("chromium")
    (tmp / "profile").mkdir()
    _Handler.results.clear()
    _Handler.arrived.clear()
    proc = subprocess.Popen([CHROMIUM, *FLAGS, f"--user-data-dir={tmp / 'profile'}",
                             f"--window-size={WIDTH},1400", f"{served}/__check.html"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        arrived = _Handler.arrived.wait(120)
    finally:
        proc.terminate()
        try:
            _, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
    assert arrived and _Handler.results, err[-2000:]
    found = _Handler.results[-1]
    assert "failed" not in found, found
    return found


def test_page_loads_and_every_image_decodes(browser_report, page_dir):
    assert browser_report["title"].startswith(("camsmooth demo", "camsmooth report"))
    srcs = {s for s, _, _ in browser_report["images"]}
    page = (page_dir / "index.html").read_text()
    assert srcs == set(re.findall(r'<img src="([^"]+)"', page))  # every <img> was checked
    assert "motion.png" in srcs and ("closeup.png" in srcs or "poses.png" in srcs)
    for src, decoded, width in browser_report["images"]:
        assert decoded and width > 0, src


def test_no_errors_in_the_console(browser_report):
    assert browser_report["errors"] == []


def test_every_link_resolves(browser_report, page_dir):
    for href in browser_report["links"]:
        assert (page_dir / href).exists(), href


def test_the_3d_view_draws_and_the_slider_moves_the_markers(browser_report):
    view = browser_report["view"]
    assert view is not None, "no 3D view on the page"
    assert view["inked"] > 2000  # lines and frusta, not a blank canvas (600 x 400 px)
    before, after = view["before"], view["after"]
    assert len(before) == len(after) >= 3  # raw, camsmooth path, fly-through (and reference)
    assert any(a != b for a, b in zip(before, after, strict=True))
    assert view["label"] != "t = 0.00 s"


def test_every_video_decodes_a_frame(browser_report, page_dir):
    """H.264 in MP4, as the pages write it, plays in Debian's Chromium (its ffmpeg has the
    codec); a build without it reports MEDIA_ERR_SRC_NOT_SUPPORTED (4) here."""
    videos = browser_report["videos"]
    want = {"orbit.mp4", "follow.mp4"} if (page_dir / "follow.mp4").exists() else {"orbit.mp4"}
    assert {v[0] for v in videos} == want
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
