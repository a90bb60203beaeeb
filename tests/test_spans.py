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


def test_junction_model_corner_is_a_stop_tangent_is_free():
    # a velocity vector turning inside one period makes the axis jerk ~ v |t2 - t1| / Ts^2: unbounded
    t1, t2 = np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    assert junction_velocity(t1, t2) == 0.0
    assert junction_velocity(t1, t1) == math.inf
    tiny = np.array([1.0, 1e-8, 0]) / math.hypot(1.0, 1e-8)         # a 1e-8 rad kink: still a corner
    assert junction_velocity(t1, tiny) == 0.0
    noise = np.array([1.0, 1e-10, 0])                                # float noise of collinear moves
    assert junction_velocity(t1, noise) == math.inf


# -- break points ---------------------------------------------------------------------------------------

def circle_limit(radius: float, share: tuple[float, float]) -> float:
    """Independent: the largest v on a circle of ``radius`` (mm) under Table 1 with the span's share of the
    axis limits for its tangential motion (a_t = 1000 s_a, j_t = 29970 s_j; axes 1000, 29970 = 30000
    (1 - 1e-3)): |a| and |j| vectors of the circular motion within the axis limits, and the path limits of
    REFERENCE §2."""
    from scipy.optimize import brentq
    k = 1.0 / radius
    at, jt = 1000.0 * share[0], 29970.0 * share[1]
    acc = ((1000.0 ** 2 - at ** 2) / k ** 2) ** 0.25
    jerk = brentq(lambda v: (jt + k * k * v ** 3) ** 2 + (3 * k * v * at) ** 2 - 29970.0 ** 2, 0, 1e3)
    return min(acc, jerk, curvature_velocity_at(k, Motion()))


def test_corners_and_curvature_jumps_are_stops():
    items = spans_of("""
        G1 X10 F6000
        G1 Y10
        G3 X0 Y20 I-10 J0
        G1 X-10
        M2""")
    spans = only_spans(items)
    # line X | corner | line Y | tangent, but the curvature jumps 0 -> 0.1 | arc | jumps back | line -X
    assert len(spans) == 4 and [s.end_limit for s in spans] == [0.0, 0.0, 0.0, 0.0]
    assert spans[2].length == pytest.approx(math.pi * 10 / 2)
    # v_max of the arc of radius 10: its axis and path limits below the feed 100 mm/s, with the arc's share
    # (at least half of each axis limit: an arc has to speed up and slow down along it)
    share = spans[2].share
    assert 0.5 <= share[0] <= 1 and 0.5 <= share[1] <= 1
    assert spans[2].v_max == pytest.approx(circle_limit(10.0, share), rel=1e-9)
    assert isinstance(items[-1], Hold) and items[-1].code == "M2"


def test_arc_into_arc_of_the_same_circle_is_no_break():
    spans = only_spans(spans_of("""
        G0 X10 Y0
        G3 X0 Y10 I-10 J0 F600
        G3 X-10 Y0 I0 J-10
        M2"""))
    assert len(spans) == 2 and spans[1].length == pytest.approx(10 * math.pi) and len(spans[1].segments) == 2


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
    # collinear 1 um steps with feeds alternating 100 / 50 mm/s: each feed change limits v to 50 mm/s, so a
    # step would last 0.02 ms < MIN_SPAN_PERIODS periods
    lines = ["G1 X0 Y0 F6000"]
    x = y = 0.0
    for i in range(200):
        x += 0.001 * math.cos(math.radians(15))
        y += 0.001 * math.sin(math.radians(15))
        lines.append(f"G1 X{x:.9f} Y{y:.9f} F{6000 if i % 2 else 3000}")
    lines.append("M2")
    spans = only_spans(spans_of("\n".join(lines)))
    vj = 50.0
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
    segs = [x for x in iter_items("""
        G1 X10 Y10 F3000
        G1 X10 Y20
        G2 X20 Y30 I10 J0
        G1 X40 Y30
        M2""".strip().splitlines(), M, file="<test>") if hasattr(x, "length")][1:]
    chain = Span([(g, 0.0, g.length) for g in segs], 50.0, 0.0, False, 2)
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


def test_butterfly_breaks_at_curvature_maxima_plus_approach():
    spans = only_spans(list(iter_spans(iter_items(butterfly_program(), M, file="butterfly"), M)))
    assert len(spans) >= 27          # 26 with the path limits alone; the axis limits add maxima
    approach, curve = spans[0], spans[1:]
    assert approach.rapid and approach.segments[0].kind == "line"
    assert all(g.kind == "nurbs" for s in curve for g in s.segments)
    assert sum(s.length for s in curve) == pytest.approx(382.860, abs=1e-3)     # REFERENCE §2
    # break points sit at curvature maxima whose limit is below the feed: at most the path's curvature
    # limit there (REFERENCE §2), and above the finite-difference jerk estimate of a stricter budget
    for s in curve[:-1]:
        end = s.length
        k = s.curvature(np.array([end - 0.01, end]))
        nxt = curve[curve.index(s) + 1].curvature(np.array([0.01]))[0]
        assert k[1] >= k[0] and k[1] >= nxt                       # a local maximum
        assert 0 < s.end_limit <= curvature_velocity_at(k[1], Motion()) * (1 + 1e-12)
        assert s.end_limit < 100.0


def test_arc_frenet_derivatives_match_finite_differences_of_points():
    # r', r'', r''' of cnc.geometry.Arc (closed form in theta) against differences of its points
    from cnc.geometry import Arc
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
        s = np.array([0.3, 0.5 * arc.length, arc.length - 0.3])
        h = 1e-3
        p = [arc.point(s + i * h) for i in (-2, -1, 0, 1, 2)]
        t, r2, r3 = arc.frenet(s)
        assert np.abs(t - arc.tangent(s)).max() < 1e-12
        assert np.abs(np.linalg.norm(r2, axis=1) - arc.curvature(s)).max() < 1e-9
        assert np.abs(r2 - (p[3] - 2 * p[2] + p[1]) / h ** 2).max() < 1e-5
        assert np.abs(r3 - (p[4] - 2 * p[3] + 2 * p[1] - p[0]) / (2 * h ** 3)).max() < 1e-3 * max(
            1.0, np.abs(r3).max())
