"""``cnc post -o DIR`` never loses a user's file: it creates DIR, replaces only its own earlier output (marked by
``.cnc-post``; any directory with --force), never a file, '.', '/', the home directory or an ancestor of the working
directory, and leaves no temporary directory behind on any error."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import cnc.post
from cnc.cli import main
from cnc.config import Machine
from cnc.errors import EXIT_INPUT, InputError
from cnc.post import MARKER, check_outdir, post_program

SMALL = "G21 G90\nG1 X5 Y5 F600\nG1 X0\nM2\n"


def snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() else b"<dir>") for p in sorted(d.rglob("*"))}


@pytest.fixture
def work(tmp_path: Path, monkeypatch) -> Path:
    """A working directory holding the program p.nc (and nothing else), made the current directory."""
    (tmp_path / "p.nc").write_text(SMALL)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def refused(capsys, argv: list[str], work: Path, words: str) -> None:
    """``cnc argv`` exits 1 with one line naming the refusal, and nothing under ``work`` changed."""
    before = snapshot(work)
    assert main(argv) == EXIT_INPUT
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("cnc: ") and words in err, err
    assert snapshot(work) == before              # no user file touched, no temporary directory left


def test_user_directory_is_refused_and_kept(capsys, work):
    (work / "d").mkdir()
    (work / "d" / "keep.txt").write_text("x\n")
    refused(capsys, ["post", "p.nc", "-o", "d"], work, "not a cnc post output (holds keep.txt)")
    assert (work / "d" / "keep.txt").read_text() == "x\n"


def test_user_directory_replaced_with_force(capsys, work):
    (work / "d").mkdir()
    (work / "d" / "keep.txt").write_text("x\n")
    assert main(["post", "p.nc", "-o", "d", "--force"]) == 0
    assert sorted(p.name for p in (work / "d").iterdir()) == [MARKER, "report.json", "setpoints.npz"]


def test_file_is_never_replaced(capsys, work):
    (work / "somefile").write_text("mine\n")
    refused(capsys, ["post", "p.nc", "-o", "somefile"], work, "not a directory")
    refused(capsys, ["post", "p.nc", "-o", "somefile", "--force"], work, "not a directory")
    assert (work / "somefile").read_text() == "mine\n"


def test_symlink_is_never_replaced(capsys, work):
    (work / "target").mkdir()
    (work / "link").symlink_to(work / "target")
    refused(capsys, ["post", "p.nc", "-o", "link", "--force"], work, "not a directory")


@pytest.mark.parametrize("outdir", [".", "..", "/", "~"])
def test_current_home_and_ancestors_never_replaced(capsys, work, monkeypatch, outdir):
    monkeypatch.setenv("HOME", str(work.parent / "home"))
    (work.parent / "home").mkdir(exist_ok=True)
    target = str(Path(outdir).expanduser())
    refused(capsys, ["post", "p.nc", "-o", target, "--force"], work, "never replaced")


def test_dot_refused_in_a_subprocess(work):
    before = snapshot(work)
    r = subprocess.run([sys.executable, "-m", "cnc", "post", "p.nc", "-o", "."], cwd=work, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == EXIT_INPUT and "Traceback" not in r.stderr and r.stderr.startswith("cnc: .: ")
    assert snapshot(work) == before


def test_directory_holding_the_program_refused_even_with_force(capsys, work):
    (work / "d").mkdir()
    (work / "d" / "q.nc").write_text(SMALL)
    refused(capsys, ["post", "d/q.nc", "-o", "d", "--force"], work, "holds the program")


def test_missing_parent_refused(capsys, work):
    refused(capsys, ["post", "p.nc", "-o", "a/b/c"], work, "parent directory a/b does not exist")


def test_new_directory_then_replaced_as_own_output(capsys, work):
    assert main(["post", "p.nc", "-o", "out", "--csv"]) == 0
    marker = (work / "out" / MARKER).read_text().splitlines()
    assert marker[0] == "cnc-post 1" and marker[1].startswith("cnc ")
    assert set(marker[2:]) == {"setpoints.npz", "report.json", "setpoints.csv"}
    (work / "p.nc").write_text(SMALL.replace("X5 Y5", "X7 Y5"))
    assert main(["post", "p.nc", "-o", "out"]) == 0                   # its own output: replaced, no --force
    assert json.loads((work / "out" / "report.json").read_text())["final_position_mm"][1] == 5.0
    assert sorted(p.name for p in (work / "out").iterdir()) == [MARKER, "report.json", "setpoints.npz"]
    assert sorted(p.name for p in work.iterdir()) == ["out", "p.nc"]  # nothing beside it


def test_own_output_with_a_user_file_added_is_refused(capsys, work):
    assert main(["post", "p.nc", "-o", "out"]) == 0
    (work / "out" / "notes.txt").write_text("mine\n")
    refused(capsys, ["post", "p.nc", "-o", "out"], work, "holds notes.txt")


def test_output_of_a_version_without_marker_is_recognised(capsys, work):
    assert main(["post", "p.nc", "-o", "out"]) == 0
    (work / "out" / MARKER).unlink()
    assert main(["post", "p.nc", "-o", "out"]) == 0
    (work / "out" / MARKER).unlink()
    (work / "out" / "report.json").write_text("{}\n")               # not a report: not recognised
    refused(capsys, ["post", "p.nc", "-o", "out"], work, "not a cnc post output")


def test_bad_program_leaves_previous_output_and_no_temporary(capsys, work):
    assert main(["post", "p.nc", "-o", "out"]) == 0
    (work / "bad.nc").write_text(SMALL.replace("M2", "G1 X1 Q\nM2"))
    refused(capsys, ["post", "bad.nc", "-o", "out"], work, "bad.nc:4:")


def test_write_failure_leaves_previous_output_and_no_temporary(work, monkeypatch):
    post_program(work / "p.nc", work / "out", Machine())
    before = snapshot(work)

    def fail(self, path):
        raise OSError(28, "No space left on device", str(path))
    monkeypatch.setattr(cnc.post.Report, "write", fail)
    with pytest.raises(InputError, match="cannot write the output: No space left on device"):
        post_program(work / "p.nc", work / "out", Machine())
    assert snapshot(work) == before


def test_check_outdir_allows_a_new_or_own_directory(work):
    check_outdir(work / "new")
    post_program(work / "p.nc", work / "own", Machine())
    check_outdir(work / "own")
    (work / "empty").mkdir()
    check_outdir(work / "empty")                 # an empty directory holds nothing to lose
    assert os.listdir(work / "empty") == []
