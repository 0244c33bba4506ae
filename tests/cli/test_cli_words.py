"""What the command line says and writes: the same frames in every format, nothing done
without a word, counted words that agree with their number, and --help examples that parse."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import numpy as np
import pytest

import camsmooth as cs
from camsmooth.cli.main import SUBCOMMANDS, build_parser, main
from camsmooth.geometry import quaternion as qt
from camsmooth.io.kitti import format_kitti
from camsmooth.wording import count, plural

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "samples" / "handheld.tum"
MODEL = REPO / "samples" / "colmap-splatam" / "sparse" / "0"
CAMERA = ["--fov", "60", "--size", "640x480"]  # a TUM input has no intrinsics for the viewers


def _fit(*args: object) -> int:
    return main(["fit", *(str(a) for a in args)])


def _lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.strip()]


# -- 1. one rule for the frames -------------------------------------------------------------

@pytest.mark.parametrize("end", ["natural", "closed"])
def test_duration_and_fps_give_the_same_frames_in_every_format(tmp_path, end):
    """--duration 10 --fps 30: frames at 0, 1/30, ..., 10 s, both ends included (301) in
    TUM, JSON, EuRoC, KITTI and transforms.json; camera_path.json plays the same frames at
    i/30 s (a closed path's loop leaves out the end, its first pose again: 300)."""
    when = ["--duration", "10", "--fps", "30", "--end", end, "-q"]
    outs = {"tum": tmp_path / "a.tum", "json": tmp_path / "a.json", "euroc": tmp_path / "a.csv"}
    for out in outs.values():
        assert _fit(SAMPLE, "-o", out, *when) == 0
    assert _fit(SAMPLE, "-o", tmp_path / "k.txt", "--format", "kitti", *when) == 0
    assert _fit(SAMPLE, "-o", tmp_path / "transforms.json", *when, *CAMERA) == 0
    assert _fit(SAMPLE, "-o", tmp_path / "camera_path.json", *when, *CAMERA) == 0

    expected = np.arange(301) / 30.0  # written out here, not taken from the code under test
    tum = cs.read(outs["tum"])
    for out in outs.values():
        traj = cs.read(out)
        np.testing.assert_allclose(traj.times, expected, rtol=0, atol=1e-9)
        np.testing.assert_allclose(traj.positions, tum.positions, rtol=0, atol=1e-9)
    assert len((tmp_path / "k.txt").read_text().splitlines()) == 301
    assert len(json.loads((tmp_path / "transforms.json").read_text())["frames"]) == 301
    d = json.loads((tmp_path / "camera_path.json").read_text())
    n = 300 if end == "closed" else 301
    assert (len(d["camera_path"]), d["fps"]) == (n, 30.0)
    played = np.arange(n) * d["seconds"] / n  # ns-render shows frame i at i * seconds / N
    np.testing.assert_allclose(played, expected[:n], rtol=0, atol=1e-9)
    if end == "closed":  # the dropped frame is the repeat: the TUM output ends where it began
        assert float(qt.angle(tum.quaternions[-1], tum.quaternions[0])) < 1e-9
        np.testing.assert_allclose(tum.positions[-1], tum.positions[0], atol=1e-9)


def test_the_frame_rule_is_in_fit_help(capsys):
    with pytest.raises(SystemExit):
        main(["fit", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--duration 10 --fps 30 is 301 frames" in text
    assert "up to and including the end" in text


# -- 2. nothing silent ----------------------------------------------------------------------

@pytest.fixture
def kitti_poses(tmp_path) -> Path:
    path = tmp_path / "00.txt"
    path.write_text(format_kitti(cs.read(SAMPLE)), encoding="utf-8")
    return path


def test_kitti_to_txt_says_it_writes_tum_and_that_it_assumed_10_hz(tmp_path, kitti_poses, capsys):
    assert _fit(kitti_poses, "-o", tmp_path / "out.txt") == 0
    err = _lines(capsys.readouterr().err)
    said = [line for line in err if "written as TUM" in line]
    assert said == [f"camsmooth: warning: {tmp_path / 'out.txt'} is written as TUM (its name says so); "
                    "give --format kitti to keep KITTI poses"]
    hz = [line for line in err if "10 Hz" in line]
    assert len(hz) == 1 and "--times" in hz[0] and "--input-fps" in hz[0], hz
    assert cs.read(tmp_path / "out.txt").metadata["format"] == "tum"


def test_kitti_with_its_format_or_its_times_says_nothing_of_either(tmp_path, kitti_poses, capsys):
    times = tmp_path / "times.txt"
    times.write_text("".join(f"{i / 15:.6f}\n" for i in range(len(cs.read(SAMPLE)))), encoding="utf-8")
    assert _fit(kitti_poses, "--times", times, "-o", tmp_path / "out.txt", "--format", "kitti") == 0
    err = capsys.readouterr().err
    assert "written as" not in err and "Hz" not in err and "warning" not in err


def test_noise_of_an_unscaled_sfm_model_is_in_its_own_units(tmp_path, capsys):
    assert _fit(MODEL, "-o", tmp_path / "m.tum", "--smooth", "auto") == 0
    noise = [line for line in _lines(capsys.readouterr().err) if "residual noise" in line]
    assert len(noise) == 1 and "model units per axis" in noise[0] and " cm " not in noise[0], noise
    assert _fit(SAMPLE, "-o", tmp_path / "h.tum", "--smooth", "auto") == 0
    noise = [line for line in _lines(capsys.readouterr().err) if "residual noise" in line]
    assert len(noise) == 1 and " cm per axis" in noise[0], noise


# -- 4. counted words -----------------------------------------------------------------------

@pytest.mark.parametrize("n, word, text", [
    (1, "frame", "1 frame"), (2, "frame", "2 frames"), (0, "key", "0 keys"),
    (3, "trajectory", "3 trajectories"), (2, "more stretch", "2 more stretches"),
    (1, "more line", "1 more line"), (2, "process", "2 processes"), (2, "day", "2 days"),
    (1.5, "frame", "1.5 frames"), (2, "tag observation", "2 tag observations"),
    (np.int64(1_000_000), "pose", "1000000 poses"),
])
def test_count_agrees_with_its_number(n, word, text):
    assert count(n, word) == text
    assert plural(word, 1) == word


def test_fit_summary_counts_one_frame_and_names_the_speed(tmp_path, capsys):
    assert _fit(SAMPLE, "-o", tmp_path / "one.tum", "--frames", "1") == 0
    assert _lines(capsys.readouterr().err)[-1] == f"wrote 1 frame to {tmp_path / 'one.tum'}"
    assert _fit(SAMPLE, "-o", tmp_path / "c.tum", "--frames", "50", "--constant-speed") == 0
    last = _lines(capsys.readouterr().err)[-1]
    assert last == f"wrote 50 frames, constant speed (rotation and position) to {tmp_path / 'c.tum'}"
    assert _fit(SAMPLE, "-o", tmp_path / "r.tum", "--frames", "50", "--constant-speed", "rotation") == 0
    assert ", constant rotation speed to" in _lines(capsys.readouterr().err)[-1]


def test_no_message_counts_one_thing_in_the_plural(tmp_path, capsys):
    """Every line fit prints for a two-pose input agrees with its numbers."""
    two = tmp_path / "two.tum"
    two.write_text("0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n", encoding="utf-8")
    assert _fit(two, "-o", tmp_path / "out.tum", "--frames", "1") == 0
    err = capsys.readouterr().err
    assert "read 2 poses" in err and "path: 2 keys" in err and "0 quaternion signs corrected" in err
    for wrong in ("1 frames", "1 poses", "1 keys", "1 quaternion signs"):
        assert wrong not in err, err


# -- 5. --help examples that parse ----------------------------------------------------------

def _examples(parser) -> list[list[str]]:
    """The example command lines of a subcommand's --help epilog, as argv lists."""
    lines = (parser.epilog or "").splitlines()
    return [shlex.split(line)[1:] for line in lines if line.strip().startswith("camsmooth ")]


def _subparsers(parser):
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return action.choices


@pytest.mark.parametrize("module", SUBCOMMANDS, ids=lambda m: m.__name__.rsplit("cmd_", 1)[-1])
def test_every_subcommand_ends_its_help_with_examples_that_parse(module):
    parser = build_parser()
    name = module.__name__.rsplit("cmd_", 1)[-1]
    sub = _subparsers(parser)[name]
    examples = _examples(sub)
    assert len(examples) >= 2, f"camsmooth {name} --help shows {count(len(examples), 'example')}"
    assert sub.epilog.lstrip().startswith("examples:")
    for argv in examples:
        assert argv[0] == name, argv
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # a parse error: the example has rotted
            pytest.fail(f"camsmooth {shlex.join(argv)} does not parse (exit {exc.code})")
        assert args.command == name and callable(args.func)
