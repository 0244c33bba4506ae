"""Outputs under real faults, in real processes: files the user made are never replaced
without --force, a killed run's leftovers are cleaned up, SIGTERM during a large write, two
writers at once, and a disk that is really full (a small tmpfs, and a file-size limit)."""

from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hostile_checks import dead_pid, digest

import camsmooth as cs
from camsmooth.cli.main import main
from camsmooth.io.atomic import MARKER
from camsmooth.io.ownership import note_partial

SAMPLE_MODEL = Path(__file__).resolve().parents[2] / "samples" / "colmap-splatam" / "sparse" / "0"
SAMPLE_TUM = Path(__file__).resolve().parents[2] / "samples" / "handheld.tum"
CLI = [sys.executable, "-m", "camsmooth"]


def _one_line_error(capsys, text: str) -> None:
    err = capsys.readouterr().err.strip()
    assert text in err, err
    assert "Traceback" not in err and "\n" not in err, err


@pytest.mark.parametrize("command", [
    lambda out: ["fit", str(SAMPLE_TUM), "-o", str(out), "-q"],
    lambda out: ["eval", str(SAMPLE_TUM), "-r", str(SAMPLE_TUM), "-o", str(out)],
    lambda out: ["eval", str(SAMPLE_TUM), "-r", str(SAMPLE_TUM), "--plot", str(out.with_suffix(".png"))],
    lambda out: ["detect", str(out.parent), "-o", str(out), "--tag-id", "0", "--tag-size", "0.1",
                 "--intrinsics", str(out.parent / "cam.yaml")],
], ids=["fit", "eval -o", "eval --plot", "detect"])
def test_a_file_of_the_users_is_replaced_only_with_force(tmp_path, capsys, command):
    out = tmp_path / "mine.tum"
    for target in (out, out.with_suffix(".png")):
        target.write_text("the user's own work\n")
    before = digest(tmp_path)
    assert main(command(out)) == 1
    _one_line_error(capsys, "camsmooth did not write it")
    assert digest(tmp_path) == before


def test_camsmooth_replaces_its_own_files_until_the_user_changes_them(tmp_path, capsys):
    out = tmp_path / "path.tum"
    run = ["fit", str(SAMPLE_TUM), "-o", str(out), "-q"]
    assert main([*run, "--frames", "10"]) == 0
    assert main([*run, "--frames", "12"]) == 0  # its own output: replaced freely
    assert len(cs.read(out)) == 12
    moved = tmp_path / "renamed.tum"
    out.rename(moved)  # still the file camsmooth wrote
    assert main(["fit", str(SAMPLE_TUM), "-o", str(moved), "-q", "--frames", "14"]) == 0
    with moved.open("a") as f:
        f.write("# my note\n")  # now it holds the user's work too
    assert main(["fit", str(SAMPLE_TUM), "-o", str(moved), "-q"]) == 1
    _one_line_error(capsys, "camsmooth did not write it (or it changed since)")
    assert moved.read_text().endswith("# my note\n")
    assert main(["fit", str(SAMPLE_TUM), "-o", str(moved), "-q", "--force", "--frames", "9"]) == 0
    assert len(cs.read(moved)) == 9
    empty = tmp_path / "empty.tum"
    empty.touch()  # nothing in it to lose
    assert main(["fit", str(SAMPLE_TUM), "-o", str(empty), "-q"]) == 0
    folder = tmp_path / "model"
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(folder), "-q", "--frames", "5"]) == 0
    (folder / "extra.tum").write_text("made inside camsmooth's own folder\n")  # still the user's
    assert main(["fit", str(SAMPLE_TUM), "-o", str(folder / "extra.tum"), "-q"]) == 1
    _one_line_error(capsys, "camsmooth did not write it")
    assert main(["fit", str(SAMPLE_TUM), "-o", str(folder / "extra.tum"), "-q", "--force"]) == 0
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(folder), "-q", "--frames", "6"]) == 0  # all its own


def test_a_killed_runs_temporaries_are_removed_and_a_moved_aside_output_put_back(tmp_path, capsys):
    """What a run killed outright leaves: its temporaries, noted in flight under its process id
    (a file that merely has such a name is the user's: tests/hostile/test_ownership_per_file.py)."""
    dead = dead_pid()
    out = tmp_path / "path.tum"
    stale = tmp_path / f".path.tum.camsmooth-{dead}-x1y2z3.tum"
    stale.write_text("half a file from a run that was killed\n")
    note_partial(stale, dead)
    alive = tmp_path / f".path.tum.camsmooth-{os.getpid()}-inflight.tum"  # a live run's: kept
    alive.write_text("being written\n")
    note_partial(alive)
    assert main(["fit", str(SAMPLE_TUM), "-o", str(out)]) == 0  # not -q: it says what it removed
    err = capsys.readouterr().err
    assert "removed .path.tum.camsmooth-" in err and "partial output left by an interrupted run" in err
    assert not stale.exists() and alive.exists()
    alive.unlink()
    # killed between moving the old model aside and moving the new one in: the old one returns
    model = tmp_path / "model"
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(model), "-q", "--frames", "7"]) == 0
    aside = tmp_path / f".model.camsmooth-{dead}-old-abc"
    aside.mkdir()
    note_partial(aside, dead)
    model.rename(aside / "content")
    partial = tmp_path / f".model.camsmooth-{dead}-def"
    partial.mkdir()
    note_partial(partial, dead)
    (partial / "images.bin").write_bytes(b"\0" * 10)
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(model), "--frames", "8"]) == 0
    assert "put back the previous output" in capsys.readouterr().err
    assert len(cs.read(model)) == 8
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model", "path.tum"]


def _temporaries(folder: Path, name: str) -> list[Path]:
    return [p for p in folder.iterdir() if p.name.startswith(f".{name}.camsmooth-")]


def _terminate_mid_write(out: Path) -> subprocess.Popen | None:
    """Start a large write to ``out`` and send SIGTERM once its temporary file exists; None
    when the run finished before the temporary was seen (the write window is short)."""
    proc = subprocess.Popen([*CLI, "fit", str(SAMPLE_TUM), "-o", str(out), "-q", "--frames", "400000"],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not _temporaries(out.parent, out.name) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.0005)
    if proc.poll() is not None:
        proc.communicate()
        return None
    proc.send_signal(signal.SIGTERM)
    return proc


def test_sigterm_during_a_large_write_keeps_the_old_output(tmp_path):
    out = tmp_path / "big.tum"
    assert main(["fit", str(SAMPLE_TUM), "-o", str(out), "-q", "--frames", "50"]) == 0
    before = out.read_bytes()
    for _ in range(4):  # a busy machine can miss the window; a miss replaced the output: restore
        proc = _terminate_mid_write(out)
        if proc is not None:
            break
        assert main(["fit", str(SAMPLE_TUM), "-o", str(out), "-q", "--frames", "50"]) == 0
    assert proc is not None, "the temporary file was never seen while the run wrote it"
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "stopped by SIGTERM" in err and "Traceback" not in err and err.count("\n") == 1, err
    # the old output, or (when the signal came just after the rename) the whole new one
    assert out.read_bytes() == before or len(cs.read(out)) == 400_000
    assert _temporaries(tmp_path, "big.tum") == []


@pytest.mark.parametrize("name, fmt", [("same.tum", "tum"), ("same-model", "colmap")])
def test_two_writers_at_once_leave_one_whole_output(tmp_path, name, fmt):
    out = tmp_path / name
    source = SAMPLE_MODEL if fmt == "colmap" else SAMPLE_TUM
    runs = [subprocess.Popen([*CLI, "fit", str(source), "-o", str(out), "-q", "--frames", str(n)],
                             stderr=subprocess.PIPE, text=True) for n in (20, 30, 40)]
    errors = [p.communicate(timeout=120)[1] for p in runs]
    assert [p.returncode for p in runs] == [0, 0, 0], errors
    assert len(cs.read(out)) in (20, 30, 40)
    if fmt == "colmap":
        assert (out / MARKER).is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def _limit_file_size() -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))


@pytest.mark.parametrize("name, frames", [("limited.tum", "20000"), ("limited-model", "20000")])
def test_a_write_the_file_size_limit_stops_is_one_line_and_replaces_nothing(tmp_path, name, frames):
    out = tmp_path / name
    source = SAMPLE_MODEL if name.endswith("model") else SAMPLE_TUM
    extra = ["--colmap-points", "none"] if source == SAMPLE_MODEL else []
    assert main(["fit", str(source), "-o", str(out), "-q", "--frames", "5", *extra]) == 0
    before = digest(tmp_path)
    done = subprocess.run([*CLI, "fit", str(source), "-o", str(out), "-q", "--frames", frames, *extra],
                          stderr=subprocess.PIPE, text=True, preexec_fn=_limit_file_size, timeout=120)
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr and done.stderr.count("\n") == 1, done.stderr
    assert "nothing was replaced" in done.stderr or "did not write whole" in done.stderr, done.stderr
    assert digest(tmp_path) == before


FULL_DISK_SCRIPT = r"""
set -e
mount -t tmpfs -o size=3m camsmooth-test "$1"
cd "$1"
"$2" -m camsmooth fit "$3" -o model -q --frames 30
sha256sum model/* | sort > before.txt
set +e
"$2" -m camsmooth fit "$3" -o model -q --frames 50000 2> err.txt
echo "rc=$?" > rc.txt
sha256sum model/* | sort > after.txt
ls -A > listing.txt
cp before.txt after.txt err.txt rc.txt listing.txt "$4"
"""


def test_a_really_full_disk_is_one_line_and_the_old_model_survives(tmp_path):
    if shutil.which("unshare") is None:
        pytest.skip("no unshare(1) to mount a private tmpfs")
    probe = subprocess.run(["unshare", "-rm", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"mounting a private tmpfs is not permitted here: {probe.stderr.decode().strip()}")
    disk, results = tmp_path / "disk", tmp_path / "results"
    disk.mkdir()
    results.mkdir()
    done = subprocess.run(["unshare", "-rm", "sh", "-c", FULL_DISK_SCRIPT, "sh", str(disk), sys.executable,
                           str(SAMPLE_MODEL), str(results)], capture_output=True, text=True, timeout=300)
    if done.returncode != 0 and "mount" in done.stderr:
        pytest.skip(f"mounting a tmpfs failed: {done.stderr.strip()}")
    assert done.returncode == 0, done.stderr
    err = (results / "err.txt").read_text()
    assert (results / "rc.txt").read_text().strip() == "rc=1", err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert "No space left on device" in err or "did not write whole" in err, err
    assert (results / "after.txt").read_text() == (results / "before.txt").read_text()
    listing = (results / "listing.txt").read_text().split()
    assert listing == ["after.txt", "before.txt", "err.txt", "listing.txt", "model", "rc.txt"]


@pytest.mark.parametrize("command", [
    lambda out: ["detect", str(out.parent), "-o", str(out), "--tag-id", "0", "--tag-size", "0.1",
                 "--intrinsics", str(out.parent / "cam.yaml")],
    lambda out: ["fit", str(SAMPLE_TUM), "-o", str(out), "--format", "tum", "-q", "--force"],
    lambda out: ["eval", str(SAMPLE_TUM), "-r", str(SAMPLE_TUM), "-o", str(out), "--force"],
], ids=["detect", "fit --force", "eval --force"])
def test_a_folder_named_as_a_file_output_is_refused_even_with_force(tmp_path, capsys, command):
    results = tmp_path / "results"
    results.mkdir()
    (results / "notes.txt").write_text("the user's notes\n")
    before = digest(tmp_path)
    assert main(command(results)) == 1
    _one_line_error(capsys, "is a folder: give a file name")
    assert digest(tmp_path) == before
