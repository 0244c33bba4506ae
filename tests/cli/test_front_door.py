"""The API's front door: ``camsmooth.evaluate``, a fitted path as the estimate, the lazy API
in ``dir`` and ``help``, and reports that print as their summary, never as arrays."""

from __future__ import annotations

import importlib
import pydoc
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import camsmooth as cs
from camsmooth.evaluation import evaluate
from camsmooth.io.reports import ImportReport

SAMPLE = Path(__file__).resolve().parents[2] / "samples" / "handheld.tum"
LAZY_DOORS = ("camsmooth", "camsmooth.io", "camsmooth.fitting", "camsmooth.preview", "camsmooth.flythrough",
              "camsmooth.report", "camsmooth.demo", "camsmooth.apriltag", "camsmooth.io.colmap")


@pytest.fixture(scope="module")
def traj():
    return cs.read(SAMPLE)


def test_evaluate_is_at_the_front_door():
    assert cs.evaluate is evaluate
    assert "evaluate" in cs.__all__


@pytest.mark.parametrize("name", LAZY_DOORS)
def test_dir_lists_the_lazy_api_before_it_is_loaded(name):
    # a fresh interpreter: nothing of the API loaded yet, and dir() already lists it
    code = (f"import sys, {name} as m; names = dir(m); "
            "print(sorted(set(m.__all__) - set(names)) if hasattr(m, '__all__') else []); "
            "print('numpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    missing, numpy_loaded = out.splitlines()
    assert missing == "[]", (name, missing)
    if name == "camsmooth":
        assert numpy_loaded == "False"


def test_dir_and_help_of_camsmooth():
    names = dir(cs)
    for name in ("evaluate", "fit", "fit_many", "read", "write", "PosePath", "Trajectory", "FitReport"):
        assert name in names
    text = pydoc.render_doc(cs, renderer=pydoc.plaintext)
    assert "evaluate(estimate" in text and "fit(" in text and "class PosePath" in text
    # every lazy door, not only the top one
    io = importlib.import_module("camsmooth.io")
    assert "read" in dir(io) and "write" in dir(io)


def test_evaluate_takes_a_fitted_path_at_the_reference_times(traj):
    path = cs.fit(traj.select(list(range(10, 110))))  # shorter than the reference
    report = cs.evaluate(path, traj)
    inside = (traj.times >= path.t_start) & (traj.times <= path.t_end)
    assert len(report.matched) == int(inside.sum()) == 100
    np.testing.assert_array_equal(report.matched.times, traj.times[inside])
    # an interpolating path passes through its keys: no error at the reference's own poses
    assert float(np.max(report.ape_translation)) < 1e-9
    assert report.sampled_path is not None and report.sampled_path.outside == len(traj) - 100
    d = report.to_dict()["estimate_from_path"]
    assert d["times"] == 100 and d["outside"] == 20
    assert "evaluated at the reference's 100 times inside its span" in report.summary()
    # the same numbers as sampling the path by hand at those times
    by_hand = cs.evaluate(path.sample(traj.times[inside]), traj)
    np.testing.assert_allclose(report.ape_rotation, by_hand.ape_rotation, atol=1e-12)
    assert by_hand.sampled_path is None and "estimate_from_path" not in by_hand.to_dict()


def test_evaluate_refuses_what_is_neither(traj):
    with pytest.raises(cs.CamsmoothError, match="a Trajectory or a fitted PosePath, got ndarray"):
        cs.evaluate(np.zeros((3, 7)), traj)
    far = cs.fit(traj.replace(times=traj.times + 1000.0))
    with pytest.raises(cs.CamsmoothError, match="no reference time lies inside it"):
        cs.evaluate(far, traj)


def _short(text: str) -> None:
    assert "array(" not in text and "\n" not in text and len(text) < 400, text


def test_reports_print_their_summary(traj):
    wiggle = np.random.default_rng(0).normal(0, 0.01, traj.positions.shape)
    noisy = traj.replace(positions=traj.positions + wiggle)
    path = cs.fit(noisy, smooth="auto")
    report = cs.evaluate(path, traj, alignment="se3")
    parts = [path.report, path.report.smoothing, path.report.lift, report, report.matched, report.alignment]
    for part in parts:
        text = repr(part)
        _short(text)
        assert text.startswith(f"<{type(part).__name__}: ")
        assert str(part) == part.summary()
    assert "matched (nearest)" in repr(report.matched)
    assert repr(report.alignment).startswith("<Alignment: se3, rotation ")
    assert "APE RMSE: translation" in str(report)
    keyed = cs.fit(noisy, smooth="auto", keys="auto")
    _short(repr(keyed.report.keyframes))
    assert repr(keyed.report.keyframes).startswith("<KeyframeReport: keyframes: ")
    imported = ImportReport("name", 12, 10, tuple(f"img{i}.png" for i in range(2)), 0, 1)
    assert repr(imported) == f"<ImportReport: {'; '.join(imported.summary().splitlines())}>"


def test_pose_path_repr_names_its_curve_and_end(traj):
    c1 = repr(cs.fit(traj))
    assert c1.startswith("PosePath(curve='bezier', end='natural', positions='bessel', 120 keys")
    c2 = repr(cs.fit(traj, curve="c2", end="clamped"))
    assert c2.startswith("PosePath(curve='c2', end='clamped', positions='spline', 120 keys")
