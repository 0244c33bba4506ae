"""One vocabulary on the command line: a shared option is defined once (cli/common.py) and
means the same in every subcommand; old spellings still parse, hidden; a mistake on the
command line is one line and a hint."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from camsmooth.cli.common import HIDDEN_ALIAS, SHARED, size_of
from camsmooth.cli.main import build_parser, main

# every spelling of a shared option, and the shared option it belongs to
SPELLINGS = {"--size": "--size", "--resolution": "--size", "--width": "--size", "--height": "--size",
             "--fps": "--fps", "--input-fps": "--input-fps", "-q": "--quiet", "--quiet": "--quiet",
             "--no-progress": "--no-progress", "--workers": "--workers"}
WITH_PROGRESS = ("fit", "detect", "synth", "preview", "report", "demo")


def _commands() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {name: p for name, p in sub.choices.items() if name != "completion"}


def test_every_shared_spelling_comes_from_its_one_definition():
    for name, parser in _commands().items():
        for action in parser._actions:
            for flag in action.option_strings:
                if flag in SPELLINGS:
                    # detect's old --fps is its input rate: an alias of --input-fps
                    want = "--input-fps" if (name, flag) == ("detect", "--fps") else SPELLINGS[flag]
                    assert getattr(action, SHARED, None) == want, (name, flag)


def test_every_command_has_the_shared_options():
    for name, parser in _commands().items():
        shown = {o for a in parser._actions if a.help != argparse.SUPPRESS for o in a.option_strings}
        assert {"-q", "--quiet"} <= shown, name
        assert ("--no-progress" in shown) == (name in WITH_PROGRESS), name
        for a in parser._actions:
            if "--workers" in a.option_strings:
                assert a.default == "auto" and a.metavar == "N|auto", name
            if "--size" in a.option_strings:
                assert a.metavar == "WxH", name
    assert not any("--width" in a.option_strings and a.help != argparse.SUPPRESS
                   for p in _commands().values() for a in p._actions)


def test_old_spellings_parse_into_the_new_options():
    parser = build_parser()
    fit = parser.parse_args(["fit", "in.tum", "-o", "out.json", "--resolution", "640x480"])
    assert fit.size == (640, 480)
    detect = parser.parse_args(["detect", "imgs", "-o", "p.tum", "--intrinsics", "k.yaml", "--tag-id", "0",
                                "--fps", "12"])
    assert detect.input_fps == 12.0
    assert parser.parse_args(["detect", "imgs", "-o", "p.tum", "--intrinsics", "k.yaml", "--tag-id", "0"]
                             ).input_fps is None
    synth = parser.parse_args(["synth", "orbit", "-o", "d", "--width", "640"])
    assert size_of(synth) == (640, 720)
    assert size_of(parser.parse_args(["synth", "orbit", "-o", "d", "--size", "800x600", "--height", "400"])) \
        == (800, 400)


def test_hidden_aliases_stay_out_of_help(capsys):
    for parser in _commands().values():
        text = parser.format_help()
        for a in parser._actions:
            if hasattr(a, HIDDEN_ALIAS):
                assert all(f"{flag} " not in text and f"{flag}," not in text for flag in a.option_strings)
    with pytest.raises(SystemExit):
        main(["fit", "--help"])
    out = capsys.readouterr().out
    assert "--size WxH" in out and "--resolution" not in out


def _duplicated_tum(path):
    rows = [f"{t:.2f} {np.sin(t):.6f} {t:.6f} 0 0 0 0 1" for t in np.arange(0, 3, 0.1)]
    rows.insert(5, rows[5])  # a repeated stamp: one warning
    path.write_text("\n".join(rows) + "\n")
    return path


def test_quiet_silences_warnings_and_summaries(tmp_path, capsys):
    src = _duplicated_tum(tmp_path / "dup.tum")
    assert main(["fit", str(src), "-o", str(tmp_path / "a.tum")]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "wrote" in err
    assert main(["fit", str(src), "-o", str(tmp_path / "b.tum"), "-q"]) == 0
    assert capsys.readouterr() == ("", "")
    # eval: -q prints nothing, -q --json only the JSON asked for
    ref = tmp_path / "a.tum"
    assert main(["eval", str(src), "--reference", str(ref), "-q"]) == 0
    assert capsys.readouterr() == ("", "")
    assert main(["eval", str(src), "--reference", str(ref), "-q", "--json"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and json.loads(out)["matched"] > 0


def test_synth_quiet_prints_nothing(tmp_path, capsys):
    assert main(["synth", "orbit", "-o", str(tmp_path / "s"), "--frames", "20", "--no-colmap", "-q",
                 "--points", "100"]) == 0
    assert capsys.readouterr() == ("", "")
    assert (tmp_path / "s" / "gt.tum").is_file()


# A mistake per kind for each subcommand: a bad value, an unknown option, a missing argument.
REQUIRED = {
    "fit": ["in.tum", "-o", "out.tum"],
    "detect": ["imgs", "-o", "p.tum", "--intrinsics", "k.yaml", "--tag-id", "0"],
    "synth": ["orbit", "-o", "d"],
    "eval": ["est.tum", "--reference", "gt.tum"],
    "preview": ["p.tum", "-o", "p.png"],
    "report": ["in.tum"],
    "demo": [],
    "completion": ["bash"],
}
BAD_VALUE = {"fit": ["--fps", "x"], "detect": ["--tag-id", "-3"], "synth": ["--fps", "0"],
             "eval": ["--delta", "0"], "preview": ["--size", "3x3"], "report": ["--max-diff", "-1"],
             "demo": ["--size", "big"], "completion": None}
MISSING = {"fit": ["in.tum"], "detect": ["imgs", "-o", "p.tum"], "synth": ["orbit"], "eval": [],
           "preview": ["p.tum"], "report": [], "completion": []}


def _mistake(argv, capsys) -> str:
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize("name", sorted(REQUIRED))
def test_a_parse_error_is_one_line_and_a_hint(name, capsys):
    hint = f"; see camsmooth {name} --help\n"
    if BAD_VALUE[name] is not None:
        err = _mistake([name, *REQUIRED[name], *BAD_VALUE[name]], capsys)
        assert err.startswith(f"camsmooth {name}: error: argument ") and err.endswith(hint)
        assert f"{BAD_VALUE[name][0]}: " in err
    err = _mistake([name, *REQUIRED[name], "--no-such-option"], capsys)
    assert err == f"camsmooth {name}: error: unrecognized arguments: --no-such-option{hint}"
    if name in MISSING:
        err = _mistake([name, *MISSING[name]], capsys)
        assert err.startswith(f"camsmooth {name}: error: the following arguments are required: ")
        assert err.endswith(hint)


def test_an_unknown_command_is_one_line_and_a_hint(capsys):
    err = _mistake(["fitt"], capsys)
    assert err.startswith("camsmooth: error: argument COMMAND: invalid choice: 'fitt'")
    assert err.endswith("; see camsmooth --help\n")
