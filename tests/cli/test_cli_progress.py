"""Long work shows its progress where stderr is no terminal (a pipe, a CI log): one line every
few seconds, and nothing for work that ends sooner."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys

import pytest

from camsmooth.parallel import PROGRESS_INTERVAL_ENV, ProgressReport, progress_interval

LINE = re.compile(r"^observations: (\d+)/(\d+) frames \((\d+)%\), (\d+\.\d) s(, about \d+\.\d s left)?$")


class Clock:
    """A clock the test moves by hand (seconds)."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _run(steps: list[tuple[float, int]], total: int = 120, interval: float = 5.0) -> list[str]:
    """The lines printed while advancing by ``n`` at each ``(time, n)``."""
    clock, out = Clock(), io.StringIO()
    with ProgressReport("synth", total, unit="frames", interval=interval, stream=out, clock=clock) as p:
        for t, n in steps:
            clock.now = 100.0 + t
            p.advance(n)
    return out.getvalue().splitlines()


def test_a_line_every_interval_with_the_share_done_and_the_time_left():
    lines = _run([(1.0, 10), (2.0, 10), (5.5, 20), (7.0, 20), (11.0, 20), (12.0, 40)])
    # 40 of 120 at 5.5 s: a third done, two thirds left at the same pace: 11 s
    assert lines == ["synth: 40/120 frames (33%), 5.5 s, about 11 s left",
                     "synth: 80/120 frames (66%), 11 s, about 5.5 s left",
                     "synth: 120/120 frames (100%), 12 s"]


def test_work_shorter_than_the_interval_prints_nothing():
    assert _run([(0.5, 60), (4.9, 60)]) == []


def test_unknown_totals_count_up():
    clock, out = Clock(), io.StringIO()
    with ProgressReport("fitting", None, unit="trajectories", interval=2, stream=out, clock=clock) as p:
        clock.now += 75
        p.advance(3)
    assert out.getvalue().splitlines() == ["fitting: 3 trajectories, 1 min 15 s"] * 2


def test_disabled_and_terminal_reports_print_no_lines():
    clock, out = Clock(), io.StringIO()
    with ProgressReport("synth", 10, enabled=False, interval=1, stream=out, clock=clock) as p:
        clock.now += 50
        p.advance(10)
    assert out.getvalue() == ""

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Terminal()
    with ProgressReport("synth", 10, interval=1, stream=tty, clock=clock) as p:
        p.advance(5)  # within the bar's delay: nothing drawn yet
        assert tty.getvalue() == ""
    assert "synth: " not in tty.getvalue()


@pytest.mark.parametrize(("value", "seconds"), [("", 5.0), ("0.5", 0.5), ("0", None), ("soon", 5.0),
                                                ("-1", 5.0), ("nan", 5.0)])
def test_the_interval_comes_from_the_environment(monkeypatch, value, seconds):
    monkeypatch.setenv(PROGRESS_INTERVAL_ENV, value)
    assert progress_interval() == seconds


def _synth(tmp_path, *extra: str, interval: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in (PROGRESS_INTERVAL_ENV, "FORCE_COLOR")}
    if interval is not None:
        env[PROGRESS_INTERVAL_ENV] = interval
    return subprocess.run([sys.executable, "-m", "camsmooth", "synth", "orbit", "-o",
                           str(tmp_path / "scene"), *extra], capture_output=True, text=True, env=env,
                          timeout=120)


def test_a_piped_synth_prints_progress_lines(tmp_path):
    done = _synth(tmp_path, "--frames", "320", "--points", "1000", interval="0.001")
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("observations:")]
    assert len(lines) >= 2, done.stderr
    counts = []
    for line in lines:
        m = LINE.match(line)
        assert m, line
        n, total, percent = int(m[1]), int(m[2]), int(m[3])
        assert total == 320 and percent == 100 * n // 320
        assert (m[5] is None) == (n == 320), line
        counts.append(n)
    assert counts == sorted(counts) and counts[-1] == 320
    assert all(n % 64 == 0 or n == 320 for n in counts)  # the observations go 64 frames at a time


def test_a_short_piped_run_does_not_spam(tmp_path):
    done = _synth(tmp_path, "--frames", "30", "--points", "500", interval=None)
    assert done.returncode == 0, done.stderr
    assert done.stderr == "", done.stderr
    quiet = _synth(tmp_path, "--frames", "320", "--points", "1000", "--no-progress", interval="0.001")
    assert quiet.returncode == 0 and "observations" not in quiet.stderr, quiet.stderr
