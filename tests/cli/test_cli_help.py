"""Every command's --help: each option explained, defaults shown only where there is one and
the help does not already say it, the options that matter first, and no option lost."""

from __future__ import annotations

import argparse
import re

import pytest

from camsmooth.cli.common import HIDDEN_ALIAS, HelpFormatter
from camsmooth.cli.main import build_parser

# The option names of each command before its options were grouped: scripts use them.
OPTIONS = {
    "fit": "--camera --colmap-points --colmap-text --constant-speed --curve --dataparser-transforms "
    "--duration --ease --end --exact --executor --force --format --fov --fps --frames --input-format "
    "--input-fps --keys --length-scale --level-horizon --nerfstudio-chain --ns-config --order --output "
    "--position-tangents --quiet --resolution --smooth --smooth-frame --strict --tf --time-from-name "
    "--times --tolerance --topic --tour-angle-weight --transforms --up --workers -o -q "
    "--size --no-progress",
    "detect": "--decimate --detector --diagnostics --disambiguation --executor --family --force --format "
    "--fps --intrinsics --intrinsics-out --layout --no-progress --output --refine --refine-intrinsics "
    "--reject-px --rotation-rate --sigma-px --speed --tag-id --tag-size --time-from-name --workers -o "
    "--input-fps --quiet -q",
    "synth": "--blur --drop --duration --force --fov --fps --frames --gap-length --gaps --height "
    "--image-noise --images --json --layout --max-observations --no-colmap --noise-seed --outlier-pos "
    "--outlier-rot --outliers --output --pixel-noise --planar-flip-angle --planar-flips --points "
    "--pos-noise --rot-noise --seed --sign-flips --time-jitter --width -o "
    "--size --no-progress --quiet -q",
    "eval": "--align --align_origin_umeyama --all-pairs --associate --correct_scale --delta --delta-unit "
    "--delta_unit --duplicates --force --json --keys --max-diff --max-gap --offset --output --plot "
    "--plot-mode --plot_mode --reference --strict --t_max_diff --t_offset -a -o -r -s --quiet -q",
    "preview": "--color-by --elevation --eye --force --fps --frames --frustum-every --keys --no-progress "
    "--output --point-size --points --raw --reference --sheet --size --target --time --title --up "
    "--view --workers -o --quiet -q",
    "demo": "--duration --fps --no-progress --orbit-frames --output --scene --scene-points --seed --size -o "
    "--quiet -q",
}
GROUPED = ("fit", "synth", "detect", "eval", "preview")


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _flat(text: str) -> str:
    """Help text with its line wrapping undone, so a phrase split over two lines is found."""
    return " ".join(text.split())


@pytest.fixture(scope="module")
def commands():
    return _subcommands()


def test_every_command_is_covered(commands):
    assert set(OPTIONS) <= set(commands), set(OPTIONS) - set(commands)


@pytest.mark.parametrize("name", sorted(OPTIONS))
def test_no_option_was_lost(commands, name):
    have = {o for a in commands[name]._actions for o in a.option_strings}
    assert set(OPTIONS[name].split()) <= have, set(OPTIONS[name].split()) - have


def test_no_help_shows_an_empty_default(commands):
    for name, parser in [("", build_parser()), *commands.items()]:
        text = _flat(parser.format_help())
        for bad in ("(default: None)", "default: False", "(default: )", "(default: [])"):
            assert bad not in text, f"camsmooth {name} --help: {bad}"

    # a default said twice, in words and again by the formatter: "(default 10 ...) (default: ...)"
    for name, parser in commands.items():
        formatter = parser._get_formatter()
        for a in parser._actions:
            said = formatter._get_help_string(a).lower().count("(default")
            assert said <= 1, f"camsmooth {name} {a.option_strings}: {a.help}"


def test_every_option_and_argument_is_explained(commands):
    missing = [f"{name} {'/'.join(a.option_strings) or a.dest}"
               for name, parser in commands.items() for a in parser._actions
               if not hasattr(a, HIDDEN_ALIAS)
               and (not (a.help or "").strip() or a.help == argparse.SUPPRESS)]
    assert not missing, missing


def test_hidden_aliases_are_hidden_and_name_a_shown_option(commands):
    for name, parser in commands.items():
        shown = {o for a in parser._actions if a.help != argparse.SUPPRESS for o in a.option_strings}
        text = parser.format_help()
        for a in parser._actions:
            if hasattr(a, HIDDEN_ALIAS):
                assert a.help == argparse.SUPPRESS and getattr(a, HIDDEN_ALIAS) in shown, (name, a)
                assert not any(re.search(rf"(^|[\s\[,]){re.escape(o)}\b", text) for o in a.option_strings), \
                    (name, a.option_strings)


@pytest.mark.parametrize("name", sorted(OPTIONS))
def test_every_command_uses_the_formatter(commands, name):
    assert commands[name].formatter_class is HelpFormatter


@pytest.mark.parametrize("name", GROUPED)
def test_the_options_that_matter_come_first(commands, name):
    parser = commands[name]
    groups = [g for g in parser._action_groups if g._group_actions]
    first = groups[0]
    assert first.title == "main options"
    flags = {o for a in first._group_actions for o in a.option_strings}
    assert {"-h", "-o"} <= flags
    shown = [a for a in first._group_actions if a.help != argparse.SUPPRESS]
    assert 8 <= len(shown) <= 14, [a.dest for a in shown]
    assert len(groups) >= 3, [g.title for g in groups]
    help_text = parser.format_help()
    assert help_text.index("main options:") < min(help_text.index(f"\n{g.title}:") for g in groups[1:])


def test_the_reported_options(commands):
    fit = _flat(commands["fit"].format_help())
    assert re.search(r"--smooth LEVEL\|auto [^-]*seconds", fit)
    assert re.search(r"--end \{natural,clamped,closed\} [^-]*natural \(zero acceleration; default\)", fit)
    ev = _flat(commands["eval"].format_help())
    assert re.search(r"-u \{f,m,d,r,s\}, --delta-unit \{f,m,d,r,s\}, --delta_unit \{f,m,d,r,s\} "
                     r"unit of --delta, as evo_rpe's: f frames \(the default\)", ev)
    synth = _flat(commands["synth"].format_help())
    assert "--fps F frames per second of the scene (default: 30)" in synth
    assert "--duration S length in seconds (default 10 when --frames is not given)" in synth
    assert "(default: None)" not in synth


def _help_of(**argument) -> str:
    parser = argparse.ArgumentParser(prog="t", formatter_class=HelpFormatter)
    parser.add_argument("--x", **argument)
    return _flat(parser.format_help())


def test_the_formatter_shows_real_defaults_once():
    assert _help_of(default=3.0, help="seconds").endswith("--x X seconds (default: 3)")
    assert _help_of(default=0.25, help="metres").endswith("(default: 0.25)")
    assert _help_of(default="natural", help="end").endswith("end (default: natural)")
    assert _help_of(default="50%", help="share").endswith("share (default: 50%)")
    assert _help_of(default=(960, 540), help="size").endswith("size (default: 960x540)")
    for empty in (None, "", []):
        assert _help_of(default=empty, help="a file").endswith("--x X a file")
    assert _help_of(action="store_true", help="a flag").endswith("--x a flag")
    assert _help_of(default=30.0, help="rate (default 30)").endswith("rate (default 30)")
    assert _help_of(default=1, help="workers (Default: one)").endswith("(Default: one)")


def test_the_formatter_keeps_written_paragraphs_and_wraps_the_rest():
    written = argparse.ArgumentParser(prog="t", formatter_class=HelpFormatter,
                                      description="one\n  two indented",
                                      epilog="examples:\n  t --x 1")
    text = written.format_help()
    assert "one\n  two indented" in text and "examples:\n  t --x 1" in text
    long = argparse.ArgumentParser(prog="t", formatter_class=HelpFormatter, description="word " * 60)
    assert all(len(line) <= 100 for line in long.format_help().splitlines())
