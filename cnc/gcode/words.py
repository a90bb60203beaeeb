"""Small helpers on a block's words shared by the interpreter modules."""

from __future__ import annotations

from cnc.gcode.fault import Fault
from cnc.gcode.lexer import scan

AXES = "XYZ"
IDX = {"X": 0, "Y": 1, "Z": 2}


def whole(text: str, letter: str, what: str) -> int:
    """A word value that must be a whole number >= 0 (tool numbers, H offsets)."""
    v = float(text)
    if v != int(v) or v < 0:
        raise Fault(f"{what} {letter}{text} must be a whole number >= 0", f"{letter} integer", letter)
    return int(v)


def first_axis(vals) -> str | None:
    """The first of X, Y, Z present in the block (to point an error at it), or None."""
    for a in AXES:
        if a in vals:
            return a
    return None


def column_of_nth(raw: str, letter: str, nth: int = 1) -> int:
    """1-based column of the ``nth`` word with ``letter`` in ``raw`` (1 if not found)."""
    count = 0
    for col, kind, a, _ in scan(raw):
        if kind == "word" and a == letter:
            count += 1
            if count == nth:
                return col
    return 1

