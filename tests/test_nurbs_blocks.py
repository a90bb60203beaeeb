"""NURBS blocks: Fanuc G06.2 and LinuxCNC G5.2/G5.3, checked against the quarter circle, an independent de Boor
evaluation written here, and every format rule; plus the committed butterfly sample."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cnc.config import machine_from_dict
from cnc.errors import InputError
from cnc.gcode import parse_file, parse_text
from cnc.geometry import Line, Nurbs

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(__file__).resolve().parents[2] / "shared"
INCH = 25.4

QUARTER = """G00 X10. Y0.
G06.2 P3 K0. X10. Y0. R1. F600.
K0. X10. Y10. R0.70710678
K0. X0. Y10. R1.
K1.
K1.
K1.
G01 X0. Y20.
"""


def de_boor_rational(u: float, degree: int, points, weights, knots) -> np.ndarray:
    """Rational B-spline point by de Boor's algorithm in homogeneous coordinates (independent of scipy)."""
    knots = np.asarray(knots, float)
    p = degree
    n = len(points)
    k = int(np.searchsorted(knots, u, side="right") - 1)
    k = min(max(k, p), n - 1)
    h = np.column_stack([np.asarray(points, float) * np.asarray(weights, float)[:, None], weights])
    d = [h[j + k - p].copy() for j in range(p + 1)]
    for r in range(1, p + 1):
        for j in range(p, r - 1, -1):
            i = j + k - p
            den = knots[i + 1 + p - r] - knots[i]
            a = 0.0 if den == 0 else (u - knots[i]) / den
            d[j] = (1 - a) * d[j - 1] + a * d[j]
    return d[p][:3] / d[p][3]


def nurbs_of(text: str, machine=None) -> Nurbs:
    segs = [s for s in parse_text(text, machine).items if isinstance(s, Nurbs)]
    assert len(segs) == 1
    return segs[0]


def err(text: str, machine=None) -> InputError:
    with pytest.raises(InputError) as e:
        parse_text(text, machine, file="n.nc")
    return e.value


# --- Fanuc G06.2 ---------------------------------------------------------------------------------

def test_quarter_circle_is_exact():
    p = parse_text(QUARTER)
    line0, curve, line1 = p.items
    assert isinstance(line0, Line) and isinstance(curve, Nurbs) and isinstance(line1, Line)
    assert curve.degree == 2
    assert curve.knots.tolist() == [0, 0, 0, 1, 1, 1]
    assert curve.weights.tolist() == [1.0, 0.70710678, 1.0]
    assert curve.feed == 10.0
    s = np.linspace(0, curve.length, 2001)
    r = np.hypot(*curve.point(s)[:, :2].T)
    # the weight 0.70710678 is sqrt(2)/2 to 8 digits: the conic is a circle to ~1e-9 relative
    assert np.max(np.abs(r - 10.0)) < 1e-9 * 10 + 1e-9
    u = np.linspace(0, 1, 101)
    ref = np.array([de_boor_rational(x, 2, curve.control_points, curve.weights, curve.knots) for x in u])
    assert np.max(np.abs(curve.evaluate(u) - ref)) < 1e-12
    assert line1.start.tolist() == [0.0, 10.0, 0.0]


def test_exact_weight_quarter_circle_to_1e_9():
    text = QUARTER.replace("R0.70710678", f"R{float(np.sqrt(0.5))!r}")
    curve = nurbs_of(text)
    s = np.linspace(0, curve.length, 5001)
    assert np.max(np.abs(np.hypot(*curve.point(s)[:, :2].T) - 10.0)) < 1e-9
    assert curve.length == pytest.approx(5 * np.pi, abs=1e-6)


def test_first_block_without_point_uses_current_position_defaults_rank_4_weight_1():
    text = """G0 X1 Y2 Z3
G06.2 K0 F60
K0 X2 Y3
K0 X4 Y3
K0 X5 Y1
K1
K1
K1
K1
"""
    c = nurbs_of(text)
    assert c.degree == 3
    assert c.control_points.tolist() == [[1, 2, 3], [2, 3, 3], [4, 3, 3], [5, 1, 3]]
    assert c.weights.tolist() == [1, 1, 1, 1]
    assert c.start.tolist() == [1, 2, 3] and c.end.tolist() == [5, 1, 3]


def test_repeated_g6_2_word_continues_the_curve_linuxcnc_style():
    text = "G0 X0\nG6.2 P2 K0 X0 F60\nG6.2 K0 X1 Y1\nG6.2 K1\nG6.2 K1\n"
    c = nurbs_of(text)
    assert c.degree == 1 and c.control_points[:, :2].tolist() == [[0, 0], [1, 1]]


def test_g6_2_against_de_boor_random_curve():
    rng = np.random.default_rng(7)
    pts = np.column_stack([np.cumsum(rng.uniform(1, 3, 7)), rng.uniform(-5, 5, 7), rng.uniform(-1, 1, 7)])
    w = rng.uniform(0.5, 2.0, 7)
    knots = [0, 0, 0, 0, 0.3, 0.5, 0.8, 1, 1, 1, 1]
    pts, w = pts.tolist(), w.tolist()
    lines = [f"G0 X{pts[0][0]!r} Y{pts[0][1]!r} Z{pts[0][2]!r}"]
    for i in range(7):
        head, tail = ("G06.2 P4 ", " F600") if i == 0 else ("", "")
        lines.append(f"{head}K{knots[i]!r} X{pts[i][0]!r} Y{pts[i][1]!r} Z{pts[i][2]!r} R{w[i]!r}{tail}")
    lines += ["K1"] * 4
    c = nurbs_of("\n".join(lines))
    assert c.control_points.tolist() == pts and c.weights.tolist() == w
    u = np.linspace(0, 1, 257)
    ref = np.array([de_boor_rational(x, 3, pts, w, knots) for x in u])
    assert np.max(np.abs(c.evaluate(u) - ref)) < 1e-11


def test_g20_scales_points_not_knots_or_weights():
    text = "G20\nG0 X1\nG06.2 P2 K0 X1 R2 F10\nK0 X2 Y1 R3\nK0.5 X3 R1\nK2\nK2\n"
    c = nurbs_of(text)
    assert c.control_points.tolist() == [[INCH, 0, 0], [2 * INCH, INCH, 0], [3 * INCH, INCH, 0]]
    assert c.knots.tolist() == [0, 0, 0.5, 2, 2] and c.weights.tolist() == [2, 3, 1]
    assert c.feed == pytest.approx(10 * INCH / 60)


def test_g91_points_accumulate_from_the_previous_control_point():
    text = "G0 X1 Y1\nG91\nG06.2 P2 K0 F60\nK0 X1 Y0\nK0.5 X0 Y2\nK1\nK1\n"
    c = nurbs_of(text)
    assert c.control_points[:, :2].tolist() == [[1, 1], [2, 1], [2, 3]]


def test_work_offsets_apply_to_control_points():
    m = machine_from_dict({"offsets": {"G54": [100.0, 0.0, 0.0]}})
    c = nurbs_of("G0 X0\nG06.2 P2 K0 X0 F60\nK0 X5\nK1\nK1\n", m)
    assert c.control_points[:, 0].tolist() == [100, 105]


HEAD = "G0 X0 Y0\n"


@pytest.mark.parametrize("body, line, needle, rule", [
    ("G06.2 P1 K0 F60", 2, "rank P1 is invalid", "G06.2 rank range"),
    ("G06.2 P2.5 K0 F60", 2, "whole number", "G06.2 rank is an integer"),
    ("G06.2 P2 X0 F60", 2, "needs a K knot", "K in every block"),
    ("G06.2 P2 K0 F60\nX1", 3, "needs a K knot", "K in every block"),
    ("G06.2 P2 K1 F60\nK0.5 X1", 3, "non-decreasing", "knots non-decreasing"),
    ("G06.2 P2 K0 F60\nK0 X1 R0", 3, "must be > 0", "weights > 0"),
    ("G06.2 P2 K0 R-1 F60\nK0 X1", 2, "must be > 0", "weights > 0"),
    ("G06.2 P3 K0 F60\nK0.5 X1\nK0.5 X2", 3, "first 3 knots", "first rank knots equal"),
    ("G06.2 P2 K0 F60\nK0 X1\nK1\nK2", 5, "last 2 knots must be equal", "last rank knots equal"),
    ("G06.2 P2 K0 F60\nK0 X1\nK1\nK1 X3", 5, "after a knot-only block", "knot-only blocks end the curve"),
    ("G06.2 P3 K0 F60\nK0 X1\nK1", 4, "at least 3 control points", "control points >= rank"),
    ("G06.2 P2 K0 F60\nK0 X1\nK0", 4, "spans no parameter range", "knots span a range"),
    ("G06.2 P2 K0 F60\nK0 X1\nK1 R2", 4, "knot-only", "weight needs a point"),
    ("G06.2 P2 K0 F60\nK0 X1\nG1 X5", 4, "needs 2 more knot-only blocks", "NURBS curve must be closed"),
    ("G06.2 P2 K0 F60\nK0 X1 F100", 3, "one feed per curve", "one feed per curve"),
    ("G06.2 P2 K0 F60\nK0 X1 P3", 3, "rank P only in the first block", "NURBS block words"),
    ("G06.2 P2 K0 F60\nK0 X1 M3", 3, "inside the G06.2 curve", "NURBS block words"),
    ("G06.2 P2 K0 X5 F60", 2, "must be the current position", "first control point = current position"),
    ("G06.2 P2 K0\nK0 X1", 2, "feed rate 0", "feed > 0"),
])
def test_g6_2_rules(body, line, needle, rule):
    e = err(HEAD + body + "\n")
    assert needle in e.message, e.message
    assert (e.line, e.rule) == (line, rule), str(e)


def test_unfinished_curve_names_its_first_line():
    e = err("G0 X0\nG1 X1 F60\nG06.2 P2 K0\nK0 X2\nK1\n")
    assert e.line == 3 and "not finished" in e.message


def test_nurbs_outside_travel_limits():
    m = machine_from_dict({"axes": {"min_mm": [-10.0, -10.0, -10.0], "max_mm": [10.0, 10.0, 10.0]}})
    # control point (0, 30) is outside, but the curve's peak is y = 7.5 (degree 2, mid weight 1): accepted
    ok = nurbs_of("G0 X-5\nG06.2 P3 K0 F60\nK0 X0 Y15\nK0 X5 Y0\nK1\nK1\nK1\n", m)
    assert ok.point(ok.length / 2)[0][1] == pytest.approx(7.5, abs=1e-9)
    e = err("G0 X-5\nG06.2 P3 K0 F60\nK0 X0 Y30\nK0 X5 Y0\nK1\nK1\nK1\n", m)
    assert e.line == 7 and "travel limits" in e.message


# --- LinuxCNC G5.2 -------------------------------------------------------------------------------

def test_g5_2_uniform_clamped_knots_and_current_position_first():
    c = nurbs_of("G0 X1 Y1 Z2\nG1 F60\nG5.2 X2 Y3 P1\nX4 Y3 P2\nX5 Y1 P1\nG5.3\n")
    assert c.degree == 2                                   # L defaults to 3 = order
    assert c.control_points.tolist() == [[1, 1, 2], [2, 3, 2], [4, 3, 2], [5, 1, 2]]
    assert c.weights.tolist() == [1, 1, 2, 1]
    assert c.knots.tolist() == [0, 0, 0, 1, 2, 2, 2]


def test_g5_2_order_4_and_first_weight_from_p_without_point():
    c = nurbs_of("G0 X0 Y0\nG1 F60\nG5.2 P2 L4\nX1 Y2 P1\nX3 Y2 P1\nX4 Y0 P1\nX5 Y1 P3\nG5.3\n")
    assert c.degree == 3 and c.weights.tolist() == [2, 1, 1, 1, 3]
    assert c.knots.tolist() == [0, 0, 0, 0, 1, 2, 2, 2, 2]
    u = np.linspace(0, 2, 41)
    ref = np.array([de_boor_rational(x, 3, c.control_points, c.weights, c.knots) for x in u])
    assert np.max(np.abs(c.evaluate(u) - ref)) < 1e-12


def test_g5_2_in_g19_and_g18_planes():
    yz = nurbs_of("G19\nG0 X7 Y0 Z0\nG1 F60\nG5.2 P1\nY1 Z2 P1\nY3 Z0 P1\nG5.3\n")
    assert yz.control_points.tolist() == [[7, 0, 0], [7, 1, 2], [7, 3, 0]]
    zx = nurbs_of("G18\nG0 X0 Y7 Z0\nG1 F60\nG5.2 P1\nZ1 X2 P1\nZ3 X0 P1\nG5.3\n")
    assert zx.control_points.tolist() == [[0, 7, 0], [2, 7, 1], [0, 7, 3]]


def test_after_g5_3_no_motion_mode():
    assert "motion mode" in err("G1 F60\nG5.2\nX1 Y1 P1\nX2 Y0 P1\nG5.3\nX5\n").message


@pytest.mark.parametrize("body, line, needle", [
    ("G5.2 X1 P1\n", 2, "needs both X and Y"),
    ("G5.2\nX1 Y1\n", 3, "without a P weight"),
    ("G5.2\nX1 Y1 P0\n", 3, "must be > 0"),
    ("G5.2\nX1 Y1 Z1 P1\n", 3, "no Z word"),
    ("G5.2 L2\n", 2, "invalid"),
    ("G5.2\nX1 Y1 P1\nG5.3\n", 4, "at least 3 control points"),
    ("G5.2\nX1 Y1 P1\nG1 X3\n", 4, "end it with G5.3"),
    ("G5.2\nX1 Y1 P1\nG5.3 X1\n", 4, "G5.3 stands alone"),
    ("G5.2\nX1 Y1 P1\n", 2, "not finished"),
])
def test_g5_2_rules(body, line, needle):
    e = err("G1 F60\n" + body)
    assert needle in e.message, e.message
    assert e.line == line, str(e)


# --- the butterfly sample ------------------------------------------------------------------------

def _butterfly_json() -> Path:
    path = SHARED / "data" / "butterfly.json"
    if not path.exists():
        pytest.skip("../shared/data/butterfly.json not present")
    return path


def test_committed_butterfly_equals_generator_output(tmp_path):
    src = _butterfly_json()
    out = tmp_path / "b.nc"
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_butterfly.py"), "--json", str(src),
                    "--out", str(out)], check=True, capture_output=True)
    assert out.read_text() == (ROOT / "gcode_samples" / "butterfly.nc").read_text()


def test_butterfly_parses_to_the_json_curve():
    data = json.loads(_butterfly_json().read_text())
    p = parse_file(ROOT / "gcode_samples" / "butterfly.nc")
    (curve,) = [s for s in p.items if isinstance(s, Nurbs)]
    pts = np.array(data["control_points"], float)
    assert curve.degree == data["degree"]
    assert np.array_equal(curve.control_points[:, :2], pts[:, :2])
    assert np.all(curve.control_points[:, 2] == 0.0)
    assert curve.weights.tolist() == data["weights"] and curve.knots.tolist() == data["knots"]
    assert curve.feed == 100.0                               # F6000 mm/min
    assert p.items[0].rapid and p.items[0].end[:2].tolist() == pts[0, :2].tolist()
    assert curve.length == pytest.approx(data["facts"]["arc_length_mm"], abs=1e-3)
