"""Every hostile input through every reading command: one line and a non-zero exit (or a
clean result), never a traceback, and nothing written."""

from __future__ import annotations

import json
import zlib
from pathlib import Path

import pytest
from hostile_corpus import GOOD_TUM, write_corpus

from camsmooth.cli.main import main


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    return write_corpus(tmp_path_factory.mktemp("corpus"))


def _png(path: Path, width: int = 64, height: int = 48) -> None:
    """A small grey PNG, written by hand so the test needs no image library."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return len(data).to_bytes(4, "big") + kind + data + zlib.crc32(kind + data).to_bytes(4, "big")

    rows = b"".join(b"\0" + bytes([128]) * width for _ in range(height))
    header = width.to_bytes(4, "big") + height.to_bytes(4, "big") + bytes([8, 0, 0, 0, 0])
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows))
                     + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """Good companions for the hostile file: a trajectory, an image folder, intrinsics."""
    folder = tmp_path_factory.mktemp("good")
    (folder / "good.tum").write_text(GOOD_TUM)
    (folder / "images").mkdir()
    for i in range(2):
        _png(folder / "images" / f"frame_{i:03d}.png")
    (folder / "cam.json").write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0,
                                                 "width": 64, "height": 48}))
    return folder


DETECT = ["--tag-size", "0.1", "--no-progress"]
COMMANDS = {
    "fit": lambda src, out, good: ["fit", str(src), "-o", str(out / "o.tum"), "-q"],
    "fit --smooth auto": lambda src, out, good: ["fit", str(src), "-o", str(out / "o.tum"), "-q",
                                                 "--smooth", "auto"],
    "eval": lambda src, out, good: ["eval", str(src), "-r", str(good / "good.tum"),
                                    "-o", str(out / "r.json")],
    "preview": lambda src, out, good: ["preview", str(src), "-o", str(out / "p.png"), "--no-progress",
                                       "--size", "64x48"],
    "preview --points": lambda src, out, good: ["preview", str(good / "good.tum"), "-o", str(out / "p.png"),
                                                "--points", str(src), "--no-progress", "--size", "64x48"],
    "detect (the input)": lambda src, out, good: ["detect", str(src), "-o", str(out / "p.tum"),
                                                  "--tag-id", "0", "--intrinsics", str(good / "cam.json"),
                                                  *DETECT],
    "detect --intrinsics": lambda src, out, good: ["detect", str(good / "images"), "-o", str(out / "p.tum"),
                                                   "--tag-id", "0", "--intrinsics", str(src), *DETECT],
    "detect --layout": lambda src, out, good: ["detect", str(good / "images"), "-o", str(out / "p.tum"),
                                               "--layout", str(src), "--intrinsics", str(good / "cam.json"),
                                               *DETECT],
    "synth --layout": lambda src, out, good: ["synth", "tags", "-o", str(out / "scene"), "--images",
                                              "--layout", str(src), "--frames", "3", "--points", "50"],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_hostile_input_is_one_line(corpus, good, tmp_path, capsys, command):
    for name, src in corpus.items():
        out = tmp_path / ("out-" + name.replace(".", "-"))
        out.mkdir()
        code = main(COMMANDS[command](src, out, good))
        err = capsys.readouterr().err
        assert "Traceback" not in err, (name, err)
        if code != 0:
            lines = [ln for ln in err.strip().splitlines() if "warning" not in ln]
            assert code == 1 and len(lines) == 1, (name, code, err)
            assert name.split(".")[0].split("_")[0] in err or src.name in err or "error" in err, (name, err)
            assert list(out.iterdir()) == [], (name, "wrote something on a failure")
