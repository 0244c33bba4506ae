"""The package as installed: ``camsmooth`` from ``camsmooth/``, its command line from the
top-level ``cli/`` as ``camsmooth.cli`` (never a bare ``cli`` module), the embedded samples and
the demo's page as package data. Checked from a wheel built here and from the editable install
the Makefile makes."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib", reason="reading pyproject.toml needs Python 3.11")

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SETUPTOOLS = PYPROJECT["tool"]["setuptools"]


def _package_folders() -> set[str]:
    """Every package of the source tree, by import name (folders with an ``__init__.py``)."""
    roots = {"camsmooth": ROOT / "camsmooth", **{k: ROOT / v for k, v in SETUPTOOLS["package-dir"].items()}}
    found = set()
    for name, folder in roots.items():
        for init in folder.rglob("__init__.py"):
            rel = init.parent.relative_to(folder).parts
            if "__pycache__" not in rel:
                found.add(".".join((name, *rel)))
    return found


def test_every_package_folder_is_listed_for_the_wheel():
    listed = set(SETUPTOOLS["packages"])
    assert _package_folders() == listed, (_package_folders() ^ listed)


def _run(args: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


PROBE = """
import importlib.resources as r, pathlib, camsmooth, camsmooth.cli
from camsmooth.demo.stills import sample_model
print(pathlib.Path(camsmooth.__file__).parent)
print(pathlib.Path(camsmooth.cli.__file__).parent)
print(sample_model())
print(len((r.files("camsmooth.demo") / "index.html").read_text()))
traj = camsmooth.read(sample_model(), time_from_name=True)
print(len(traj))
"""


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel of a copy of the source tree (the build leaves nothing in the checkout)."""
    pytest.importorskip("setuptools")
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in ("camsmooth", "cli", "samples"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    out = tmp_path_factory.mktemp("wheel")
    done = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                 "-w", str(out), str(src)], cwd=out)
    assert done.returncode == 0, done.stderr
    (whl,) = out.glob("camsmooth-*.whl")
    return whl


def test_the_wheel_holds_the_command_line_under_camsmooth_and_the_package_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert tops == {"camsmooth"}, tops  # no bare `cli` or `samples` in site-packages
    for need in ("camsmooth/py.typed", "camsmooth/cli/main.py", "camsmooth/__main__.py",
                 "camsmooth/demo/index.html", "camsmooth/samples/handheld.tum",
                 "camsmooth/samples/colmap-splatam/sparse/0/images.bin"):
        assert need in names, need
    assert "camsmooth/cli/__main__.py" not in names  # one __main__: python -m camsmooth


def test_the_installed_wheel_runs_from_anywhere(wheel, tmp_path):
    target = tmp_path / "site"
    done = _run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target),
                 str(wheel)], cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    # the wheel's copy first on the path (the editable install's finder only answers after it)
    env = {**os.environ, "PYTHONPATH": str(target)}
    away = tmp_path / "elsewhere"
    away.mkdir()
    script = _run([str(target / "bin" / "camsmooth"), "--help"], cwd=away, env=env)
    assert script.returncode == 0 and "world_from_cam" in script.stdout, script.stderr
    module = _run([sys.executable, "-m", "camsmooth", "fit", "--help"], cwd=away, env=env)
    assert module.returncode == 0 and "--constant-speed" in module.stdout, module.stderr
    probe = _run([sys.executable, "-c", PROBE], cwd=away, env=env)
    assert probe.returncode == 0, probe.stderr
    package, cli, model, page, views = probe.stdout.split()
    assert Path(package) == target / "camsmooth" and Path(cli) == target / "camsmooth" / "cli"
    assert Path(model) == target / "camsmooth" / "samples" / "colmap-splatam" / "sparse" / "0"
    assert int(page) > 1000 and int(views) == 50


def test_the_editable_install_runs_from_anywhere(tmp_path):
    """The Makefile's ``pip install -e``: the command line from ``cli/``, the samples from
    ``samples/``, with the checkout not on the path (run from elsewhere)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    probe = _run([sys.executable, "-c", PROBE], cwd=tmp_path, env=env)
    if probe.returncode and "No module named 'camsmooth'" in probe.stderr:
        pytest.skip("camsmooth is not installed in this interpreter (make test installs it editable)")
    assert probe.returncode == 0, probe.stderr
    package, cli, model, _, views = probe.stdout.split()
    assert Path(package) == ROOT / "camsmooth" and Path(cli) == ROOT / "cli"
    assert Path(model) == ROOT / "samples" / "colmap-splatam" / "sparse" / "0" and int(views) == 50
    module = _run([sys.executable, "-m", "camsmooth", "--help"], cwd=tmp_path, env=env)
    assert module.returncode == 0 and "world_from_cam" in module.stdout, module.stderr
