"""RS274NGC language: parameters, expressions, O-words, polar words, G10/G43.1 — against hand-derived values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnc.errors import InputError
from cnc.gcode import flow, parse_file, parse_text
from cnc.geometry import Line


def ends(text: str) -> list[tuple[float, ...]]:
    return [tuple(np.round(s.end, 9)) for s in parse_text(text).items if isinstance(s, Line)]


def x_of(expr: str) -> float:
    (end,) = ends(f"G0 X{expr} Y1")
    return end[0]


@pytest.mark.parametrize("expr, value", [
    ("[1 + 2 * 3]", 7.0),                 # * before +
    ("[2 ** 3 ** 2]", 64.0),              # ** left to right (LinuxCNC), not 2 ** 9
    ("[10 - 4 - 3]", 3.0),                # left to right
    ("[7 MOD 3]", 1.0), ("[-7 MOD 3]", 2.0),   # MOD is never negative
    ("[1 + 1 EQ 2]", 1.0),                # comparison below arithmetic
    ("[1 EQ 1 AND 0]", 0.0), ("[0 OR 2 GT 1]", 1.0), ("[1 XOR 1]", 0.0),
    ("[1.00001 EQ 1]", 1.0),              # EQ within 1e-4
    ("ATAN[1]/[1]", 45.0), ("[SIN[30] + COS[60]]", 1.0), ("[SQRT[16] + ABS[-2]]", 6.0),
    ("[FIX[-1.5] + FUP[1.2]]", 0.0), ("ROUND[2.5]", 3.0), ("ROUND[-2.5]", -3.0),
    ("[EXP[LN[5]]]", 5.0), ("-[2]", -2.0), ("[ACOS[0] + ASIN[1]]", 180.0),
])
def test_expressions_precedence_and_functions(expr, value):
    assert x_of(expr) == pytest.approx(value, abs=1e-9)


def test_assignments_take_effect_after_the_line():
    # the X word sees the old #1; the next line the new one
    assert ends("#1 = 5\n#1 = 7 G0 X#1\nG0 Y#1") == [(5.0, 0.0, 0.0), (5.0, 7.0, 0.0)]


def test_named_local_and_global_parameters():
    text = ("#<_g> = 1\n#<loc> = 2\no<s> sub\n#<loc> = 30\nG0 X[#<_g> + #1]\no<s> endsub\n"
            "o<s> call [4]\nG0 Y#<loc>\nM2")
    assert ends(text) == [(5.0, 0.0, 0.0), (5.0, 2.0, 0.0)]       # the sub's #<loc> is its own
    with pytest.raises(InputError, match="not defined"):
        parse_text("o<s> sub\nG0 X#<loc>\no<s> endsub\n#<loc> = 1\no<s> call\nM2")


def test_loops_and_branches():
    text = ("#1 = 10\no1 while [#1 LT 13]\nG0 X#1\n#1 = [#1 + 1]\no1 endwhile\n"
            "o2 repeat [2]\nG0 Y[#1]\n#1 = [#1 + 1]\no2 endrepeat\n"
            "o3 do\n#1 = [#1 - 1]\no3 while [#1 GT 13]\n"
            "o4 if [#1 EQ 12]\nG0 Z1\no4 elseif [#1 EQ 13]\nG0 Z3\no4 else\nG0 Z9\no4 endif\nM2")
    xs = ends(text)
    assert [p[0] for p in xs[:3]] == [10.0, 11.0, 12.0] and [p[1] for p in xs[3:5]] == [13.0, 14.0]
    assert xs[-1][2] == 3.0 and len(xs) == 6                          # do-while ran down to 13


def test_endless_loop_ends_with_an_error_naming_it(monkeypatch):
    monkeypatch.setattr(flow, "LOOP_BUDGET", 50)
    with pytest.raises(InputError) as e:
        parse_text("G0 X0\no7 while [1]\no7 endwhile\nM2", file="t.ngc")
    assert "O7 while at line 2" in e.value.message and "budget" in e.value.message


def test_subroutine_file_on_the_program_directory(tmp_path):
    (tmp_path / "square.ngc").write_text("o<square> sub\nG1 X#1 F100\nG1 Y#1\no<square> endsub\nM2\n")
    main = tmp_path / "main.ngc"
    main.write_text("o<square> call [3]\nM2\n")
    assert [tuple(s.end) for s in parse_file(main).items if isinstance(s, Line)] == \
        [(3.0, 0.0, 0.0), (3.0, 3.0, 0.0)]


def test_fanuc_subprogram_repeats_and_program_number():
    text = "O0100 (program number)\n#1 = 0\nM98 P7 L3\nG0 Y#1\nM30\nO7\n#1 = [#1 + 2]\nM99\n"
    assert ends(text) == [(0.0, 6.0, 0.0)]


def test_print_and_debug_substitute_parameters():
    p = parse_text("#1 = 2.5\n#<d> = 1.23456\n(PRINT, one=#1)\n(DEBUG, %f#<d> #<d>)\nM2")
    assert p.messages == ["1.2346 1.234560"]


def test_letter_o_for_zero_is_a_typo():
    with pytest.raises(InputError, match="letter O typed for a zero") as e:
        parse_text("G1 X1O Y5 F100")
    assert (e.value.line, e.value.col) == (1, 6)


def test_polar_words():
    # G90: from the work origin; G91: from the current point
    got = ends("G21 F100\nG1 @10 ^90\nG91 @2 ^0\nM2")
    assert got[0] == pytest.approx((0.0, 10.0, 0.0)) and got[1] == pytest.approx((2.0, 10.0, 0.0))


def test_g10_l2_l20_and_g43_1():
    # L2 sets G54 to (10, 5); L20 makes the current point X1 (G54 X becomes 9); G43.1 Z2 lifts Z by 2
    got = ends("G21\nG10 L2 P1 X10 Y5\nG0 X0 Y0\nG10 L20 P0 X1\nG0 X0\nG43.1 Z2\nG0 Z0\nM2")
    assert got == [(10.0, 5.0, 0.0), (9.0, 5.0, 0.0), (9.0, 5.0, 2.0)]
    assert math.isclose(x_of("[#5420 + 1]"), 1.0)


def test_g10_rotation_turns_the_program_frame_about_the_work_origin():
    # R90 about the G54 origin (10, 0): program X+1 is machine Y+1; G92 applies before the rotation
    got = ends("G21\nG10 L2 P1 X10 Y0 R90\nG0 X1 Y0\nG91 X0 Y1\nG90 G92 X0 Y0\nG0 X1\nM2")
    assert got == [(10.0, 1.0, 0.0), (9.0, 1.0, 0.0), (9.0, 2.0, 0.0)]
    # an arc's centre words are in the rotated frame: a quarter circle about program (0, 0) = machine (10, 0)
    (arc,) = [s for s in parse_text("G21 F100\nG10 L2 P1 X10 R90\nG0 X1 Y0\nG3 X0 Y1 I-1 J0\nM2").items
              if not isinstance(s, Line) and hasattr(s, "center")]
    assert tuple(np.round(arc.center[:2], 9)) == (10.0, 0.0) and tuple(np.round(arc.end, 9)) == (9.0, 0.0, 0.0)


def test_o_word_without_a_number_is_an_input_error_naming_its_line():
    """``O call`` (a space where the number belongs) after a subroutine is refused at its line, not a crash."""
    with pytest.raises(InputError, match="O without a number") as e:
        parse_text("O1 sub\nG0 X1\nO1 endsub\nO call []\nM2\n")
    assert (e.value.line, e.value.col) == (4, 1)


def test_lines_sharing_a_shape_keep_their_own_numbers():
    # the same shape with other constants, parameter numbers, names with digits and N numbers: each line
    # reads its own (hand-evaluated) values
    got = ends("G21\n#1 = 1\n#2 = 2\n#<a1> = 10\n#<a2> = 20\n"
               "G0 X[1 + 2] Y[#1 * 3]\nG0 X[3 + 4] Y[#2 * 5]\nG0 X#<a1> Y-1.5\nG0 X#<a2> Y-.25\n"
               "N10 G0 X[2 ** 3]\nN20 G0 X[3 ** 2]\nM2")
    assert got == [(3, 3, 0), (7, 10, 0), (10, -1.5, 0), (20, -0.25, 0), (8, -0.25, 0), (9, -0.25, 0)]


def test_error_in_a_shared_shape_names_its_own_column():
    # line 4 shares the shape of line 2, whose '/' is at column 8; line 4's is at column 11
    with pytest.raises(InputError) as e:
        parse_text("#1 = 2\nG1 X[1 / #1] F100\n#1 = 0\nG1 X[1000 / #1] F100\n")
    assert (e.value.line, e.value.col, e.value.message) == (4, 11, "division by zero")


def _evaluated(reader, code: str, shared: bool):
    from cnc.gcode.ngc import NgcLine
    if shared:
        line = reader.line(code, code, "<t>", 1)
    else:
        reader.code = reader.raw = code
        line = reader._evaluate(reader._compile(code, False))
    assert isinstance(line, NgcLine)
    return line.words, line.assigns


def test_shared_shapes_evaluate_as_each_line_compiled_alone():
    """Second method: every line compiled on its own text (constants folded) gives the same words and
    assignments as the shared shape, over lines that differ only in their numbers."""
    from hypothesis import given, settings, strategies as st

    from cnc.gcode.ngc import Reader

    params = {1: 3.0, 2: -0.5, "r": 2.25}
    number = st.one_of(st.integers(0, 999).map(str), st.floats(0.001, 999, allow_nan=False).map(lambda v: f"{v:.4f}"))
    atom = st.one_of(number, st.sampled_from(["#1", "#2", "#<r>", "-#1"]))
    op = st.sampled_from(["+", "-", "*", "/", "**", "MOD", "GT", "LE", "AND"])

    @st.composite
    def expr(draw, depth=2):
        if depth == 0 or draw(st.booleans()):
            return draw(atom)
        fn = draw(st.sampled_from(["", "SIN", "ABS", "ROUND"]))
        inner = f"{draw(expr(depth - 1))} {draw(op)} {draw(expr(depth - 1))}"
        return f"{fn}[{inner}]"

    @settings(max_examples=150, deadline=None)
    @given(st.lists(st.tuples(expr(), expr()), min_size=1, max_size=4), st.lists(number, min_size=1, max_size=4))
    def check(pairs, nums):
        shared = Reader(lambda k: params[k], lambda k: k in params)
        alone = Reader(lambda k: params[k], lambda k: k in params)
        for (a, b), n in zip(pairs * 2, nums * 8):
            code = f"N7 G1 X{a} Y{n} #3 = {b}"
            try:
                want = _evaluated(alone, code, False)
            except InputError as exc:
                with pytest.raises(InputError) as got:
                    _evaluated(shared, code, True)
                assert (got.value.message, got.value.col) == (exc.message, exc.col)
                continue
            assert _evaluated(shared, code, True) == want
    check()


def test_spaces_inside_o_word_keywords_mean_nothing():
    # LinuxCNC ignores spaces outside comments, so 'end sub' is 'endsub' and 'end while' is 'endwhile'
    spaced = ("#1 = 0\no1 while [#1 LT 2]\nG0 X#1\n#1 = [#1 + 1]\no1 end while\n"
              "o<s> sub\nG0 Y#1\no<s> end sub\no<s> call [3]\nM2")
    assert ends(spaced) == ends(spaced.replace("end while", "endwhile").replace("end sub", "endsub"))
    assert ends(spaced) == [(1.0, 0.0, 0.0), (1.0, 3.0, 0.0)]           # X0 from X0 does not move


def test_g52_and_g92_suspend_restore_follow_linuxcnc():
    # LinuxCNC: G92 X1 at X5 makes the offset 4; G92.2 zeroes the offsets but #5211 keeps 4 and #5210
    # reads 0; G92.3 applies #5211 again; G52 X10 sets the offset itself; G92.1 zeroes offsets and
    # parameters. G52 takes program units (G20: inches).
    got = ends("G21\nG0 X5\nG92 X1\nG0 X0\nG92.2\nG0 X0\nG0 Y#5211 Z#5210\nG92.3\nG0 X0 Z#5210\n"
               "G52 X10\nG0 X0\nG0 Y#5211\nG92.1\nG0 X0 Y#5211 Z#5210\nG20 G52 X1\nG0 X0\nM2")
    assert got == [(5.0, 0.0, 0.0), (4.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 4.0, 0.0), (4.0, 4.0, 1.0),
                   (10.0, 4.0, 1.0), (10.0, 10.0, 1.0), (0.0, 0.0, 0.0), (25.4, 0.0, 0.0)]
    with pytest.raises(InputError, match="G52 needs at least one axis word"):
        parse_text("G52\nM2")


def test_g28_1_and_g30_1_store_the_current_machine_position():
    # LinuxCNC: G28.1 / G30.1 store the absolute (machine) position in #5161-#5163 / #5181-#5183; G28 / G30
    # then return there. G55 shifts the program frame by (100, 0, 0), not the stored machine position.
    got = ends("G21\nG10 L2 P2 X100\nG0 X5 Y6 Z7\nG28.1\nG0 X1 Y2 Z3\nG30.1\nG0 X0 Y0 Z0\nG28\nG30\n"
               "G55\nG0 X#5161 Y#5182 Z#5183\nM2")
    assert got == [(5.0, 6.0, 7.0), (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), (5.0, 6.0, 7.0), (1.0, 2.0, 3.0),
                   (105.0, 2.0, 3.0)]


def test_computed_o_word_numbers_in_call():
    # LinuxCNC evaluates O[expr] call and O#n call when the call runs
    subs = "o100 sub\nG0 X#1\no100 endsub\no2 sub\nG0 Y#1\no2 endsub\n"
    assert ends(subs + "#2 = 10\nO[#2 * 10] call [5]\n#<n> = 2\no#<n> call [3]\nM2") == \
        [(5.0, 0.0, 0.0), (5.0, 3.0, 0.0)]
    with pytest.raises(InputError, match="not a whole number"):
        parse_text(subs + "O[2.5] call\nM2")
    with pytest.raises(InputError, match="works only with call"):
        parse_text("O[1] sub\nO[1] endsub\nM2")
