"""The duplicate-stamp warning says what was used: eval counts every row by default (as evo
does), the first with --duplicates first or an interpolating association; fit keeps the first."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from camsmooth.cli.main import main


def _tum(path: Path, stamps: list[str], seed: int) -> Path:
    rng = np.random.default_rng(seed)
    lines = []
    for k, s in enumerate(stamps):
        p = [0.1 * k, 0.05 * k, 0.0] + rng.normal(scale=0.01, size=3)
        lines.append(f"{s} {p[0]:.6f} {p[1]:.6f} {p[2]:.6f} 0 0 0 1")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def files(tmp_path):
    stamps = [f"1311868164.{k:03d}0" for k in range(0, 600, 30)]
    gt = _tum(tmp_path / "gt.txt", stamps[:5] + [stamps[4]] + stamps[5:], 1)  # line 6 repeats line 5
    est = _tum(tmp_path / "est.txt", stamps, 2)
    return gt, est


@pytest.mark.parametrize("extra,used", [
    ([], "counted every row, as evo does (--duplicates first uses the first only)"),
    (["--duplicates", "first"], "used the first (--duplicates first)"),
    (["--associate", "interpolate"], "used the first (--associate interpolate takes one pose a stamp)"),
])
def test_eval_says_what_it_used(files, capsys, extra, used):
    gt, est = files
    assert main(["eval", str(gt), str(est), "--json", *extra]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"camsmooth: warning: {gt}:6: duplicate timestamp 1311868164.12, the same as line 5: "
                   f"{used}"]


def test_fit_keeps_the_first_and_eval_on_a_mistake_says_so_too(files, tmp_path, capsys):
    gt, est = files
    assert main(["fit", str(gt), "-o", str(tmp_path / "out.tum")]) == 0
    err = capsys.readouterr().err
    assert f"{gt}:6: duplicate timestamp 1311868164.12, the same as line 5: kept the first" in err
    # the evaluation stops (no overlap): the rows were not counted, and the warning says the reader's
    assert main(["eval", str(gt), str(est), "--offset", "100"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].endswith("the same as line 5: kept the first") and "no time overlap" in err[1], err
    assert main(["eval", str(gt), str(est), "-q", "--json"]) == 0
    assert capsys.readouterr().err == ""  # -q silences the held warning too
