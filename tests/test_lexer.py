"""Lexer rules: words, numbers, comments, messages, block delete, tape markers, and located syntax errors."""

from __future__ import annotations

import pytest

from cnc.errors import InputError
from cnc.gcode.lexer import TAPE, column_of, lex_line


def words(raw: str):
    return lex_line(raw)[0]


@pytest.mark.parametrize("raw, expected", [
    ("G1 X10 Y-2.5", [("G", "1"), ("X", "10"), ("Y", "-2.5")]),
    ("g1x10y-2.5", [("G", "1"), ("X", "10"), ("Y", "-2.5")]),              # case-insensitive, compact
    ("G 1 X - 1.5", [("G", "1"), ("X", "-1.5")]),                           # spaces inside words
    ("\tG0\tZ1\r\n", [("G", "0"), ("Z", "1")]),                             # tabs, CRLF
    ("X1. Y.5 Z-0 F+2", [("X", "1."), ("Y", ".5"), ("Z", "-0"), ("F", "+2")]),
    ("G01 G00 X007", [("G", "01"), ("G", "00"), ("X", "007")]),             # leading zeros
    ("N10 G1 X1", [("N", "10"), ("G", "1"), ("X", "1")]),
    ("", []),
    ("   \r\n", []),
])
def test_words(raw, expected):
    assert words(raw) == expected


def test_spaces_are_removed_everywhere_like_linuxcnc():
    # LinuxCNC drops all whitespace outside comments: 'X1 2' is X12 and 'G1 5' is G15
    assert words("X1 2") == [("X", "12")]
    assert words("G 9 0 . 1") == [("G", "90.1")]


def test_number_values_read_as_written():
    # the number text goes to float() unchanged: these are the values LinuxCNC reads
    assert [float(n) for _, n in words("X1. Y.5 Z-0 F+2 S007")] == [1.0, 0.5, 0.0, 2.0, 7.0]


def test_comments_of_both_kinds_on_one_line():
    w, msgs, _ = lex_line("G1 (first) X1 (270 360) Y2 ; rest (is) ignored X9")
    assert w == [("G", "1"), ("X", "1"), ("Y", "2")]
    assert msgs is None


def test_semicolon_inside_parentheses_is_comment_text():
    assert words("G0 (a ; b) X1") == [("G", "0"), ("X", "1")]


def test_msg_comment_is_kept_with_its_case():
    w, msgs, _ = lex_line("M0 (MSG, Change to Tool 2)")
    assert w == [("M", "0")]
    assert msgs == ["Change to Tool 2"]
    assert lex_line("(msg,lower case ok)")[1] == ["lower case ok"]
    assert lex_line("(not a msg, just text)")[1] is None


def test_block_delete_flag():
    w, _, deleted = lex_line("/G1 X5")
    assert deleted and w == [("G", "1"), ("X", "5")]
    assert lex_line("  / G1 X5")[2]
    assert not lex_line("G1 X5")[2]


def test_tape_marker():
    assert lex_line("%")[0] is TAPE
    assert lex_line("  % (start)")[0] is TAPE
    with pytest.raises(InputError) as e:
        lex_line("% G1 X1", line=1)
    assert e.value.rule == "tape marker"


def _err(raw: str) -> InputError:
    with pytest.raises(InputError) as e:
        lex_line(raw, file="p.nc", line=7)
    assert e.value.file == "p.nc" and e.value.line == 7
    return e.value


@pytest.mark.parametrize("raw, col, needle", [
    ("G1 X Y2", 4, "letter X without a number"),
    ("5.0 G1", 1, "number without a letter"),
    ("G1 X1.2.3", 8, "number without a letter"),
    ("G1 X1e-3", 6, "exponent notation"),
    ("G1 X1E3", 6, "exponent notation"),
    ("G1 X#1", 5, "'#' parameters are not supported yet"),
    ("#1 = 5", 1, "'#' parameters are not supported yet"),
    ("G1 X[1+2]", 5, "expressions are not supported yet"),
    ("o100 sub", 1, "O-word"),
    ("G1 @1 ^45", 4, "polar"),
    ("G1 X1 (open", 7, "unclosed comment"),
    ("G1 (a (b) c) X1", 7, "nested comment"),
    ("G1 X1 )", 7, "')' without"),
    ("G1 X1 $", 7, "unexpected character"),
    ("G1 \u0131 1", 4, "unexpected character"),              # dotless i: upper() would make it I
    ("G1 X\u0663", 4, "letter X without a number"),        # Arabic-Indic digit three is not a G-code digit
    ("G1 X" + "9" * 41, 4, "more than 40 digits"),
])
def test_syntax_errors_name_column_and_rule(raw, col, needle):
    err = _err(raw)
    assert needle in err.message
    assert err.col == col, (raw, err.col)
    assert err.rule
    assert str(err).startswith("p.nc:7:")


def test_column_of_finds_words_in_the_raw_line():
    assert column_of("N10 G1  X 5 Y-1", "X") == 9
    assert column_of("N10 G1  X 5 Y-1", "Y") == 13
    assert column_of("G0 G1 (c) G2", "G", "2") == 11
