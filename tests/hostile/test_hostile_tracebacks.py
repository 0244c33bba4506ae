"""Hostile numbers and names that used to end in a traceback, and messy messages: each is
one line on stderr and a non-zero exit with the user's files unchanged, or, where the input
is fine, a correct result."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hostile_checks import digest

from camsmooth.cli.main import main

UNIX = 1.4e9


def _tum(path: Path, times, q=(0.0, 0.0, 0.0, 1.0), scale: float = 1.0) -> Path:
    """A TUM file (xyzw quaternions) of a camera moving on a circle at ``times``."""
    rows = [" ".join(repr(float(v)) for v in (t, scale * math.cos(0.1 * i), scale * math.sin(0.1 * i),
                                               0.5, *q)) for i, t in enumerate(times)]
    path.write_text("\n".join(rows) + "\n")
    return path


def _refused(capsys, folder: Path, argv: list[str], *words: str, code: int = 1) -> str:
    """Run ``argv``; assert one line on stderr naming ``words``, exit ``code`` and ``folder``
    byte-identical; return the line."""
    before = digest(folder)
    if code == 2:  # argparse's own refusal of an option's value
        with pytest.raises(SystemExit) as exc:
            main(argv)
        got = exc.value.code
    else:
        got = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert "Traceback" not in err, err
    assert got == code and len(lines) == 1, (got, err)
    assert all(w in lines[0] for w in words), lines[0]
    assert len(lines[0]) < 400, lines[0]  # no value quoted in full
    assert digest(folder) == before
    return lines[0]


@pytest.fixture
def good(tmp_path: Path) -> Path:
    return _tum(tmp_path / "good.tum", [UNIX + 0.1 * i for i in range(30)])


def test_quaternion_components_of_1e160_normalise_instead_of_overflowing(tmp_path, capsys):
    src = _tum(tmp_path / "big.tum", [UNIX + 0.1 * i for i in range(30)], q=(0.0, 0.0, 1e160, 1e160))
    assert main(["fit", str(src), "-o", str(tmp_path / "out.tum"), "-q"]) == 0
    assert capsys.readouterr().err == ""
    row = (tmp_path / "out.tum").read_text().splitlines()[1].split()
    assert [float(v) for v in row[4:8]] == pytest.approx([0, 0, math.sqrt(0.5), math.sqrt(0.5)], abs=1e-12)


@pytest.mark.parametrize("times, options, words", [
    ([i * 1e300 for i in range(1, 6)], [], ("span", "317 years", "frame 1")),
    ([i * 1e300 for i in range(1, 6)], ["--smooth", "auto"], ("span",)),
    ([i * 1e-300 for i in range(5)], ["--smooth", "auto"], ("nanosecond",)),
    ([0.1 * i for i in range(20)] + [1e308], ["--curve", "c2"], ("span", "frame 20")),
    ([0.1 * i for i in range(20)] + [1e308], ["--end", "closed"], ("span",)),
    ([0.1 * i for i in range(20)] + [1e308], ["--smooth", "auto", "--keys", "auto"], ("span",)),
], ids=["1e300-apart", "1e300-apart-auto", "1e-300-apart-auto", "1e308-c2", "1e308-closed",
        "1e308-keys-auto"])
def test_times_a_fit_cannot_resolve_are_one_line(tmp_path, capsys, times, options, words):
    src = _tum(tmp_path / "t.tum", times)
    _refused(capsys, tmp_path, ["fit", str(src), "-o", str(tmp_path / "out.tum"), "-q", *options], *words)


def test_stamps_of_1e16_with_small_steps_smooth_and_keep_their_stamps(tmp_path, capsys):
    src = _tum(tmp_path / "e16.tum", [1e16 + 2.0 * i for i in range(30)])
    out = tmp_path / "out.tum"
    assert main(["fit", str(src), "-o", str(out), "-q", "--smooth", "auto", "--keys", "auto"]) == 0
    stamps = [float(r.split()[0]) for r in out.read_text().splitlines()[1:]]
    assert stamps == [1e16 + 2.0 * i for i in range(30)]


def test_a_nanosecond_origin_past_64_bits_is_one_line(tmp_path, capsys, good):
    main(["fit", str(good), "-o", str(tmp_path / "g.json"), "-q"])
    doc = json.loads((tmp_path / "g.json").read_text())
    doc["time_origin"] = {"nanoseconds": 10**30}
    src = tmp_path / "ns30.json"
    src.write_text(json.dumps(doc))
    _refused(capsys, tmp_path, ["fit", str(src), "-o", str(tmp_path / "o.tum")], "64 bits", "ns30.json")


def test_a_json_number_of_5000_digits_is_one_short_line(tmp_path, capsys, good):
    main(["fit", str(good), "-o", str(tmp_path / "g.json"), "-q"])
    text = (tmp_path / "g.json").read_text()
    src = tmp_path / "n5000.json"
    src.write_text(text.replace('"p": [', '"p": [' + "9" * 5000 + ", ", 1))
    _refused(capsys, tmp_path, ["fit", str(src), "-o", str(tmp_path / "o.tum")], "5000 digits", "n5000.json")


@pytest.mark.parametrize("option", [["--frames", "1" * 30], ["--keys", "every:1e20"],
                                    ["--fps", "9" * 400]])
def test_absurd_fit_options_are_one_line(tmp_path, capsys, good, option):
    code = 2 if option[0] == "--fps" else 1
    _refused(capsys, tmp_path, ["fit", str(good), "-o", str(tmp_path / "o.tum"), "-q", *option],
             option[0], code=code)


@pytest.mark.parametrize("option, code", [(["--seed", "-1"], 2), (["--noise-seed", "-1"], 2),
                                          (["--duration", "1e308"], 1),
                                          (["--fps", "1e9", "--duration", "1"], 1)])
def test_absurd_synth_options_are_one_line(tmp_path, capsys, option, code):
    _refused(capsys, tmp_path, ["synth", "orbit", "-o", str(tmp_path / "s"), "--points", "10", "-q", *option],
             option[0], code=code)
    assert not (tmp_path / "s").exists()


def test_positions_of_1e308_or_1e200_are_refused_before_the_alignment(tmp_path, capsys, good):
    for scale in (1e308, 1e200):
        src = _tum(tmp_path / f"far{scale:.0e}.tum", [UNIX + 0.1 * i for i in range(30)], scale=scale)
        _refused(capsys, tmp_path, ["eval", str(src), str(good)], "positions", "1e+12")


@pytest.fixture
def cv2():
    return pytest.importorskip("cv2")


@pytest.mark.parametrize("layout, words", [
    ({"tags": [{"id": 10**30, "size": 0.1}]}, ("tag id", "65535")),
    ({"grid_board": {"markers_x": 2.7, "markers_y": 2, "marker_length": 0.1, "marker_separation": 0.01}},
     ("markers_x", "2.7")),
    ({"grid_board": {"markers_x": 2, "markers_y": 2, "marker_length": 0.1}}, ("marker_separation",)),
    ({"grid_board": {"markers_x": 3, "markers_y": 2, "marker_length": 0.1, "marker_separation": 0.01,
                     "first_id": 10**20}}, ("ids 0 to",)),
], ids=["id-1e30", "markers-2.7", "no-gap", "first-id-1e20"])
def test_tag_layouts_opencv_cannot_take_are_one_line(tmp_path, capsys, cv2, layout, words):
    src = tmp_path / "layout.json"
    src.write_text(json.dumps(layout))
    _refused(capsys, tmp_path, ["synth", "tags", "-o", str(tmp_path / "s"), "--images", "--layout", str(src),
                                "--frames", "3", "--points", "10", "-q"], *words)


def test_detect_refuses_a_tag_id_of_1e20(tmp_path, capsys):
    _refused(capsys, tmp_path, ["detect", str(tmp_path), "-o", str(tmp_path / "p.tum"),
                                "--tag-id", "1" + "0" * 20, "--intrinsics", str(tmp_path / "cam.json")],
             "--tag-id", code=2)


def test_an_output_name_of_241_bytes_is_written(tmp_path, capsys, good):
    out = tmp_path / ("a" * 237 + ".tum")
    assert main(["fit", str(good), "-o", str(out), "-q"]) == 0
    assert out.read_text().count("\n") == 31
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([good.name, out.name])  # no temporary left


def test_an_output_name_that_is_not_utf8_is_written_in_every_text_format(tmp_path, capsys, good):
    for fmt in ("tum", "json", "blender"):
        out = Path(str(tmp_path / "out-") + "\udcff." + fmt)  # the bytes b"out-\xff"
        assert main(["fit", str(good), "-o", str(out), "--format", fmt, "-q"]) == 0, capsys.readouterr().err
        assert out.stat().st_size > 0


def test_a_newline_in_a_file_name_is_escaped_not_split(tmp_path, capsys):
    src = tmp_path / "bad\nname.tum"
    src.write_text("not a pose\n")
    line = _refused(capsys, tmp_path, ["fit", str(src), "-o", str(tmp_path / "o.tum")], "expected 8 values")
    assert "bad\\nname.tum" in line


def test_numbers_of_300_digits_are_shortened_in_messages(tmp_path, capsys):
    src = _tum(tmp_path / "t.tum", [float("1" + "0" * 300) * i for i in range(1, 5)])
    main(["fit", str(src), "-o", str(tmp_path / "o.tum")])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "0" * 30 not in err, err
