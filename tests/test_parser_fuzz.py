"""Fuzzing: arbitrary text and byte garbage produce items or an InputError, never another exception."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cnc.errors import InputError
from cnc.gcode import parse_file, parse_text

GCODE_ALPHABET = "GMNXYZIJKRPFQLHSTDABCEO0123456789.-+ \t()%;/#[]@^\r"
gcodeish_line = st.text(alphabet=GCODE_ALPHABET, max_size=40)
# words that reach deep into the interpreter: codes, axes, arcs, NURBS
word = st.sampled_from(["G0", "G1", "G2", "G3", "G4", "G5.2", "G5.3", "G06.2", "G17", "G18", "G19", "G20", "G21",
                        "G28", "G30", "G43", "G49", "G53", "G54", "G55", "G61", "G64", "G90", "G91", "G90.1", "G91.1",
                        "G92", "G92.1", "M0", "M2", "M3", "M6", "T1", "F100", "F0", "H1", "P1", "P3", "L4", "R5",
                        "R-5", "R1", "K0", "K1", "K.5", "Q1", "N5", "(MSG,hi)", "X1", "Y-2", "Z3", "X0", "Y0", "I1",
                        "J-1", "I0", "X2000", "X" + "9" * 320, "F" + "9" * 39, "G2 X1 R0"])
block = st.lists(word, max_size=6).map(" ".join)


def _check(text: str) -> None:
    try:
        parse_text(text)
    except InputError as exc:
        assert exc.line >= 0 and exc.col >= 0 and str(exc)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.text(max_size=60), max_size=8))
def test_arbitrary_unicode_lines(lines):
    _check("\n".join(lines))


@settings(max_examples=300, deadline=None)
@given(st.lists(gcodeish_line, max_size=10))
def test_gcode_alphabet_lines(lines):
    _check("\n".join(lines))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(block, max_size=12))
def test_random_word_blocks(lines):
    _check("\n".join(lines))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=200))
def test_byte_garbage_files(tmp_path, data):
    f = tmp_path / "g.nc"
    f.write_bytes(data)
    try:
        parse_file(f)
    except InputError as exc:
        assert str(exc).startswith(str(f))
