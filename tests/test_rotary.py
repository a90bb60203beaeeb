"""Rotary axes A, B, C: degrees whatever G20/G21 (LinuxCNC's rule), offsets and increments by hand;
the motion pipeline refuses a block that moves one and accepts words that keep it in place."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cnc.cli import main
from cnc.commands.canon import canon_lines
from cnc.errors import InputError
from cnc.gcode import parse_text

NUM = r"-?\d+\.\d{4}"


def canon(tmp_path: Path, text: str) -> list[str]:
    p = tmp_path / "r.ngc"
    p.write_text(text)
    return [" ".join(line.split()[2:]) for line in canon_lines(p)]


def abc_of(calls: list[str], name: str) -> list[tuple[float, ...]]:
    out = []
    for c in calls:
        if c.startswith(name + "("):
            nums = [float(v) for v in re.findall(NUM, c)]
            out.append(tuple(nums[-3:]))
    return out


def test_degrees_are_not_scaled_by_units(tmp_path):
    # G20 and G21 both: A90 is 90 degrees; X1 under G20 is 1 (program units printed)
    calls = canon(tmp_path, "G20\nG0 X1 A90\nG21\nG1 B45 F100\nM2\n")
    assert abc_of(calls, "STRAIGHT_TRAVERSE") == [(90.0, 0.0, 0.0)]
    assert abc_of(calls, "STRAIGHT_FEED") == [(90.0, 45.0, 0.0)]


def test_incremental_work_offset_and_g92(tmp_path):
    # G91 A10 twice: 20; G10 L2 P1 A5 shifts the program angle by -5; G92 A0 makes it read 0
    text = "G91 G0 A10\nG0 A10\nG90\nG10 L2 P1 A5\n(debug,#5423)\nG92 A0\n(debug,#5423 #5214)\nG0 A10\nM2\n"
    calls = canon(tmp_path, text)
    assert abc_of(calls, "STRAIGHT_TRAVERSE") == [(10.0, 0, 0), (20.0, 0, 0), (10.0, 0, 0)]
    assert 'MESSAGE("15.000000")' in calls
    assert 'MESSAGE("0.000000 15.000000")' in calls


def test_helical_arc_with_rotary_word(tmp_path):
    calls = canon(tmp_path, "G0 X1 Y0\nG3 X-1 Y0 I-1 J0 C180 F60\nM2\n")
    arc = [c for c in calls if c.startswith("ARC_FEED(")]
    assert len(arc) == 1 and arc[0].endswith("0.0000, 0.0000, 180.0000)")


def test_canned_cycle_refuses_a_rotary_word():
    with pytest.raises(InputError, match="Cannot put an A in canned cycle"):
        parse_text("G81 X0 Y0 Z-1 R0 A90 F12\n")


def test_motion_pipeline_refuses_rotary_motion_names_line_and_column():
    with pytest.raises(InputError) as e:
        parse_text("G21 G90\nG1 X5 F600\nG1 X6 A30\nM2\n", file="r.nc")
    assert e.value.message == "rotary axis motion (A) is not supported by the planner yet"
    assert (e.value.line, e.value.col) == (3, 7)


def test_motion_pipeline_accepts_words_that_keep_the_axis():
    prog = parse_text("G21 G90\nG0 A0 B0 C0\nG1 X5 A0 F600\nG91 G1 X1 C0\nM2\n")
    assert [tuple(s.end) for s in prog.items if hasattr(s, "end")] == [(5.0, 0.0, 0.0), (6.0, 0.0, 0.0)]


@pytest.mark.parametrize("command", ["post", "parse"])
def test_cli_refuses_rotary_motion_in_one_line(tmp_path, capsys, command):
    p = tmp_path / "rot.nc"
    p.write_text("G21\nG0 X1\nG0 B15\nM2\n")
    argv = [command, str(p)] + (["-o", str(tmp_path / "out")] if command == "post" else [])
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc != 0
    assert err.startswith(f"cnc: {p}:3:4: rotary axis motion (B) is not supported by the planner yet")
    assert len(err.splitlines()) == 1
    assert sorted(q.name for q in tmp_path.iterdir()) == ["rot.nc"]


def test_regress_reports_the_rotary_refusal(tmp_path, capsys):
    (tmp_path / "rot.nc").write_text("G21\nG0 X1\nG0 C-90\nM2\n")
    assert main(["regress", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "refused: rotary axis motion (C) is not supported by the planner yet (line 3)" in out
    assert sorted(q.name for q in tmp_path.iterdir()) == ["rot.nc"]           # no golden written


def test_stream_refuses_before_anything_is_sent(tmp_path, capsys):
    import uuid
    p = tmp_path / "rot.nc"
    p.write_text("G21\nG1 X1 F600\nG1 A5\nM2\n")
    rc = main(["stream", str(p), "--channel", f"test-{uuid.uuid4().hex}", "--json", str(tmp_path / "s.json")])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1
    assert err.startswith(f"cnc: {p}:3:4: rotary axis motion (A) is not supported by the planner yet")
    assert sorted(q.name for q in tmp_path.iterdir()) == ["rot.nc"]
