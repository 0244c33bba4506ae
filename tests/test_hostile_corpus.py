"""Every hostile input through every reading command: one line and a non-zero exit (or a
clean result), never a traceback, and nothing written."""

from __future__ import annotations

import pytest
from camsmooth_cli.main import main
from hostile_corpus import GOOD_TUM, write_corpus


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    return write_corpus(tmp_path_factory.mktemp("corpus"))


COMMANDS = {
    "fit": lambda src, out, good: ["fit", str(src), "-o", str(out / "o.tum"), "-q"],
    "fit --smooth auto": lambda src, out, good: ["fit", str(src), "-o", str(out / "o.tum"), "-q",
                                                 "--smooth", "auto"],
    "eval": lambda src, out, good: ["eval", str(src), "-r", str(good), "-o", str(out / "r.json")],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_hostile_input_is_one_line(corpus, tmp_path, capsys, command):
    good = tmp_path / "good.tum"
    good.write_text(GOOD_TUM)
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
