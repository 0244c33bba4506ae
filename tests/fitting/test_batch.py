"""Many trajectories at once: ``fit_many`` equals fitting one by one, in processes or any
executor; ``camsmooth fit`` over a glob or a folder writes one file per input, each equal to
its own single run, and refuses what a single run would (one line, nothing written)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from strategies import car_drive

import camsmooth as cs
from camsmooth.cli.main import main
from camsmooth.timebase import TimeOrigin


def _fleet(n: int = 3) -> list[cs.Trajectory]:
    """``n`` noisy car drives of different lengths, each on its own absolute clock."""
    fleet = []
    for i in range(n):
        times = np.arange(0, 20 + 5 * i, 0.1)
        q, p = car_drive(times, seed=i, noise_deg=0.3, noise_m=0.02)
        fleet.append(cs.Trajectory(times, q, p, time_origin=TimeOrigin(nanoseconds=1_700_000_000_000_000_000
                                                                        + i * 10**9)))
    return fleet


@pytest.mark.parametrize("how", ["here", "two processes", "a thread pool"])
def test_fit_many_equals_fitting_one_by_one(how):
    fleet = _fleet()
    options = {"smooth": "auto"}
    if how == "a thread pool":
        with ThreadPoolExecutor(2) as pool:
            paths = cs.fit_many(fleet, executor=pool, **options)
    else:
        paths = cs.fit_many(fleet, workers=2 if how == "two processes" else 1, **options)
    assert len(paths) == len(fleet)
    for traj, path in zip(fleet, paths):
        alone = cs.fit(traj, **options)
        t = np.linspace(path.t_start, path.t_end, 333)
        np.testing.assert_array_equal(path.orientation(t), alone.orientation(t))
        np.testing.assert_array_equal(path.position(t), alone.position(t))
        assert path.time_origin == traj.time_origin


def test_fit_over_a_glob_and_a_folder_writes_what_single_runs_write(tmp_path, capsys):
    runs = tmp_path / "runs"
    runs.mkdir()
    for i, traj in enumerate(_fleet()):
        cs.write(traj, runs / f"car{[2, 10, 1][i]}.tum")
    (runs / "README.md").write_text("not a trajectory: left out of a folder batch\n")
    out = tmp_path / "smoothed"
    assert main(["fit", str(runs / "*.tum"), "-o", str(out), "--smooth", "auto", "--workers", "2"]) == 0
    err = capsys.readouterr().err
    assert err.index("car1.tum") < err.index("car2.tum") < err.index("car10.tum")  # natural order
    assert sorted(p.name for p in out.iterdir()) == [".camsmooth", "car1.tum", "car10.tum", "car2.tum"]
    for name in ("car1.tum", "car2.tum", "car10.tum"):
        single = tmp_path / f"single-{name}"
        assert main(["fit", str(runs / name), "-o", str(single), "--smooth", "auto", "-q"]) == 0
        assert (out / name).read_bytes() == single.read_bytes()
    # a folder (not a COLMAP model) is a batch too; --format picks the files' format
    assert main(["fit", str(runs), "-o", str(out), "--format", "euroc", "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".camsmooth", "car1.csv", "car10.csv", "car2.csv"]
    back = cs.read(out / "car10.csv")  # the fleet's second drive: its own clock, kept exactly
    assert back.time_origin == TimeOrigin(nanoseconds=1_700_000_001_000_000_000)


@pytest.mark.parametrize("setup, args, message", [
    (lambda d: None, ["{d}/none-*.tum", "-o", "{d}/out"], "no file matches the pattern"),
    (lambda d: [(d / "a.tum").write_text("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n"),
                (d / "a.csv").write_text("#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],"
                                         "q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n"
                                         "0,0,0,0,1,0,0,0\n1,0,0,0,1,0,0,0\n")],
     ["{d}/a.*", "-o", "{d}/out"], "would both be written as a.tum"),
    (lambda d: (d / "a.tum").write_text("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n"),
     ["{d}/*.tum", "-o", "{d}/out", "--format", "colmap"], "many trajectories are written as one of"),
    (lambda d: (d / "a.tum").write_text("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n"),
     ["{d}/a.tum", "-o", "{d}/out.tum", "--workers", "2"], "--workers and --executor are for many"),
    (lambda d: [(d / "a.tum").write_text("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n"),
                (d / "b.tum").write_text("0 0 0 0 0 0 0 1\nnot a pose\n")],
     ["{d}/*.tum", "-o", "{d}/out"], "b.tum:2"),
    (lambda d: [(d / "a.tum").write_text("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n"),
                (d / "out").mkdir(), (d / "out" / "mine.txt").write_text("the user's\n")],
     ["{d}/*.tum", "-o", "{d}/out"], "camsmooth did not write"),
])
def test_a_bad_batch_is_one_line_and_writes_nothing(tmp_path, capsys, setup, args, message):
    setup(tmp_path)
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    assert main(["fit", *[a.format(d=tmp_path) for a in args], "-q"]) == 1
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err, err
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before
    assert not any(Path(p).name.startswith(".") for p in before)


def test_each_warning_of_a_batch_names_its_trajectory(recwarn):
    fleet = _fleet(2)
    # a level far too large for a car's turns warns: from a worker process, named by position
    cs.fit_many(fleet, workers=2, smooth=5.0)
    messages = [str(w.message) for w in recwarn if "cuts real motion" in str(w.message)]
    names = [m.split(":")[0] for m in messages]
    assert names == sorted(names) and set(names) == {"trajectory 0", "trajectory 1"}, messages


def test_batch_warnings_on_the_command_line_name_their_file(tmp_path, capsys):
    runs = tmp_path / "runs"
    runs.mkdir()
    for i, traj in enumerate(_fleet(2)):
        cs.write(traj, runs / f"car{i}.tum")
    out = tmp_path / "smoothed"
    assert main(["fit", str(runs), "-o", str(out), "--smooth", "5", "--workers", "2"]) == 0
    warned = [line for line in capsys.readouterr().err.splitlines() if "cuts real motion" in line]
    named = [line.removeprefix("camsmooth: warning: ").split(": the ")[0] for line in warned]
    assert set(named) == {str(runs / "car0.tum"), str(runs / "car1.tum")}, warned
    assert named == sorted(named)  # in input order
