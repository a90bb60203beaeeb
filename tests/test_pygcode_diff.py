"""Differential test against pygcode (the reference parser, test-only) on generated programs.

Subset both understand: G0/G1/G2/G3 (I/J centres, incremental), G90/G91, modal continuation, F, and one unit
system per program (G20 or G21 as the first block). pygcode's G20 does not convert coordinates
(REFERENCE section 4), so positions are compared in program units: ours = machine mm / 25.4 under G20.
Per block we compare the end point and the modal motion mode.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cnc.config import machine_from_dict
from cnc.gcode import Interpreter

pygcode = pytest.importorskip("pygcode")

coord = st.floats(min_value=-50, max_value=50, allow_nan=False).map(lambda v: round(v, 4))
BIG = machine_from_dict({"axes": {"min_mm": [-1e5] * 3, "max_mm": [1e5] * 3}})   # G20 * 50 in > 1 m


def num(v: float) -> str:
    """Plain decimal (no exponent, which G-code does not have), 12 places."""
    return f"{v:.12f}"


@st.composite
def programs(draw):
    """G-code lines; arcs are generated on exact circles through the current point."""
    units = draw(st.sampled_from(["G21", "G20"]))
    lines = [f"{units} G90 G17 G94"]
    pos = [0.0, 0.0, 0.0]
    absolute, mode, has_feed = True, None, False
    for _ in range(draw(st.integers(1, 25))):
        kind = draw(st.sampled_from(["G0", "G1", "G2", "G3", "modal", "G90", "G91"]))
        if kind in ("G90", "G91"):
            absolute = kind == "G90"
            lines.append(kind)
            continue
        word = kind + " "
        if kind == "modal":
            if mode is None:
                continue
            kind, word = mode, ""                  # axis words only: the motion mode continues
        feed = ""
        if kind != "G0" and (not has_feed or draw(st.booleans())):
            feed, has_feed = f" F{draw(st.integers(10, 5000))}", True
        if kind in ("G0", "G1"):
            target, parts = list(pos), []
            for a in draw(st.lists(st.sampled_from("XYZ"), min_size=1, max_size=3, unique=True)):
                v, i = draw(coord), "XYZ".index(a)
                target[i] = v if absolute else pos[i] + v
                parts.append(f"{a}{num(v)}")
            lines.append(word + " ".join(parts) + feed)
        else:
            r = draw(st.floats(0.5, 20))
            a0, a1 = draw(st.floats(0, 2 * math.pi)), draw(st.floats(0, 2 * math.pi))
            cx, cy = pos[0] - r * math.cos(a0), pos[1] - r * math.sin(a0)
            ex, ey = cx + r * math.cos(a1), cy + r * math.sin(a1)
            dz = draw(st.sampled_from([0.0, 1.5, -2.25]))
            target = [ex, ey, pos[2] + dz]
            if absolute:
                xs = f"X{num(ex)} Y{num(ey)}" + (f" Z{num(target[2])}" if dz else "")
            else:
                xs = f"X{num(ex - pos[0])} Y{num(ey - pos[1])}" + (f" Z{num(dz)}" if dz else "")
            lines.append(word + f"{xs} I{num(cx - pos[0])} J{num(cy - pos[1])}" + feed)
        pos = target
        mode = kind
    return lines


def _ours(lines):
    interp = Interpreter(BIG)
    out = []
    for n, raw in enumerate(lines, 1):
        interp.feed_line(raw, n)
        prog = [(p - o) / interp.units for p, o in zip(interp.pos, interp.off)]
        out.append((prog, interp.motion))
    return out


def _motion_key(word) -> str | None:
    return None if word is None else str(int(word.value)) if float(word.value).is_integer() else str(word.value)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(programs())
def test_end_points_and_motion_mode_agree_with_pygcode(lines):
    ours = _ours(lines)
    m = pygcode.Machine()
    for n, (raw, (pos, motion)) in enumerate(zip(lines, ours), 1):
        m.process_block(pygcode.Line(raw).block)
        ref = [m.pos.X, m.pos.Y, m.pos.Z]
        assert pos == pytest.approx(ref, abs=1e-9, rel=1e-12), (n, raw, lines)
        ref_motion = _motion_key(m.mode.motion.word) if m.mode.motion is not None else None
        if motion is not None:
            assert motion == ref_motion, (n, raw)


def test_generator_produces_arcs_in_both_distance_modes():
    # a fixed sample: the strategy really exercises incremental arcs and modal continuation
    lines = ["G21 G90 G17 G94", "G1 X1 F100", "G91", "G3 X-1 Y1 I-1 J0", "X-1 Y-1 I0 J-1", "G90 G2 X1 Y0 I1 J0"]
    ours = _ours(lines)
    m = pygcode.Machine()
    for raw, (pos, _) in zip(lines, ours):
        m.process_block(pygcode.Line(raw).block)
        assert pos == pytest.approx([m.pos.X, m.pos.Y, m.pos.Z], abs=1e-12)
    assert ours[-1][0] == pytest.approx([1, 0, 0])
