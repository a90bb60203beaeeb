"""LinuxCNC tool tables: the format's rules, and LinuxCNC's own test tables against its output."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cnc.errors import InputError
from cnc.gcode.fault import Fault
from cnc.gcode.tooltable import Tool, load_tool_table, parse_tool_table

INTERP = Path(__file__).resolve().parent.parent / ".." / "shared" / "lcnc_interp"
NUM = r"-?\d+\.\d+"


def test_fields_comment_and_defaults():
    t = parse_tool_table("T1 P1 D6.35 Z10 ;comment\nt2 p5 x1 y-2 a30 u.5 v1e1 w-3 i80 j10 q3 d.25\n")
    one, two = t.get(1), t.get(2)
    assert one == Tool(number=1, pocket=1, diameter=6.35, z=10.0, comment="comment", line=1)
    assert one.radius == pytest.approx(3.175)
    assert two.offsets == (1.0, -2.0, 0.0, 30.0, 0.0, 0.0, 0.5, 10.0, -3.0)
    assert (two.i, two.j, two.q, two.pocket, two.comment) == (80.0, 10.0, 3, 5, None)
    assert t.pockets == {1: one, 2: two}


def test_skipped_lines_missing_words_and_no_trailing_newline():
    text = ";a header\n\n   \n  ;indented note\nP3 D1\nT7 ;\nT8 D2;last"
    t = parse_tool_table(text)
    assert [tool.number for tool in t.tools] == [7, 8]
    assert t.get(7) == Tool(number=7, line=6)  # every missing word is 0, a bare ';' no comment
    assert t.get(8).comment == "last" and t.get(8).diameter == 2.0
    assert t.get(3) is None


def test_duplicate_tool_first_line_wins():
    t = parse_tool_table("T1 P1 D1\nT1 P2 D2\n")
    assert len(t) == 2 and t.get(1).diameter == 1.0 and t.pockets[2].diameter == 2.0
    assert t.index(1) == 1 and t.index(5) is None


def test_replace_changes_one_entry():
    """G10 L1 P2 Z3 rewrites tool 2's entry and nothing else; an unknown tool is LinuxCNC's error."""
    t = parse_tool_table("T1 P1 D1\nT2 P2 D2 Z1\n")
    u = t.replace(2, z=3.0, x=0.5)
    assert u.get(2).offsets[:3] == (0.5, 0.0, 3.0) and u.get(2).diameter == 2.0
    assert u.get(1) == t.get(1) and t.get(2).z == 1.0 and u.index(2) == 2
    with pytest.raises(Fault, match="Requested tool 7 not found in the tool table"):
        t.replace(7, z=1.0)


@pytest.mark.parametrize("text,col,what", [
    ("T1 P1 K3\n", 7, "unknown word"),
    ("T1 Dx\n", 4, "needs a number"),
    ("T1.5 P1\n", 1, "whole number"),
    ("T1 P1001\n", 4, "out of range"),
    ("T1 D1..2\n", 4, "needs a number"),
])
def test_bad_words_are_located(text, col, what):
    with pytest.raises(InputError) as err:
        parse_tool_table("T9\n" + text, file="my.tbl")
    e = err.value
    assert (e.file, e.line, e.col) == ("my.tbl", 2, col) and what in e.message


def test_unreadable_file(tmp_path):
    with pytest.raises(InputError) as err:
        load_tool_table(tmp_path / "none.tbl")
    assert "none.tbl" in err.value.file


def _tables():
    if not INTERP.is_dir():
        pytest.skip("../shared/lcnc_interp absent")
    return sorted(INTERP.glob("*/test.tbl"))


def test_lcnc_tables_pocket_indices_match_set_tool_table_entry():
    """SET_TOOL_TABLE_ENTRY(index, tool, ...) names the pocket index this module assigns."""
    seen = 0
    for path in _tables():
        table = load_tool_table(path)
        expected = (path.parent / "expected").read_text()
        for idx, tool in re.findall(r"SET_TOOL_TABLE_ENTRY\((\d+), (\d+),", expected):
            if int(idx) > 0:
                assert table.pockets[int(idx)].number == int(tool)
                seen += 1
    assert seen > 0


def test_lcnc_g76_tool_length_offset():
    """T4 M6 G43 in the g76 case: LinuxCNC applies the table's offsets of tool 4."""
    for path in _tables():
        expected = (path.parent / "expected").read_text()
        if "g10" in path.parent.name:
            continue  # G10 rewrites the table before it is used
        table = load_tool_table(path)
        for tool, offset in re.findall(r"SELECT_TOOL\((\d+)\).*?USE_TOOL_LENGTH_OFFSET\(([^)]*)\)",
                                       expected, flags=re.S):
            got = [float(v) for v in re.findall(NUM, offset)]
            assert got == pytest.approx(list(table.get(int(tool)).offsets), abs=5e-5)
            return
    pytest.skip("no case selects a tool from an unmodified table")
