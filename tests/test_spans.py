"""Spans: break points, break-point velocity limits, junction model, merging, holds (cnc.spans)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cnc.config import Machine, Motion
from cnc.gcode import iter_items
from cnc.spans import (MIN_SPAN_PERIODS, Hold, Span, critical_curvature, curvature_velocity,
                       curvature_velocity_at, iter_spans, junction_velocity)

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(__file__).resolve().parents[2] / "shared"
M = Machine()


def spans_of(text: str, machine: Machine = M, warnings=None) -> list:
    lines = text.strip().splitlines()
    return list(iter_spans(iter_items(lines, machine, file="<test>"), machine, warnings))


def only_spans(items) -> list[Span]:
    return [x for x in items if isinstance(x, Span)]


# -- velocity limits: REFERENCE §2 formulas, evaluated here independently --------------------------------

def test_curvature_velocity_matches_reference_formulas():
    m = Motion()
    for rho in (0.023, 0.5, 1.0, 10.0, 123.0):
        chord = (2 / m.period_s) * math.sqrt(2 * rho * m.chord_tolerance_mm - m.chord_tolerance_mm ** 2)
        acc = math.sqrt(m.normal_acceleration_mm_s2 * rho)
        jerk = (m.normal_jerk_mm_s3 * rho ** 2) ** (1 / 3)
        expect = min(chord, acc, jerk)
        assert curvature_velocity(1 / rho, m)[0] == pytest.approx(expect, rel=1e-12)
        assert curvature_velocity_at(1 / rho, m) == pytest.approx(expect, rel=1e-12)
    assert curvature_velocity(0.0, m)[0] == math.inf
    assert curvature_velocity_at(float("nan"), m) == 0.0          # singular point: stop


def test_critical_curvature_table1_is_0_1():
    # Table 1: min(8*1e-3/((0.1)^2 + 4e-6), 1000/100^2, sqrt(30000/100^3)) = min(0.7997, 0.1, 0.1732)
    assert critical_curvature(100.0, Motion()) == pytest.approx(0.1, rel=1e-12)
    # at K_cr the break-point limit equals the feed (the two definitions agree)
    assert curvature_velocity_at(0.1, Motion()) == pytest.approx(100.0, rel=1e-12)


def test_junction_model_velocity_change_one_period_of_acceleration():
    m = Motion()
    t1, t2 = np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    v = junction_velocity(t1, t2, m)
    assert v == pytest.approx(m.normal_acceleration_mm_s2 * m.period_s / math.sqrt(2))
    assert np.linalg.norm(v * t2 - v * t1) == pytest.approx(m.normal_acceleration_mm_s2 * m.period_s)
    assert junction_velocity(t1, t1, m) == math.inf


# -- break points ---------------------------------------------------------------------------------------

def test_corner_breaks_with_junction_limit_and_tangent_arc_does_not():
    items = spans_of("""
        G1 X10 F6000
        G1 Y10
        G3 X0 Y20 I-10 J0
        G1 X-10
        M2""")
    spans = only_spans(items)
    # line X, then line Y + tangent arc (Y direction at (10,10), centre (0,10)) ... arc ends heading -X,
    # the last line continues -X: tangent again -> one span from the corner on
    assert len(spans) == 2
    assert spans[0].end_limit == pytest.approx(1000 * 1e-3 / math.sqrt(2))
    assert spans[1].length == pytest.approx(10 + math.pi * 10 / 2 + 10)
    # v_max of the chain: arc of radius 10 limits it below the feed 100 mm/s
    assert spans[1].v_max == pytest.approx(curvature_velocity_at(0.1, Motion()))
    assert isinstance(items[-1], Hold) and items[-1].code == "M2"


def test_g61_exact_stop_and_feed_change_and_rapid_change():
    spans = only_spans(spans_of("""
        G61 G1 X10 F600
        G1 X20
        G64 G1 X30
        G1 X40 F1200
        G0 X50
        M2"""))
    lims = [round(s.end_limit, 9) for s in spans]
    # G61: stop at the junction X10; X20 -> X30 same feed, tangent, G64 in force at X20? The junction at X20
    # ends the G61 segment, so it is an exact stop too; X30 -> X40 feed change: limit = lower feed 10 mm/s;
    # X40 -> X50 rapid: limit = lower feed 20 mm/s; program end: 0.
    assert lims == [0.0, 0.0, 10.0, 20.0, 0.0]
    assert spans[-1].rapid and not spans[0].rapid


def test_dwell_and_stops_are_holds_dwell_rounded_up():
    items = spans_of("""
        G1 X1 F600
        G4 P0.0015
        G1 X2
        M0
        G1 X3
        M6
        G1 X4
        G4 P0.5
        M30
        G1 X100""")
    holds = [x for x in items if isinstance(x, Hold)]
    assert [(h.code, h.periods) for h in holds] == [("G4", 2), ("M0", 0), ("M6", 0), ("G4", 500), ("M30", 0)]
    spans = only_spans(items)
    assert len(spans) == 4 and all(s.end_limit == 0 for s in spans)
    assert spans[-1].end[0] == pytest.approx(4.0)        # nothing after M30


def test_absurd_feed_clamped_with_one_warning():
    warnings: list[str] = []
    spans = only_spans(spans_of("""
        G1 X10 F9991300
        G1 X20 Y1
        G1 X30 Y0
        M2""", warnings=warnings))
    assert all(s.v_max <= M.motion.max_feed_mm_s for s in spans)
    assert len(warnings) == 1 and "clamped to 100" in warnings[0] and "2 more" in warnings[0]


def test_zero_length_segments_dropped():
    spans = only_spans(spans_of("""
        G1 X10 F600
        G1 X10
        G1 X10 Y0
        G1 X20
        M2"""))
    assert len(spans) == 1 and spans[0].length == pytest.approx(20.0)
    assert all(g.length > 0 for g in spans[0].segments)


def test_short_spans_merged_v_max_lowered_to_removed_junction_limit():
    # a zigzag of 1 um steps at 30 degrees: each corner limits v to 1/(2 sin 15deg) = 1.93 mm/s, so a step
    # would last 0.5 ms < MIN_SPAN_PERIODS periods
    lines = ["G1 X0 Y0 F6000"]
    x = y = 0.0
    for i in range(200):
        x += 0.001 * math.cos(math.radians(15))
        y += 0.001 * math.sin(math.radians(15)) * (1 if i % 2 == 0 else -1)
        lines.append(f"G1 X{x:.9f} Y{y:.9f}")
    lines.append("M2")
    spans = only_spans(spans_of("\n".join(lines)))
    vj = 1.0 / (2 * math.sin(math.radians(15)))
    total = sum(s.length for s in spans)
    assert total == pytest.approx(200 * 0.001, abs=200 * 2e-9)    # 9-decimal coordinates
    assert len(spans) < 100                                   # merged
    start = 0.0
    for s in spans:
        if len(s.segments) > 1:                                # a removed break: v_max <= its limit
            assert s.v_max <= vj * (1 + 1e-9)
        # no span is left shorter than MIN_SPAN_PERIODS periods at the fastest speed its ends allow
        assert s.length >= MIN_SPAN_PERIODS * 1e-3 * min(s.v_max, max(start, s.end_limit)) * (1 - 1e-9)
        start = s.end_limit


def test_span_point_closed_form_over_line_arc_chain():
    spans = only_spans(spans_of("""
        G1 X10 Y10 F3000
        G1 X10 Y20
        G2 X20 Y30 I10 J0
        G1 X40 Y30
        M2"""))
    chain = spans[1]
    s = np.linspace(0, chain.length, 1001)
    p = chain.point(s)
    expect = np.zeros_like(p)
    for i, si in enumerate(s):
        if si <= 10:
            expect[i] = (10, 10 + si, 0)
        elif si <= 10 + 5 * math.pi:
            th = (si - 10) / 10                      # clockwise about (20, 20) from angle pi
            expect[i] = (20 + 10 * math.cos(math.pi - th), 20 + 10 * math.sin(math.pi - th), 0)
        else:
            expect[i] = (20 + (si - 10 - 5 * math.pi), 30, 0)
    assert np.abs(p - expect).max() < 1e-9
    t = chain.tangent(np.array([5.0, chain.length - 1]))
    assert np.allclose(t, [[0, 1, 0], [1, 0, 0]], atol=1e-12)


def butterfly_program() -> list[str]:
    sample = ROOT / "gcode_samples" / "butterfly.nc"
    if sample.exists():
        return sample.read_text().splitlines()
    if not (SHARED / "data" / "butterfly.json").exists():
        pytest.skip("butterfly sample and ../shared absent")
    d = json.loads((SHARED / "data" / "butterfly.json").read_text())
    P, W, K = d["control_points"], d["weights"], d["knots"]
    out = [f"G0 X{P[0][0]} Y{P[0][1]}"]
    for i, (pt, w) in enumerate(zip(P, W)):
        out.append(("G06.2 P4 " if i == 0 else "") + f"K{K[i]} X{pt[0]} Y{pt[1]} R{w}" + (" F6000" if i == 0 else ""))
    out += [f"K{k}" for k in K[len(P):]] + ["M2"]
    return out


def test_butterfly_gives_26_spans_plus_approach():
    spans = only_spans(list(iter_spans(iter_items(butterfly_program(), M, file="butterfly"), M)))
    assert len(spans) == 27
    approach, curve = spans[0], spans[1:]
    assert approach.rapid and approach.segments[0].kind == "line"
    assert all(g.kind == "nurbs" for s in curve for g in s.segments)
    assert sum(s.length for s in curve) == pytest.approx(382.860, abs=1e-3)     # REFERENCE §2
    # break points sit at curvature maxima above K_cr = 0.1 /mm, with the curvature limit there
    for s in curve[:-1]:
        k = s.curvature(np.array([s.length]))[0]
        assert k > 0.1
        assert s.end_limit == pytest.approx(curvature_velocity_at(k, Motion()), rel=1e-9)


def test_arc_end_tangents_and_curvatures_match_the_geometry():
    # the look-ahead's closed-form arc ends (no arc-length inversion) agree with cnc.geometry.Arc
    from cnc.geometry import Arc
    from cnc.spans.cut import _arc_ends
    rng = np.random.default_rng(7)
    planes = {2: (0, 1), 1: (2, 0), 0: (1, 2)}
    for _ in range(60):
        plane = int(rng.integers(0, 3))
        iu, iv = planes[plane]
        start = rng.uniform(-10, 10, 3)
        centre = start.copy()
        centre[iu] += rng.uniform(1, 5)
        centre[iv] += rng.uniform(-3, 3)
        r0 = math.hypot(*(start - centre)[[iu, iv]])
        ang = math.atan2(*(start - centre)[[iv, iu]]) + rng.uniform(0.2, 6.0)
        r1 = r0 * (1 + rng.choice([0.0, 5e-4]))                  # circle or spiral (radius mismatch)
        end = start.copy()
        end[iu], end[iv] = centre[iu] + r1 * math.cos(ang), centre[iv] + r1 * math.sin(ang)
        end[plane] += rng.choice([0.0, rng.uniform(-4, 4)])    # helix
        arc = Arc(start, end, centre, plane=plane, clockwise=bool(rng.integers(0, 2)), feed=10.0)
        tan, k = _arc_ends(arc)
        s = np.array([0.0, arc.length])
        assert np.abs(tan - arc.tangent(s)).max() < 1e-9
        assert np.abs(k - arc.curvature(s)).max() < 1e-9 * k.max()
