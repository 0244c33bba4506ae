"""The command line starts light: ``--help`` of every command loads neither numpy nor the
readers, and the names it lists are the library's."""

from __future__ import annotations

import subprocess
import sys

import pytest

COMMANDS = ["", "fit", "detect", "synth", "eval", "preview", "demo"]
PROBE = """
import sys
from camsmooth.cli.main import main
try:
    main({args!r})
except SystemExit:
    pass
heavy = sorted(m for m in sys.modules if m.split(".")[0] in ("numpy", "scipy", "cv2", "open3d", "pycolmap"))
print("HEAVY", heavy)
"""


@pytest.mark.parametrize("command", COMMANDS)
def test_help_loads_no_numpy(command):
    args = [command, "--help"] if command else ["--help"]
    done = subprocess.run([sys.executable, "-c", PROBE.format(args=args)], capture_output=True, text=True,
                          timeout=60)
    assert "usage: camsmooth" in done.stdout, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "HEAVY []", done.stdout[-500:]


def test_every_scene_the_command_line_offers_is_registered():
    from camsmooth.synth import SCENES
    from camsmooth.vocabulary import SCENE_NAMES

    assert tuple(sorted(SCENES)) == SCENE_NAMES  # the registry is filled by the scene modules


def test_the_package_loads_its_api_on_first_use():
    probe = ("import sys, camsmooth; assert 'numpy' not in sys.modules; "
             "from camsmooth import fit, lift, read, Trajectory; "
             "assert callable(camsmooth.lift) and camsmooth.lift is lift; print(fit.__module__)")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == "camsmooth.fitting.interpolate", done.stderr
