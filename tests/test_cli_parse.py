"""``cnc parse``: summary on stdout, exit 0; bad input as file:line:col on stderr, exit 1, no traceback."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from cnc.cli import main

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(__file__).resolve().parents[2] / "shared"


def cnc_process(*args: str) -> subprocess.CompletedProcess:
    """The real command in a fresh interpreter (slow: ~2 s of imports)."""
    return subprocess.run([sys.executable, "-m", "cnc", "parse", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)


@pytest.fixture
def cnc(capsys, monkeypatch):
    """``cnc parse ARGS`` in-process through cnc.cli.main: returncode, stdout, stderr."""
    monkeypatch.chdir(ROOT)

    def run(*args: str) -> SimpleNamespace:
        code = main(["parse", *args])
        out, err = capsys.readouterr()
        return SimpleNamespace(returncode=code, stdout=out, stderr=err)
    return run


def field(out: str, name: str) -> str:
    for line in out.splitlines():
        if line.startswith(name):
            return line[len(name):].strip()
    raise AssertionError(f"no {name!r} line in:\n{out}")


def test_butterfly_summary():
    r = cnc_process("gcode_samples/butterfly.nc")
    assert r.returncode == 0, r.stderr
    assert field(r.stdout, "items") == "3: 1 Line (1 rapid), 1 Nurbs, 1 Stop"
    assert field(r.stdout, "feeds").startswith("6000 mm/min = 100 mm/s")
    assert field(r.stdout, "stops") == "M2 (line 58)"
    if (SHARED / "data" / "butterfly.json").exists():
        facts = json.loads((SHARED / "data" / "butterfly.json").read_text())["facts"]
        feed_len = float(field(r.stdout, "path length").split("(feed ")[1].split(" mm")[0])
        assert feed_len == pytest.approx(facts["arc_length_mm"], abs=1e-3)
        (x0, y0), (x1, y1) = facts["bbox_mm"]
        bbox = field(r.stdout, "bounding box").split()
        # the bbox includes the machine origin the program starts from
        assert [float(bbox[i]) for i in (1, 3, 5, 7)] == [0.0, pytest.approx(x1, abs=1e-3), 0.0,
                                                          pytest.approx(y1, abs=1e-3)]


def test_summary_of_a_small_program_matches_hand_values(tmp_path, cnc):
    f = tmp_path / "p.nc"
    f.write_text("G0 X3 Y4\nG1 Y10 F600\nG2 Y20 J5\nG4 P1.5\n(MSG, done)\nM2\n")
    r = cnc(str(f))
    assert r.returncode == 0, r.stderr
    # rapid 5 (3-4-5), feed 6 + semicircle 5 pi; the clockwise semicircle from (3, 10) about (3, 15) reaches X -2
    assert field(r.stdout, "path length") == (f"{5 + 6 + 5 * math.pi:.3f} mm (feed {6 + 5 * math.pi:.3f} mm, "
                                              "rapid 5.000 mm)")
    assert field(r.stdout, "bounding box") == ("X -2.000 .. 3.000  Y 0.000 .. 20.000  Z 0.000 .. 0.000 mm")
    assert field(r.stdout, "items") == "5: 2 Line (1 rapid), 1 Arc, 1 Dwell, 1 Stop"
    assert field(r.stdout, "dwell total") == "1.5 s"
    assert field(r.stdout, "messages") == "1"
    assert "  done" in r.stdout


def test_bad_input_is_one_located_line_on_stderr(tmp_path):
    f = tmp_path / "bad.nc"
    f.write_text("G0 X1\nG1 X#<depth> F100\n")
    r = cnc_process(str(f))
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr.startswith(f"cnc: {f}:2:5: named parameter #<depth> is not defined")
    assert "Traceback" not in r.stderr and len(r.stderr.splitlines()) == 1


@pytest.mark.parametrize("make", [lambda d: d / "missing.nc", lambda d: d])
def test_unreadable_files(tmp_path, make, cnc):
    r = cnc(str(make(tmp_path)))
    assert r.returncode == 1 and "cannot read the program" in r.stderr and "Traceback" not in r.stderr


def test_undecodable_file(tmp_path, cnc):
    f = tmp_path / "latin1.nc"
    f.write_bytes(b"G0 X1 (caf\xe9)\n")
    r = cnc(str(f))
    assert r.returncode == 1 and f"{f}:1:11: not valid UTF-8" in r.stderr


def test_lenient_and_machine_options(tmp_path, cnc):
    f = tmp_path / "m.nc"
    f.write_text("M123\nG0 X1\n")
    assert cnc(str(f)).returncode == 1
    r = cnc(str(f), "--lenient")
    assert r.returncode == 0 and field(r.stdout, "warnings") == "1" and "M123" in r.stdout
    toml = tmp_path / "m.toml"
    toml.write_text("[offsets]\nG54 = [10.0, 0.0, 0.0]\n")
    r = cnc(str(f), "--lenient", "--machine", str(toml))
    assert field(r.stdout, "start / end") == "(0.000, 0.000, 0.000) -> (11.000, 0.000, 0.000) mm"


def test_bench_parse_tool_runs():
    # smoke run of the benchmark command shown in the README (figures are not asserted: speed is not a unit test)
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "bench_parse.py"), "--lines", "3000", "--runs", "1",
                        "--pygcode-lines", "100"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("| generated milling (3k lines) | 3000 |")]
    assert len(rows) == 1 and rows[0].count("|") == 9
