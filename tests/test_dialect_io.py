"""LinuxCNC's I/O and override M codes (M48-M53, M61, M62-M68, M66), its writable probe parameters and
its predefined named parameters, against LinuxCNC's documented rules (G-code reference, M-codes and
"Predefined named parameters"): the path a program describes is unchanged by output and override codes,
M66 is a queue buster (the motion stops), and each refused form names the rule LinuxCNC's interpreter
checks."""

from __future__ import annotations

import numpy as np
import pytest

from cnc.errors import InputError
from cnc.gcode import Diagnostics, iter_items, parse_text
from cnc.gcode.tooltable import parse_tool_table
from cnc.geometry import Dwell, Line, Stop

BASE = "G21 G90 F600\nG1 X10\nG1 Y10\nG1 X0\nM2\n"


def run(text: str, **kw):
    """(items, printed values) of a program; ``(PRINT, ...)`` lines give the values read."""
    d = Diagnostics()
    items = list(iter_items(text.split("\n"), file="t.ngc", diagnostics=d, **kw))
    values = [float(v) for line in d.printed for v in line.split()]
    return items, values


def path(items):
    return [(tuple(it.start), tuple(it.end)) for it in items if isinstance(it, Line)]


def err(text: str, **kw) -> InputError:
    with pytest.raises(InputError) as e:
        parse_text(text, file="t.ngc", **kw)
    return e.value


def test_outputs_and_overrides_leave_the_path_and_its_stops_alone():
    coded = ("G21 G90 F600\nM62 P1\nG1 X10\nM64 P2\nM68 E0 Q45.5\nG1 Y10\nM67 E1 Q2\nM65 P2\nM63 P1\n"
             "M48\nM49\nM50 P0\nM51 P1\nM52 P1\nM53 P0\nG1 X0\nM2\n")
    plain, _ = run(BASE)
    items, _ = run(coded)
    assert path(items) == path(plain)
    assert [type(it) for it in items] == [type(it) for it in plain]


def test_m_number_followed_by_e_is_an_e_word_not_an_exponent():
    items, _ = run("G21 F600\nm66e0l0\nm68e2q10\nG1 X1\nM2\n")
    assert [it.code for it in items if isinstance(it, Stop)] == ["M66", "M2"]
    assert "exponent" in err("G1 X1e3 F100\n").message      # after an axis word it still is


def test_m66_stops_the_motion_between_the_moves():
    items, _ = run("G21 F600\nG1 X10\nM66 P0 L0\nG1 X20\nM2\n")
    kinds = [type(it).__name__ if not isinstance(it, Stop) else it.code for it in items]
    assert kinds == ["Line", "M66", "Line", "M2"]


@pytest.mark.parametrize("mode, waits, result", [(0, 0.0, 0.0), (4, 0.0, 0.0), (1, 2.5, -1.0),
                                                 (2, 2.5, -1.0), (3, 2.5, -1.0)])
def test_m66_on_a_machine_whose_inputs_stay_low(mode, waits, result):
    """Inputs read 0 and never change: wait-for-low and immediate succeed at once (#5399 = the input,
    0); a rise, fall or high never comes, so the wait ends at the Q timeout with #5399 = -1."""
    items, printed = run(f"G21 F600\nM66 P3 L{mode} Q2.5\n(PRINT,#5399)\nG1 X1\nM2\n")
    assert sum(it.seconds for it in items if isinstance(it, Dwell)) == waits
    assert printed == [result]


@pytest.mark.parametrize("block, rule", [
    ("M66 P1 E1", "Both digital and analog"),
    ("M66 P1 L3", "Zero timeout"),
    ("M66 E0 L1 Q1", "Analog input with wait not immediate"),
    ("M66 L0", "missing P and E"),
    ("M62", "No valid P word with M62"),
    ("M68 Q3", "Invalid analog index with M68"),
    ("M61", "non-negative Q-word"),
    ("M64 P1 M68 E0 Q1", "same modal group"),
    ("M48 M49", "same modal group"),
    ("G1 X1 E2", "E word not used"),
])
def test_refused_forms(block, rule):
    e = err(f"G21 F600\n{block}\nM2\n")
    assert rule in e.message and e.line == 2


def test_io_codes_are_refused_with_cutter_compensation_on():
    table = parse_tool_table("T1 P1 D2\n")
    e = err("G21 F600 T1 M6\nG41 D1\nG1 X10\nM62 P0\nG1 Y10\nG40\nM2\n", tool_table=table)
    assert e.line == 4 and "cutter radius compensation" in e.message


def test_m61_loads_a_tool_without_a_tool_change():
    table = parse_tool_table("T3 P1 D6 Z10\nT7 P2 D4 Z20\n")
    d = Diagnostics()
    from cnc.gcode.interpreter import Interpreter
    from cnc.gcode.program import _run
    interp = Interpreter(None, file="t.ngc", diagnostics=d, tool_table=table)
    src = "G21 F600\nM61 Q7\n(PRINT,#<_current_tool> #5400 #5403)\nG43\nG1 X1 Z0\nM2\n"
    items = list(_run(interp, src.split("\n")))
    assert [float(v) for v in d.printed[0].split()] == [7.0, 7.0, 20.0]
    assert [it.code for it in items if isinstance(it, Stop)] == ["M2"]          # no M6 stop
    (line,) = [it for it in items if isinstance(it, Line)]
    assert np.allclose(line.end, [1.0, 0.0, 20.0])                              # G43: tool 7's Z offset
    e = err("G21\nM61 Q9\nM2\n", tool_table=table)
    assert "not found in the tool table" in e.message and e.line == 2


def test_probe_results_are_writable_and_the_position_is_not():
    """LinuxCNC refuses writes to #5021-#5029, #5400-#5413 and #5420-#5428 only: a probing loop may
    set #5070 itself, and the next probe move replaces it."""
    _, printed = run("G21 F600\nG0 Z10\n#5070=1\n#5063=-4\n(PRINT,#5070 #5063)\nG38.2 Z-5\n(PRINT,#5070 #5063)\nM2\n")
    assert printed == [1.0, -4.0, 1.0, 0.0]           # the probe trips at the surface, machine Z 0
    for key in (5021, 5400, 5420, 5428):
        assert "read-only" in err(f"#{key}=1\nM2\n").message


def test_predefined_named_parameters_follow_the_modal_state():
    src = ("G20 G91 G93 G99 G90.1 M4 S300 M7\nM50 P0\nM52 P1\n"
           "(PRINT,#<_imperial> #<_incremental> #<_inverse_time> #<_units_per_minute> #<_retract_r_plane> "
           "#<_ijk_absolute_mode> #<_spindle_on> #<_spindle_cw> #<_mist> #<_flood> #<_feed_override> "
           "#<_adaptive_feed> #<_speed_override> #<_task> #<_call_level> #<_ccomp>)\n"
           "G21 G90 G94 G98 M3 M8 F60\nG0 X2 Y3 Z4\nM48\n"
           "(PRINT,#<_metric> #<_absolute> #<_units_per_minute> #<_retract_old_z> #<_spindle_cw> #<_flood> "
           "#<_feed_override> #<_abs_x> #<_abs_y> #<_abs_z>)\nM2\n")
    _, printed = run(src)
    assert printed == [1, 1, 1, 0, 1, 1, 1, 0, 1, 0, 0, 1, 1, 1, 0, 400,
                       1, 1, 1, 1, 1, 1, 1, 2, 3, 4]


def test_call_level_counts_the_o_calls():
    _, printed = run("o<inner> sub\n(PRINT,#<_call_level>)\no<inner> endsub\n(PRINT,#<_call_level>)\n"
                     "o<inner> call\nM2\n")
    assert printed == [0.0, 1.0]


def test_g96_changes_the_spindle_only():
    """G96 D S: S is a surface speed, D the rev/min cap; no axis moves with the spindle, so the path is
    the one G97 gives, and the mode is LinuxCNC's #<_spindle_css_mode>."""
    body = "G1 X10 F600\nG2 X20 R5\nG1 Y5\n(PRINT,#<_spindle_css_mode> #<_spindle_rpm_mode>)\nM2\n"
    css, p_css = run("G21 G96 D2500 S200 M3\n" + body)
    rpm, p_rpm = run("G21 G97 S1000 M3\n" + body)
    assert [(type(a), tuple(getattr(a, "end", ()))) for a in css] == \
        [(type(b), tuple(getattr(b, "end", ()))) for b in rpm]
    assert p_css == [1.0, 0.0] and p_rpm == [0.0, 1.0]


def test_g96_canonical_call_and_synchronized_moves():
    from cnc.gcode.canon import Canon
    from cnc.gcode.interpreter import Interpreter
    from cnc.gcode.program import _run
    out: list[str] = []
    interp = Interpreter(None, file="t.ngc", canon=Canon(out.append))
    interp.canon.begin(interp)
    list(_run(interp, "G21 G96 D2500 S200 M3\nG97 S900\nM2\n".split("\n")))
    modes = [line.split(None, 2)[2] for line in out if "SET_SPINDLE_MODE" in line]
    assert modes[:2] == ["SET_SPINDLE_MODE(0 2500.0000)", "SET_SPINDLE_MODE(0 0.0000)"]
    e = err("G21 G96 S200 M3\nG33 Z-1 K1\nM2\n")
    assert e.line == 2 and "G97" in e.message


# --- M70-M73: the modal state saved and restored (LinuxCNC's "M70-M73" section) -------------------

STATE = "(PRINT,#<_metric> #<_absolute> #<_feed> #<_rpm> #<_plane> #<_spindle_on> #<_flood>)\n"


def test_m70_m72_restore_at_the_top_level_and_m71_forgets():
    src = ("G21 G90 G17 F200 S1200 M3 M8\nM70\nG20 G91 G18\nF5 S120 M5 M9\n" + STATE + "M72\n" + STATE
           + "G91 F7\nM72\n" + STATE + "M71\nM2\n")
    _, p = run(src)
    assert p[0:7] == [0, 0, 5, 120, 180, 0, 0]
    assert p[7:14] == [1, 1, 200, 1200, 170, 1, 1]
    assert p[14:21] == p[7:14]                      # M72 leaves the state saved: a second restore works
    e = err("G21 F10\nM70\nM71\nM72\nM2\n")
    assert e.line == 4 and "M70/M73" in e.message


def test_m73_restores_when_the_subroutine_returns():
    src = ("o<sub> sub\nM73\nG20 G91\nF5 S300\nG64 P0.5\n" + STATE + "o<sub> endsub\n"
           "G21 G90 F200 S2500 G61\no<sub> call\n" + STATE + "G1 X1\nG1 Y1\nM2\n")
    items, p = run(src)
    assert p[:4] == [0, 0, 5, 300] and p[7:11] == [1, 1, 200, 2500]
    lines = [it for it in items if isinstance(it, Line)]
    assert all(it.blend.mode == "G61" for it in lines)             # the path mode came back too
    assert lines[0].feed == pytest.approx(200 / 60)                 # F200 mm/min, in mm/s


def test_m73_restores_g64_tolerance_in_the_saved_units():
    src = ("o<sub> sub\nM73\nG21 G64 P0.2\no<sub> endsub\nG20 G64 P0.001 F10\no<sub> call\nG1 X1\nM2\n")
    items, _ = run(src)
    (line,) = [it for it in items if isinstance(it, Line)]
    assert line.blend.mode == "G64" and line.blend.p == pytest.approx(0.0254)
    assert line.end[0] == pytest.approx(25.4)                       # G20 back in force
