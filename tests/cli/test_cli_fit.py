"""The `camsmooth fit` command: outputs, options, one-line errors."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import camsmooth as cs
from camsmooth.cli.main import main
from camsmooth.geometry import quaternion as qt

SAMPLE = Path(__file__).resolve().parents[2] / "samples" / "handheld.tum"


def run(*args, capsys=None):
    code = main([str(a) for a in args])
    return code


def test_fit_frames_and_constant_speed(tmp_path, capsys):
    out = tmp_path / "smooth.tum"
    assert run("fit", SAMPLE, "-o", out, "--frames", 200, "--constant-speed", "position") == 0
    traj = cs.read(out)
    src = cs.read(SAMPLE)
    assert len(traj) == 200
    assert traj.times[0] == src.times[0] and abs(traj.times[-1] - src.times[-1]) < 1e-9
    # the path passes through the first and last input poses
    assert float(qt.angle(traj.quaternions[[0, -1]], src.quaternions[[0, -1]]).max()) < 1e-9
    err = capsys.readouterr().err
    assert "wrote 200 frames" in err


def test_fit_defaults_to_input_times_and_json_output(tmp_path):
    out = tmp_path / "p.json"
    assert run("fit", SAMPLE, "-o", out, "-q") == 0
    traj, src = cs.read(out), cs.read(SAMPLE)
    np.testing.assert_array_equal(traj.times, src.times)
    assert float(qt.angle(traj.quaternions, src.quaternions).max()) < 1e-9
    np.testing.assert_allclose(traj.positions, src.positions, atol=1e-9)


def test_fit_closed_and_clamped(tmp_path):
    out = tmp_path / "loop.tum"
    assert run("fit", SAMPLE, "-o", out, "--end", "closed", "--fps", 30, "-q") == 0
    loop = cs.read(out)
    assert abs(loop.times[-1] - loop.times[0] - 8.0) < 1e-9  # one extra step closes the loop
    out2 = tmp_path / "rest.tum"
    assert run("fit", SAMPLE, "-o", out2, "--end", "clamped", "--duration", 4, "--fps", 25, "-q") == 0
    rest = cs.read(out2)
    assert rest.times[0] == 0.0 and abs(rest.times[-1] - 4.0) < 1e-9


@pytest.mark.parametrize(
    "args, message",
    [
        (["fit", "missing.tum", "-o", "x.tum"], "missing.tum: no such file"),
        (["fit", str(SAMPLE), "-o", "/nonexistent-dir/x.tum"], "does not exist"),
        (["fit", str(SAMPLE), "-o", "x.tum", "--duration", "3"], "--duration needs --fps or --frames"),
        (["fit", str(SAMPLE), "-o", "x.tum", "--smooth", "lots"], "--smooth"),
        (["fit", str(SAMPLE), "-o", "x.xyz"], "output format"),
    ],
)
def test_user_errors_are_one_line(tmp_path, capsys, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    assert run(*args) != 0
    err = capsys.readouterr().err.strip()
    assert message in err and "Traceback" not in err and len(err.splitlines()) == 1
    assert not list(tmp_path.iterdir())  # nothing half-written


def test_bad_tum_reports_file_and_line(tmp_path, capsys):
    bad = tmp_path / "bad.tum"
    bad.write_text("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0\n")
    assert run("fit", bad, "-o", tmp_path / "o.tum") == 1
    assert "bad.tum:2: expected 8 values" in capsys.readouterr().err


def test_one_pose_is_a_clear_error(tmp_path, capsys):
    one = tmp_path / "one.tum"
    one.write_text("0 0 0 0 0 0 0 1\n")
    assert run("fit", one, "-o", tmp_path / "o.tum") == 1
    assert "at least 2 poses" in capsys.readouterr().err


def test_help_and_console_script():
    done = subprocess.run(
        [sys.executable, "-m", "camsmooth", "fit", "--help"], capture_output=True, text=True
    )
    assert done.returncode == 0 and "--constant-speed" in done.stdout and "--end" in done.stdout
    done = subprocess.run([sys.executable, "-m", "camsmooth", "--help"], capture_output=True, text=True)
    assert done.returncode == 0 and "world_from_cam" in done.stdout


def test_fit_smooth_auto_reports_levels_outliers_and_keyframes(tmp_path, capsys):
    out = tmp_path / "clean.tum"
    assert run("fit", SAMPLE, "-o", out, "--smooth", "auto", "--keys", "auto", "--tolerance", "0.3,0.01") == 0
    err = capsys.readouterr().err
    assert "smoothing (cross-validation)" in err and "keyframes:" in err
    src, clean = cs.read(SAMPLE), cs.read(out)
    np.testing.assert_array_equal(clean.times, src.times)
    # smoothing moves the poses a little (the sample's noise is 0.7 deg, 1 cm), never far
    assert 0.0 < float(np.degrees(qt.angle(clean.quaternions, src.quaternions)).mean()) < 2.0
    c2 = tmp_path / "c2.tum"
    assert run("fit", SAMPLE, "-o", c2, "--smooth", "0.5", "--smooth-frame", "camera", "-q") == 0
    assert run("fit", SAMPLE, "-o", tmp_path / "c3.tum", "--smooth-frame", "camera") == 1
    assert "--smooth-frame applies with --smooth" in capsys.readouterr().err


def test_fit_curve_c2_writes_the_c2_path(tmp_path):
    """--curve c2 samples the C2 curve (continuous angular acceleration at the keys), not
    Shoemake's; the default stays Shoemake's."""
    from camsmooth.curves.c2 import C2SphericalBezier

    out, out_c1 = tmp_path / "c2.tum", tmp_path / "c1.tum"
    assert run("fit", SAMPLE, "-o", out, "--fps", 50, "--curve", "c2", "-q") == 0
    assert run("fit", SAMPLE, "-o", out_c1, "--fps", 50, "-q") == 0
    got, c1 = cs.read(out), cs.read(out_c1)
    src = cs.read(SAMPLE)
    path = cs.fit(src, curve="c2")
    assert isinstance(path.orientation_curve, C2SphericalBezier)
    want = path.sample(got.times, exact=True)
    assert float(qt.angle(got.quaternions, want.quaternions).max()) < 1e-8  # TUM keeps ~9 digits
    np.testing.assert_allclose(got.positions, want.positions, atol=1e-6)
    assert float(qt.angle(got.quaternions, c1.quaternions).max()) > 1e-6  # a different curve
    # the exact angular acceleration is continuous through interior keys
    curve = path.orientation_curve
    k = curve.times[2:-2]
    jump = curve.angular_acceleration(k - 1e-9) - curve.angular_acceleration(k)
    assert np.abs(jump).max() < 1e-5 * np.abs(curve.angular_acceleration(k)).max()
