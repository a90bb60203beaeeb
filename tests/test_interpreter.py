"""Modal interpreter rules, each against hand-derived expected values (machine coordinates in mm, feeds in mm/s)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnc.config import machine_from_dict
from cnc.errors import InputError
from cnc.gcode import Diagnostics, iter_items, parse_file, parse_text
from cnc.geometry import Arc, Dwell, Line, Stop

INCH = 25.4


def items(text: str, machine=None, **kw):
    return parse_text(text, machine, **kw).items


def moves(text: str, machine=None, **kw):
    return [it for it in items(text, machine, **kw) if not isinstance(it, (Dwell, Stop))]


def ends(text: str, machine=None, **kw):
    return [tuple(np.round(m.end, 9)) for m in moves(text, machine, **kw)]


def err(text: str, machine=None, **kw) -> InputError:
    with pytest.raises(InputError) as e:
        parse_text(text, machine, file="t.nc", **kw)
    assert e.value.file == "t.nc"
    return e.value


# --- positions, units, distance modes ------------------------------------------------------------

def test_start_position_and_rapid_feed_from_machine():
    m = machine_from_dict({"axes": {"start_mm": [1.0, 2.0, 3.0]}, "motion": {"rapid_feed_mm_s": 250.0}})
    (seg,) = moves("G0 X5", m)
    assert isinstance(seg, Line) and seg.rapid
    assert seg.start.tolist() == [1.0, 2.0, 3.0] and seg.end.tolist() == [5.0, 2.0, 3.0]
    assert seg.feed == 250.0


def test_feed_is_per_minute_in_and_mm_per_s_stored():
    (seg,) = moves("G1 X10 F600")
    assert seg.feed == 10.0 and not seg.rapid


def test_absurd_feed_is_stored_unclamped():
    (seg,) = moves("G1 X1 F9991300.0")
    assert seg.feed == pytest.approx(9991300.0 / 60)


def test_inch_converts_positions_and_feeds():
    (seg,) = moves("G20\nG1 X1 Y-2 F10")
    assert seg.end.tolist() == [INCH, -2 * INCH, 0.0]
    assert seg.feed == pytest.approx(10 * INCH / 60)


def test_feed_word_uses_units_before_the_blocks_g20_like_linuxcnc():
    # LinuxCNC executes F before G20/G21 within a block: F10 here is 10 mm/min, X1 is one inch
    (seg,) = moves("G20 G1 X1 F10")
    assert seg.feed == pytest.approx(10 / 60)
    assert seg.end[0] == INCH


def test_incremental_and_back():
    assert ends("G91\nG1 X1 Y1 F60\nX1\nG90 X0") == [(1, 1, 0), (2, 1, 0), (0, 1, 0)]


def test_modal_motion_continuation():
    segs = moves("G1 X1 F60\nY1\nZ1\nG0 X0\nY0")
    assert [s.rapid for s in segs] == [False, False, False, True, True]
    assert [tuple(s.end) for s in segs] == [(1, 0, 0), (1, 1, 0), (1, 1, 1), (0, 1, 1), (0, 0, 1)]


def test_zero_length_moves_are_dropped():
    assert moves("G1 X0 Y0 F60\nG0 Z0") == []


def test_axis_words_need_a_motion_mode():
    e = err("X1")
    assert e.line == 1 and e.col == 1 and "motion mode" in e.message


# --- offsets --------------------------------------------------------------------------------------

def _offsets_machine():
    return machine_from_dict({"offsets": {"G54": [10.0, 0.0, 0.0], "G55": [0.0, 20.0, -5.0],
                                          "G28": [1.0, 2.0, 30.0], "G30": [-1.0, -2.0, 40.0]},
                              "tools": {"1": 25.0, "2": 50.0}})


def test_work_offsets_from_machine_config():
    assert ends("G0 X1\nG55 X1 Y1 Z1\nG54 X0", _offsets_machine()) == [(11, 0, 0), (1, 21, -4), (10, 21, -4)]


def test_g92_sets_program_origin_and_g92_1_clears():
    # at machine X11 (program X1 in G54), G92 X0 makes here program zero; X5 is then machine 16
    assert ends("G0 X1\nG92 X0\nG0 X5\nG92.1\nG0 X5", _offsets_machine()) == [(11, 0, 0), (16, 0, 0), (15, 0, 0)]


def test_g53_is_machine_coordinates_for_one_block():
    assert ends("G0 X1\nG53 G0 X2\nX3", _offsets_machine()) == [(11, 0, 0), (2, 0, 0), (13, 0, 0)]


def test_g53_incremental_is_an_error():
    e = err("G91\nG53 G0 X1")
    assert e.line == 2 and "G53" in e.message


def test_tool_length_offsets():
    m = _offsets_machine()
    # G43 H1: Z machine = Z program + 25; G49 cancels; bare G43 uses the tool in the spindle (T2 M6)
    assert ends("G0 X0 Z0\nG43 H1 Z0\nG49 Z0\nT2 M6\nG43 Z1", m) == [(10, 0, 0), (10, 0, 25), (10, 0, 0),
                                                                  (10, 0, 51)]


def test_missing_tool_has_zero_length():
    assert ends("G43 H7 G0 Z1", _offsets_machine()) == [(0, 0, 1)]


def test_g28_goes_through_the_intermediate_point_to_home():
    segs = moves("G0 X5 Y5 Z5\nG28 X6 Z6", _offsets_machine())
    # G54 X offset 10: intermediate program (6, ., 6) = machine (16, 5, 6); then X, Z home (1, ., 30)
    assert [tuple(s.end) for s in segs[1:]] == [(16, 5, 6), (1, 5, 30)]
    assert all(s.rapid for s in segs)


def test_g28_incremental_z0_goes_straight_home_in_z():
    segs = moves("G0 X5 Y5 Z5\nG28 G91 Z0", _offsets_machine())
    assert [tuple(s.end) for s in segs[1:]] == [(15, 5, 30)]


def test_g28_without_axes_and_g30():
    assert ends("G28", _offsets_machine()) == [(1, 2, 30)]
    assert ends("G30", _offsets_machine()) == [(-1, -2, 40)]


def test_g28_with_motion_word_is_an_error():
    assert "both use the axis words" in err("G1 G28 X1 F60").message


# --- markers, modes ------------------------------------------------------------------------------

def test_dwell_stops_and_tool_change():
    got = items("G4 P0.5\nT3 M6\nM0\nM1\nG1 X1 F60\nM30\nG1 X99")
    assert got[0] == Dwell(0.5, 1)
    assert [(s.code, s.line) for s in got if isinstance(s, Stop)] == [("M6", 2), ("M0", 3), ("M1", 4), ("M30", 6)]
    assert tuple(got[4].end) == (1, 0, 0) and len(got) == 6        # nothing after M30 is read


def test_m2_ends_the_program():
    got = items("G0 X1\nM2\nthis is not G-code")
    assert isinstance(got[-1], Stop) and got[-1].code == "M2"


def test_g4_needs_p():
    assert "P" in err("G4").message


def test_messages_and_stop_message():
    p = parse_text("(MSG, insert part)\nM0\nG0 X1 (msg,second)")
    assert p.messages == ["insert part", "second"]
    assert p.items[0] == Stop("M0", 2, "insert part")


def test_path_control_modes_recorded_on_segments():
    segs = moves("G61 G1 X1 F60\nG61.1 X2\nG64 P0.01 Q0.02 X3\nG64 X4\nG20 G64 P0.001 X1")
    assert [s.blend.mode for s in segs] == ["G61", "G61.1", "G64", "G64", "G64"]
    assert (segs[2].blend.p, segs[2].blend.q) == (0.01, 0.02)
    assert segs[3].blend.p is None
    assert segs[4].blend.p == pytest.approx(0.001 * INCH)


def test_accepted_no_op_codes():
    assert ends("G17 G21 G40 G49 G80 G90 G94 G97 G98\nS1000 M3\nM4\nM5\nM7 M8\nM9\nT1\nG0 X1") == [(1, 0, 0)]


def test_block_delete_n_numbers_and_tape_markers():
    assert ends("%\nN10 G0 X1\n/G0 X5\nN20 Y2\n%\nG0 X99") == [(1, 0, 0), (1, 2, 0)]
    assert ends("/G0 X5", block_delete=False) == [(5, 0, 0)]


def test_n_word_must_come_first():
    e = err("G0 N10 X1")
    assert e.col == 4 and "first" in e.message


# --- rejections -----------------------------------------------------------------------------------

@pytest.mark.parametrize("text, col, needle", [
    ("G1 X1 X2 F60", 7, "X word given twice"),
    ("G0 G1 X1", 4, "same modal group"),
    ("G17 G18", 5, "same modal group"),
    ("M3 M4", 4, "same modal group"),
    ("G13 X1", 1, "unknown G code G13"),
    ("M123", 1, "unknown M code M123"),
    ("G93 G1 X1", 8, "F word missing with inverse time g1 move"),
    ("G81 X1 Y1 Z-1 R1", 5, "Cannot feed with zero feed rate"),
    ("G74 X1 Z-1 R1", 1, "G74 is not supported yet"),
    ("G41 D1", 5, "tool 1 is not in the tool table"),
    ("G41.1", 1, "G41.1 needs D"),
    ("M98 P100", 5, "no O100 subprogram"),
    ("G81 X0 Y0 Z-1 R0 A90 F12", 18, "Cannot put an A in canned cycle"),
    ("G1 X1 e3 F1", 7, "E word not used"),
    ("E5 G1 X1 F1", 1, "E word not used"),
    ("G0 G13 X1", 4, "unknown G code G13"),
    ("G1 X1e3 F1", 6, "exponent notation"),
    ("O100 sub", 1, "O100 sub without O100 endsub"),
    ("G1 X#<a>", 5, "#<a> is not defined"),
    ("G1 X[1", 5, "unclosed '['"),
    ("G1 X[1/0]", 7, "division by zero"),
    ("G1 X[SQRT[-1]]", 6, "SQRT of a negative number"),
    ("G1 X[1 FOO 2]", 8, "unknown operator"),
    ("G1 X[BAR[2]]", 6, "unknown word or function"),
    ("G1 X1O Y5", 6, "letter O typed for a zero"),
    ("G1 X1 P2 F60", 7, "P word not used"),
    ("G0 X1 H1", 7, "H word not used"),
    ("G1 X1", 4, "feed rate 0"),
    ("G5.3", 1, "without a G5.2"),
    ("G1.55 X1", 1, "not a valid G code"),
])
def test_rejections_name_line_column_and_rule(text, col, needle):
    e = err("G21\n" + text)
    assert needle in e.message, e.message
    assert (e.line, e.col) == (2, col), str(e)
    assert e.rule


def test_lenient_turns_unknown_m_codes_into_warnings():
    d = Diagnostics()
    got = list(iter_items(["M123", "G0 X1"], file="x.nc", lenient=True, diagnostics=d))
    assert len(got) == 1 and len(d.warnings) == 1 and "M123" in d.warnings[0] and "x.nc:1" in d.warnings[0]
    assert "not supported" in err("G74 X1 Z-1 R1", lenient=True).message   # refused codes stay errors


def test_lenient_feed_before_f_uses_max_feed_with_warning():
    m = machine_from_dict({"motion": {"max_feed_mm_s": 42.0}})
    p = parse_text("G1 X1\nX2 F60", m, lenient=True)
    assert [s.feed for s in p.items] == [42.0, 1.0] and len(p.warnings) == 1


# --- arcs -----------------------------------------------------------------------------------------

def arc(text: str, machine=None) -> Arc:
    segs = moves(text, machine)
    assert isinstance(segs[-1], Arc)
    return segs[-1]


def test_ijk_arc_closed_form():
    a = arc("G0 X10 Y0\nG3 X0 Y10 I-10 J0 F60")       # quarter circle about the origin, CCW
    assert a.center[:2].tolist() == [0.0, 0.0]
    assert a.radius == 10.0 and not a.clockwise
    assert a.length == pytest.approx(10 * math.pi / 2, rel=1e-12)
    mid = a.point(a.length / 2)[0]
    assert mid[:2] == pytest.approx([10 / math.sqrt(2)] * 2, abs=1e-12)


def test_cw_arc_goes_the_other_way():
    a = arc("G0 X10 Y0\nG2 X0 Y10 I-10 J0 F60")       # 3/4 circle clockwise
    assert a.length == pytest.approx(10 * 3 * math.pi / 2, rel=1e-12)
    assert a.point(a.length / 3)[0][:2] == pytest.approx([0.0, -10.0], abs=1e-9)


def test_missing_centre_word_is_zero_in_incremental_mode():
    a = arc("G0 X10\nG2 X-10 I-10 F60")
    assert a.center[:2].tolist() == [0.0, 0.0]


def test_absolute_centre_g90_1():
    m = machine_from_dict({"offsets": {"G54": [100.0, 0.0, 0.0]}})
    a = arc("G90.1\nG0 X10 Y0\nG3 X0 Y10 I0 J0 F60", m)
    assert a.center[:2].tolist() == [100.0, 0.0]
    assert "absolute-centre" in err("G90.1\nG0 X10\nG3 X0 Y10 I0 F60").message


def test_r_arcs_short_and_long():
    short = arc("G0 X10\nG3 X0 Y10 R10 F60")         # <= 180 deg: centre at origin
    assert short.center[:2] == pytest.approx([0, 0], abs=1e-12)
    long = arc("G0 X10\nG3 X0 Y10 R-10 F60")         # > 180 deg: centre at (10, 10)
    assert long.center[:2] == pytest.approx([10, 10], abs=1e-12)
    assert long.length == pytest.approx(10 * 3 * math.pi / 2, rel=1e-12)
    cw = arc("G0 X10\nG2 X0 Y10 R10 F60")            # clockwise short: centre at (10, 10)
    assert cw.center[:2] == pytest.approx([10, 10], abs=1e-12)


def test_r_arc_semicircle_within_tolerance():
    a = arc("G0 X0\nG2 X20 R9.9995 F60")             # half chord 10 exceeds R by 0.5 um: a semicircle
    assert a.center[:2] == pytest.approx([10, 0], abs=1e-9)


def test_r_arc_errors():
    assert "too small" in err("G0 X0\nG2 X20 R9 F60").message
    assert "equal to the start" in err("G0 X1\nG2 X1 Y0 R5 F60").message
    assert "needs an X or Y end point" in err("G2 Z1 R5 F60").message


def test_full_circle_and_turns():
    full = arc("G0 X10\nG2 I-10 F60")
    assert full.length == pytest.approx(2 * math.pi * 10, rel=1e-12)
    three = arc("G0 X10\nG3 I-10 P3 F60")
    assert three.length == pytest.approx(3 * 2 * math.pi * 10, rel=1e-12)
    assert "whole number" in err("G0 X10\nG3 I-10 P1.5 F60").message


def test_helix():
    a = arc("G0 X10\nG3 X-10 Z5 I-10 F60")
    assert a.end.tolist() == [-10.0, 0.0, 5.0]
    assert a.length == pytest.approx(math.hypot(10 * math.pi, 5), rel=1e-12)


def test_arcs_in_g18_and_g19():
    zx = arc("G18\nG0 Z10 X0\nG3 Z0 X10 K-10 I0 F60")   # ZX plane: CCW about +Y takes +Z to +X
    assert zx.plane == 1 and zx.center.tolist() == [0.0, 0.0, 0.0]
    assert zx.length == pytest.approx(5 * math.pi, rel=1e-12)
    yz = arc("G19\nG0 Y10 Z0\nG3 Y0 Z10 J-10 F60")      # YZ plane: CCW about +X takes +Y to +Z
    assert yz.plane == 0 and yz.length == pytest.approx(5 * math.pi, rel=1e-12)
    assert "K word in a G17" in err("G0 X10\nG2 X-10 I-10 K0 F60").message
    assert "J word in a G18" in err("G18\nG2 X1 J1 F60").message
    assert "I word in a G19" in err("G19\nG2 Y1 I1 F60").message


def test_modal_arc_continuation():
    segs = moves("G0 X10\nG3 X0 Y10 I-10 F60\nX-10 Y0 I0 J-10")
    assert isinstance(segs[-1], Arc) and not segs[-1].clockwise
    assert segs[-1].center[:2].tolist() == [0.0, 0.0]


def test_radius_mismatch_rule_is_linuxcnc_three_regions():
    # LinuxCNC's rule (tests/interp/bad/README.arc-radius-tolerance): tol = 2 * 0.01 mm * sqrt(2) in G21;
    # an error if abs_err > 100 tol, or abs_err > tol and rel_err > 0.1 %. The old rule here (2 um and
    # 0.1 %, both) refused arcs LinuxCNC accepts.
    tol = 2 * 0.01 * 2 ** 0.5
    # small region (r < tol / 0.001 = 28.28 mm): only the absolute tolerance counts
    arc(f"G0 X1\nG3 X{-1 - 0.99 * tol:.6f} I-1 F60")          # 28 um on r = 1 mm: a spiral, accepted
    e = err(f"G0 X1\nG3 X{-1 - 1.01 * tol:.6f} I-1 F60")
    assert e.line == 2 and e.message.startswith("Radius to end of arc differs from radius to start: "
                                                "start=(X1.0000,Y0.0000) center=(X0.0000,Y0.0000) "
                                                "end=(X-1.0286,Y0.0000) r1=1.0000 r2=1.0286 abs_err=0.02857")
    # middle region: the relative tolerance counts
    arc("G0 X100\nG3 X-100.099 I-100 F60")                     # 99 um on r = 100 mm: 0.099 %
    assert "rel_err=0.1099%" in err("G0 X100\nG3 X-100.11 I-100 F60").message
    # inch: tol = 2 * 0.001 in * sqrt(2), in program units
    arc("G20 G0 X1\nG3 X-1.0028 I-1 F60")
    assert "abs_err=0.0029" in err("G20 G0 X1\nG3 X-1.0029 I-1 F60").message
    # a machine-config tolerance (mm) replaces LinuxCNC's default
    tight = machine_from_dict({"motion": {"arc_radius_tolerance": 0.001}})
    assert "differs" in err("G0 X1\nG3 X-1.0011 I-1 F60", tight).message
    arc("G0 X1\nG3 X-1.0009 I-1 F60", tight)


def test_arc_centre_errors():
    assert "both R and I/J/K" in err("G2 X1 I1 R1 F60").message
    assert "without a centre" in err("G2 X1 F60").message
    assert "zero-radius" in err("G2 X0 I0 J0 F60").message


# --- travel limits --------------------------------------------------------------------------------

def _small():
    return machine_from_dict({"axes": {"min_mm": [-10.0, -10.0, -10.0], "max_mm": [10.0, 10.0, 10.0]}})


def test_line_outside_limits():
    e = err("G0 X5\nG1 Y10.5 F60", _small())
    assert e.line == 2 and e.col == 4 and "travel limits" in e.message and "Y" in e.message


def test_arc_bulging_outside_limits_though_its_ends_are_inside():
    m = _small()
    arc("G0 X-9.5\nG2 X9.5 I9.5 F60", m)                 # semicircle through Y = +9.5
    e = err("G0 X-9.5 Y1\nG2 X9.5 I9.5 F60", m)           # through Y = 10.5
    assert e.line == 2 and "Y reaches 10.5" in e.message


def test_limits_apply_in_machine_coordinates():
    m = machine_from_dict({"axes": {"min_mm": [-10.0, -10.0, -10.0], "max_mm": [10.0, 10.0, 10.0]},
                           "offsets": {"G54": [5.0, 0.0, 0.0]}})
    assert "X reaches 11" in err("G0 X6", m).message


# --- streaming and files --------------------------------------------------------------------------

def test_iter_items_streams():
    read = []

    def lines():
        for i in range(1_000_000):
            read.append(i)
            yield f"G1 X{i % 7 + 1} F600"

    it = iter_items(lines())
    first = [next(it) for _ in range(3)]
    assert len(first) == 3 and len(read) <= 4              # nothing is read ahead


def test_parse_file_errors(tmp_path):
    with pytest.raises(InputError) as e:
        parse_file(tmp_path / "missing.nc")
    assert "cannot read" in e.value.message
    bad = tmp_path / "bad.nc"
    bad.write_bytes(b"G0 X1\nG0 Y\xff2\n")
    with pytest.raises(InputError) as e:
        parse_file(bad)
    assert (e.value.line, e.value.col) == (2, 5) and "UTF-8" in e.value.message
    with pytest.raises(InputError):
        parse_file(tmp_path)


def test_parse_file_bom_and_crlf(tmp_path):
    f = tmp_path / "w.nc"
    f.write_bytes("\ufeffG0 X1\r\nG0 Y2\r\n".encode())
    p = parse_file(f)
    assert p.end.tolist() == [1.0, 2.0, 0.0] and p.file == str(f)


def test_program_summary_fields():
    p = parse_text("G0 X1\nG1 Y2 F60\nG1 X3 F120\nG2 X5 I1 F60")
    assert p.start.tolist() == [0, 0, 0] and p.end.tolist() == [5, 2, 0]
    assert p.feeds == (1.0, 2.0)
    # the final arc is a semicircle of radius 1 about (4, 2), CW from (3, 2): it rises to Y = 3
    assert p.bbox.tolist() == [[0, 0, 0], [5, 3, 0]]


# --- arc helpers against the geometry ------------------------------------------------------------

def test_sweep_and_extremes_agree_with_the_arc_geometry():
    from cnc.gcode.arcs import PLANE_AXES, arc_extremes, sweep_angle
    rng = np.random.default_rng(3)
    for _ in range(100):
        plane = int(rng.integers(0, 3))
        i, j = PLANE_AXES[plane]
        centre = rng.uniform(-5, 5, 3)
        r0 = rng.uniform(0.5, 5)
        r1 = r0 * (1 + rng.uniform(-1e-3, 1e-3))
        a0, a1 = rng.uniform(-4, 4, 2)
        start, end = centre.copy(), centre.copy()
        start[i], start[j] = centre[i] + r0 * math.cos(a0), centre[j] + r0 * math.sin(a0)
        end[i], end[j] = centre[i] + r1 * math.cos(a1), centre[j] + r1 * math.sin(a1)
        end[plane] += rng.uniform(-2, 2)
        cw, turns = bool(rng.integers(0, 2)), int(rng.integers(1, 3))
        seg = Arc(start, end, centre, plane=plane, clockwise=cw, turns=turns, feed=1.0)
        sweep = sweep_angle(start[i], start[j], end[i], end[j], centre[i], centre[j], cw, turns)
        assert sweep == pytest.approx(-seg.sweep if cw else seg.sweep, abs=1e-12)
        lo, hi = arc_extremes(start.tolist(), end.tolist(), centre.tolist(), plane, sweep)
        pts = seg.point(np.linspace(0, seg.length, 20001))
        # the sampled curve lies inside the computed box, and touches it (sampling error < r dtheta^2 / 8)
        assert np.all(pts.min(axis=0) >= np.array(lo) - 1e-9) and np.all(pts.max(axis=0) <= np.array(hi) + 1e-9)
        slack = 1e-6 + abs(r1 - r0)                    # exact for circles; spirals: within |r1 - r0|
        assert pts.min(axis=0) == pytest.approx(lo, abs=slack) and pts.max(axis=0) == pytest.approx(hi, abs=slack)
    circle = Arc([1, 0, 0], [0, 1, 0], [0, 0, 0], plane=2, clockwise=True, feed=1.0)     # 3/4 turn clockwise
    lo, hi = arc_extremes([1, 0, 0], [0, 1, 0], [0, 0, 0], 2, -circle.sweep)
    assert (lo, hi) == ([-1.0, -1.0, 0.0], [1.0, 1.0, 0.0])


def test_block_deleted_message_is_skipped():
    assert parse_text("/(MSG, skipped)\n(MSG, kept)").messages == ["kept"]


def test_lathe_diameter_mode_halves_x_words():
    # G7: every X word is a diameter (LinuxCNC halves it as it reads it, in G90 and G91, on plain lines and
    # expression lines alike); G8 (the default) reads radii again
    got = ends("G18 G21 G0 X10 Z0\nG7\nG1 X10 Z-5 F100\nG0 X[2 * 10]\nG91 G1 X-4\nG90 G8 G0 X10\nG7 G0 X30 Z1\n")
    assert got == [(10, 0, 0), (5, 0, -5), (10, 0, -5), (8, 0, -5), (10, 0, -5), (15, 0, 1)]


def test_m19_orients_the_spindle_with_the_axes_at_rest(tmp_path):
    # LinuxCNC: M19 R<deg> Q<timeout> P<0|1|2> stops the spindle and orients it once motion is done;
    # its canonical calls are ORIENT_SPINDLE(0, R, P) and, with Q, SPINDLE.0.WAIT_ORIENT_COMPLETE(Q)
    from cnc.commands.canon import canon_lines
    from cnc.errors import InputError
    from cnc.geometry import Stop
    text = "G21 F100\nM3 S1000\nG1 X10\nM19 R45 Q2\nG1 X20\nM19 P1\nM2"
    stops = [i for i in parse_text(text).items if isinstance(i, Stop)]
    assert [(s.code, s.line) for s in stops] == [("M19", 4), ("M19", 6), ("M2", 7)]
    path = tmp_path / "m19.ngc"
    path.write_text(text + "\n")
    calls = [c.split("N..... ")[-1] for c in canon_lines(str(path), None, None) if "ORIENT" in c]
    assert calls == ["ORIENT_SPINDLE(0, 45.0000, 0)", "SPINDLE.0.WAIT_ORIENT_COMPLETE(2.0000)",
                     "ORIENT_SPINDLE(0, 0.0000, 1)"]
    for bad, why in (("M19 P3", "must be 0, 1 or 2"), ("M19 Q-1", "must be >= 0"),
                     ("G64 M19 R90", "ambiguous")):
        with pytest.raises(InputError, match=why):
            parse_text(f"G21\n{bad}\nM2")
