"""The core install (pyproject's ``dependencies``) reads, fits, smooths, samples, writes and
evaluates without any extra; what needs an extra says, in one line, which one to install.

Nothing is installed here: a subprocess refuses to import the optional packages (a
``sys.meta_path`` finder raising ``ModuleNotFoundError`` for them, as a core install would),
and pyproject.toml itself is read for the extras the messages name.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from camsmooth.lazy import OPTIONAL

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "samples"
# Modules that need OpenCV as soon as they load (the AprilTag solvers, the tag renderer).
NEED_OPENCV = {
    "camsmooth.apriltag.edges", "camsmooth.apriltag.pipeline", "camsmooth.apriltag.pose",
    "camsmooth.apriltag.selfcalib", "camsmooth.synth.tag_images",
}

BLOCK = """
import sys
BLOCKED = set(sys.argv[1].split(","))

class Refuse:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None

sys.meta_path.insert(0, Refuse())
assert not BLOCKED & {m.split(".")[0] for m in sys.modules}
"""


def _run(body: str, *args: str) -> subprocess.CompletedProcess:
    code = BLOCK + textwrap.dedent(body)
    blocked = ",".join(sorted(OPTIONAL))
    return subprocess.run([sys.executable, "-c", code, blocked, *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)


def _pyproject() -> dict:
    tomllib = pytest.importorskip("tomllib", reason="tomllib is Python 3.11+")
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _requirement_name(req: str) -> str:
    import re

    return re.split(r"[\s\[<>=!~;]", req.strip(), maxsplit=1)[0].lower()


def test_core_modules_import_and_run_without_the_extras(tmp_path):
    proc = _run("""
        import importlib, json, pkgutil, sys
        import camsmooth, camsmooth.cli
        from camsmooth.lazy import MissingExtra

        need_opencv = set(json.loads(sys.argv[2]))
        loaded, refused = [], {}
        # camsmooth.cli lives in cli/ (installed under camsmooth): walked on its own path too
        names = {info.name for package in (camsmooth, camsmooth.cli)
                 for info in pkgutil.walk_packages(package.__path__, package.__name__ + ".")}
        for name in sorted(names):
            try:
                importlib.import_module(name)
                loaded.append(name)
            except MissingExtra as exc:
                refused[name] = str(exc)
        # the core chain, end to end, on the embedded samples
        traj = camsmooth.read(sys.argv[3])
        colmap = camsmooth.read(sys.argv[4])
        path = camsmooth.fit(traj, end="clamped")
        clean = camsmooth.fit(traj, smooth="auto")
        camsmooth.write(path.sample(n=200, constant_speed="both"), sys.argv[5])
        from camsmooth.evaluation import evaluate
        rep = evaluate(clean.sample(traj.times), traj, association="nearest", max_diff=1e-6)
        print(json.dumps({"loaded": loaded, "refused": refused, "colmap": len(colmap),
                          "ape": rep.to_dict()["ape"]["rotation"]["rmse"]}))
    """, json.dumps(sorted(NEED_OPENCV)), str(SAMPLES / "handheld.tum"),
         str(SAMPLES / "colmap-splatam" / "sparse" / "0"), str(tmp_path / "out.tum"))
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert set(out["refused"]) <= NEED_OPENCV, out["refused"]
    for name, message in out["refused"].items():
        assert message.endswith("pip install 'camsmooth[apriltag]'"), (name, message)
    for core in ("camsmooth.io.colmap", "camsmooth.io.dispatch", "camsmooth.fitting.smoothing",
                 "camsmooth.evaluation.report", "camsmooth.evaluation.plots",
                 "camsmooth.preview.api", "camsmooth.cli.main", "camsmooth.cli.cmd_preview"):
        assert core in out["loaded"]
    assert out["colmap"] == 50
    assert 0 <= out["ape"] < 5.0  # degrees: the smoothed samples stay on the noisy input
    assert (tmp_path / "out.tum").read_text().count("\n") >= 200


def _cli(args: list[str]) -> subprocess.CompletedProcess:
    return _run("""
        import sys
        from camsmooth.cli.main import main
        sys.exit(main(sys.argv[2:]))
    """, *args)


def _one_line(proc: subprocess.CompletedProcess, command: str, package: str, extra: str) -> str:
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    line = lines[0]
    assert line.startswith(f"camsmooth {command}: error: ")
    assert package in line and line.endswith(f"pip install 'camsmooth[{extra}]'"), line
    return line


def test_preview_and_demo_name_the_preview_extra(tmp_path):
    tum = str(SAMPLES / "handheld.tum")
    _one_line(_cli(["preview", tum, "-o", str(tmp_path / "p.png")]), "preview", "open3d", "preview")
    _one_line(_cli(["demo", "-o", str(tmp_path / "demo")]), "demo", "open3d", "preview")
    assert not (tmp_path / "p.png").exists() and not (tmp_path / "demo").exists()


def test_detect_names_the_apriltag_extra(tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    (frames / "0001.pgm").write_bytes(b"P5\n8 8\n255\n" + bytes(64))  # a valid 8x8 grey image
    proc = _cli(["detect", str(frames), "--intrinsics", str(SAMPLES / "colmap-splatam" / "sparse" / "0"),
                 "--tag-size", "0.1", "--tag-id", "0", "-o", str(tmp_path / "poses.tum")])
    _one_line(proc, "detect", "OpenCV", "apriltag")


def test_eval_plot_names_the_plot_extra(tmp_path):
    tum = str(SAMPLES / "handheld.tum")
    proc = _cli(["eval", tum, "--reference", tum, "--plot", str(tmp_path / "p.png")])
    _one_line(proc, "eval", "matplotlib", "plot")


def test_an_unguarded_optional_import_is_still_one_line(monkeypatch, capsys):
    """The command line's net for an optional package imported without the helper."""
    from camsmooth.cli import cmd_eval, main

    def run(args):  # noqa: ANN001, ANN202
        raise ModuleNotFoundError("No module named 'open3d'", name="open3d")

    monkeypatch.setattr(cmd_eval, "run", run)
    assert main.main(["eval", "a.tum", "--reference", "b.tum"]) == 1
    err = capsys.readouterr().err.strip()
    assert err == ("camsmooth eval: error: this command needs open3d, which is not installed: "
                   "pip install 'camsmooth[preview]'")


def test_an_unrelated_import_error_is_not_disguised(monkeypatch):
    from camsmooth.cli import cmd_eval, main

    def run(args):  # noqa: ANN001, ANN202
        raise ModuleNotFoundError("No module named 'camsmooth_typo'", name="camsmooth_typo")

    monkeypatch.setattr(cmd_eval, "run", run)
    with pytest.raises(ModuleNotFoundError):
        main.main(["eval", "a.tum", "--reference", "b.tum"])


def test_pyproject_extras_hold_what_the_messages_name():
    meta = _pyproject()["project"]
    core = {_requirement_name(r) for r in meta["dependencies"]}
    assert core >= {"numpy", "scipy", "array-api-compat", "rich"}
    heavy = {"open3d", "open3d-cpu", "opencv-contrib-python-headless", "imageio", "imageio-ffmpeg",
             "matplotlib", "torch", "kornia", "rosbags", "rerun-sdk"}
    assert not core & heavy, core & heavy
    extras = meta["optional-dependencies"]
    for module, (extra, pypi) in OPTIONAL.items():
        names = {_requirement_name(r) for r in extras[extra]}
        wanted = _requirement_name(pypi.split("(")[-1].rstrip(")"))
        assert wanted in names or (module == "open3d" and "open3d-cpu" in names), (module, extra)
    assert {_requirement_name(r) for r in extras["apriltag"]} == {"opencv-contrib-python-headless"}
    # the OpenCV pin is the same wherever OpenCV comes in
    pins = {r for e in extras.values() for r in e if r.startswith("opencv")}
    assert pins == {"opencv-contrib-python-headless==5.1.0.95"}, pins
    everything = extras["all"][0]
    assert everything.startswith("camsmooth[")
    listed = set(everything[len("camsmooth["):-1].split(","))
    assert listed == set(extras) - {"all", "dev"}, listed
    assert (ROOT / meta["license-files"][0]).is_file()


def test_open3d_not_installed_names_the_extra_not_the_system_packages(monkeypatch):
    from camsmooth.lazy import MissingExtra
    from camsmooth.preview import renderer

    monkeypatch.setitem(sys.modules, "open3d", None)  # import open3d -> ModuleNotFoundError
    with pytest.raises(MissingExtra) as e:
        renderer.import_open3d()
    assert str(e.value).endswith("pip install 'camsmooth[preview]'")
    assert "apt-get" not in str(e.value)
