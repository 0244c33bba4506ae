"""Ownership is per file, never per folder: a folder output is replaced only when every file in
it is one camsmooth wrote and that has not changed since (path, inode and content hash in the
ledger), so a user's file beside camsmooth's, a user's ``scene.json`` or ``.camsmooth``, an
edited output, a file made read-only and a user's file named like a temporary all survive.

Every case goes through the command line and asserts one line on stderr, a non-zero exit where
it refused, and the user's files byte-identical before and after.
"""

from __future__ import annotations

import os
from pathlib import Path

from hostile_checks import dead_pid, digest

import camsmooth as cs
from camsmooth.cli.main import main

SAMPLE_MODEL = Path(__file__).resolve().parents[2] / "samples" / "colmap-splatam" / "sparse" / "0"
SAMPLE_TUM = Path(__file__).resolve().parents[2] / "samples" / "handheld.tum"
SYNTH = ["synth", "orbit", "--frames", "5", "--points", "10", "--no-progress"]


def _one_line_error(capsys, text: str) -> str:
    err = capsys.readouterr().err.strip()
    assert text in err, err
    assert "Traceback" not in err and "\n" not in err, err
    return err


def test_synth_keeps_a_users_folder_that_merely_holds_a_scene_json(tmp_path, capsys):
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "scene.json").write_text("{}\n")
    (proj / "thesis.tex").write_text("work\n")
    before = digest(tmp_path)
    assert main([*SYNTH, "-o", str(proj)]) == 1
    _one_line_error(capsys, "camsmooth did not write")
    assert digest(tmp_path) == before
    assert main([*SYNTH, "-o", str(proj), "--force"]) == 0  # said so: replaced
    assert not (proj / "thesis.tex").exists() and (proj / "gt.tum").is_file()


def test_a_file_named_like_the_marker_claims_nothing(tmp_path, capsys):
    # a TUM file camsmooth wrote under the marker's name does not make the folder camsmooth's
    assert main(["fit", str(SAMPLE_TUM), "-o", str(tmp_path / ".camsmooth"), "--format", "tum", "-q"]) == 0
    mine = tmp_path / "mine.tum"
    mine.write_text("the user's own work\n")
    before = digest(tmp_path)
    assert main(["fit", str(SAMPLE_TUM), "-o", str(mine), "-q"]) == 1
    _one_line_error(capsys, "camsmooth did not write it")
    assert digest(tmp_path) == before
    # nor does a marker the user made (or copied) in a folder of their own
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / ".camsmooth").write_text("written by camsmooth; it may replace this folder\n")
    (proj / "notes.txt").write_text("my notes\n")
    before = digest(tmp_path)
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(proj), "-q"]) == 1
    _one_line_error(capsys, "camsmooth did not write")
    assert digest(tmp_path) == before


def test_a_users_file_added_to_a_synth_scene_is_kept(tmp_path, capsys):
    scene = tmp_path / "scene"
    assert main([*SYNTH, "-o", str(scene)]) == 0
    assert main([*SYNTH, "-o", str(scene), "--seed", "1"]) == 0  # its own folder: replaced freely
    (scene / "notes.txt").write_text("what I saw in this scene\n")
    before = digest(tmp_path)
    assert main([*SYNTH, "-o", str(scene), "--seed", "2"]) == 1
    _one_line_error(capsys, "notes.txt, which camsmooth did not write")
    assert digest(tmp_path) == before


def test_a_users_file_added_to_a_colmap_output_is_kept(tmp_path, capsys):
    model = tmp_path / "model"
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(model), "-q", "--frames", "5"]) == 0
    (model / "sub").mkdir()
    (model / "sub" / "mine.txt").write_text("mine\n")
    before = digest(tmp_path)
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(model), "-q", "--frames", "6"]) == 1
    _one_line_error(capsys, "camsmooth did not write")
    assert digest(tmp_path) == before
    # a file of the user's in camsmooth's folder is the user's as a single output too
    assert main(["fit", str(SAMPLE_TUM), "-o", str(model / "sub" / "mine.txt"), "--format", "tum", "-q"]) == 1
    _one_line_error(capsys, "camsmooth did not write it")
    assert digest(tmp_path) == before


def test_a_file_of_a_scene_the_user_edited_is_kept(tmp_path, capsys):
    scene = tmp_path / "scene"
    assert main([*SYNTH, "-o", str(scene)]) == 0
    gt = scene / "gt.tum"
    stat = gt.stat()
    edited = gt.read_bytes().replace(b"0.", b"1.", 1)
    gt.write_bytes(edited)
    os.utime(gt, ns=(stat.st_atime_ns, stat.st_mtime_ns))  # even with its old time
    before = digest(tmp_path)
    assert main([*SYNTH, "-o", str(scene)]) == 1
    _one_line_error(capsys, "gt.tum, which camsmooth did not write (or it changed since)")
    assert main(["fit", str(SAMPLE_TUM), "-o", str(gt), "-q"]) == 1
    _one_line_error(capsys, "camsmooth did not write it (or it changed since)")
    assert digest(tmp_path) == before


def test_a_file_made_read_only_after_camsmooth_wrote_it_is_kept(tmp_path, capsys):
    out = tmp_path / "o.tum"
    assert main(["fit", str(SAMPLE_TUM), "-o", str(out), "-q", "--frames", "10"]) == 0
    out.chmod(0o444)
    before = digest(tmp_path)
    assert main(["fit", str(SAMPLE_TUM), "-o", str(out), "-q"]) == 1
    _one_line_error(capsys, "is read-only")
    assert digest(tmp_path) == before
    assert main(["fit", str(SAMPLE_TUM), "-o", str(out), "-q", "--force"]) == 0  # said so
    assert len(cs.read(out)) > 10
    scene = tmp_path / "scene"
    assert main([*SYNTH, "-o", str(scene)]) == 0
    (scene / "noisy.tum").chmod(0o444)
    before = digest(tmp_path)
    assert main([*SYNTH, "-o", str(scene)]) == 1
    _one_line_error(capsys, "noisy.tum is read-only")
    assert digest(tmp_path) == before


def test_a_users_file_named_like_a_leftover_temporary_is_kept(tmp_path, capsys):
    dead = dead_pid()
    for name in (f".o.tum.camsmooth-{dead}-x", f".o.tum.camsmooth-{dead}-x1y2z3.tum"):
        (tmp_path / name).write_text("the user's, whatever its name\n")
    folder = tmp_path / f".model.camsmooth-{dead}-old-abc"
    folder.mkdir()
    (folder / "content").write_text("the user's too\n")
    before = digest(tmp_path)
    assert main(["fit", str(SAMPLE_TUM), "-o", str(tmp_path / "o.tum")]) == 0  # not -q: warnings shown
    assert main(["fit", str(SAMPLE_MODEL), "-o", str(tmp_path / "model"), "--frames", "5"]) == 0
    err = capsys.readouterr().err
    assert "removed" not in err and "put back" not in err, err
    after = digest(tmp_path)
    assert {k: v for k, v in after.items() if k in before} == before


def test_a_users_file_added_to_an_earlier_demo_is_kept(tmp_path, capsys):
    from camsmooth.demo import MARKER_FILE

    out = tmp_path / "demo"
    out.mkdir()
    (out / MARKER_FILE).write_text("written by camsmooth demo; safe to replace\n")
    (out / "thesis.tex").write_text("work\n")
    before = digest(tmp_path)
    assert main(["demo", "-o", str(out), "--duration", "2", "--no-progress"]) == 1
    _one_line_error(capsys, "not written by 'camsmooth demo'")
    assert digest(tmp_path) == before


def test_a_file_the_user_edits_while_camsmooth_writes_it_is_kept(tmp_path, capsys, monkeypatch):
    """The output was camsmooth's when the run began; the user saves over it while the run
    writes (simulated at the moment the new file is checked): the rename does not happen, the
    user's text stays, and no temporary is left."""
    from camsmooth.io import atomic

    source = tmp_path / "in.tum"
    source.write_text("0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n")
    out = tmp_path / "out.tum"
    assert main(["fit", str(source), "-o", str(out), "-q"]) == 0
    check = atomic.check_whole

    def users_save(tmp, kind, target):
        check(tmp, kind, target)
        if Path(target) == out:
            out.write_text("the user's edit\n")

    monkeypatch.setattr(atomic, "check_whole", users_save)
    capsys.readouterr()
    assert main(["fit", str(source), "-o", str(out), "--fps", "10"]) == 1
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and "changed while camsmooth was writing it" in lines[0], lines
    assert out.read_text() == "the user's edit\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.tum", "out.tum"]
