"""B-splines cut where they are not curvature-continuous (cnc.geometry.knots): the continuity rule, Boehm's
insertion against the original curve's own evaluation, and programs of degree-1 and degree-2 G5.2 curves
posted with every axis limit held at every period (finite differences of the setpoints)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cnc.audit import audit_arrays, axis_limits, path_limits
from cnc.config import Machine
from cnc.geometry import Nurbs
from cnc.geometry.knots import insert_knot, nonsmooth_knots, split_nonsmooth
from cnc.post import Pipeline
from posting import post_text

M = Machine()


def test_nonsmooth_knots_follow_the_continuity_rule():
    # degree 3: C^(3 - m) at a knot of multiplicity m; C1 (m = 2) and C0 (m = 3) are cut, C2 (m = 1) is not
    knots = np.array([0, 0, 0, 0, 1, 2, 2, 3, 3, 3, 4, 4, 4, 4], dtype=float)
    assert nonsmooth_knots(knots, 3).tolist() == [2.0, 3.0]
    # degree 2: every interior knot is at most C1; degree 5 with simple knots: none
    assert nonsmooth_knots(np.array([0, 0, 0, 1, 2, 3, 3, 3.0]), 2).tolist() == [1.0, 2.0]
    assert nonsmooth_knots(np.r_[[0.0] * 6, 0.5, [1.0] * 6], 5).size == 0


@st.composite
def splines(draw):
    degree = draw(st.integers(1, 5))
    inner = draw(st.lists(st.integers(1, 9), min_size=1, max_size=8))
    values, counts = np.unique(inner, return_counts=True)
    inner = np.repeat(values, np.minimum(counts, degree)) / 10.0       # multiplicity <= degree
    knots = np.r_[[0.0] * (degree + 1), inner, [1.0] * (degree + 1)]
    n = len(knots) - degree - 1
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    pts = rng.uniform(-20, 20, (n, 3))
    weights = rng.uniform(0.3, 3.0, n) if draw(st.booleans()) else np.ones(n)
    return Nurbs(degree, pts, weights, knots, feed=10.0), rng


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(splines())
def test_inserted_knot_leaves_the_curve_unchanged(case):
    curve, rng = case
    tau = float(rng.uniform(0.0, 1.0))
    w = curve.weights[:, None]
    knots, ctrl = insert_knot(curve.knots, np.hstack([curve.control_points * w, w]), curve.degree, tau)
    other = Nurbs(curve.degree, ctrl[:, :3] / ctrl[:, 3:], ctrl[:, 3], knots, feed=10.0)
    u = np.linspace(0.0, 1.0, 201)
    assert np.allclose(other.evaluate(u), curve.evaluate(u), rtol=0, atol=1e-11 * 40)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(splines())
def test_pieces_trace_the_curve_and_join_exactly(case):
    curve, _ = case
    pieces = split_nonsmooth(curve)
    cuts = nonsmooth_knots(curve.knots, curve.degree)
    assert len(pieces) == cuts.size + 1                     # random points: no piece stands still
    edges = np.r_[0.0, cuts, 1.0]
    for piece, lo, hi in zip(pieces, edges[:-1], edges[1:]):
        assert piece.domain == (lo, hi)
        assert nonsmooth_knots(piece.knots, piece.degree).size == 0
        u = np.linspace(lo, hi, 41)
        assert np.allclose(piece.evaluate(u), curve.evaluate(u), rtol=0, atol=1e-11 * 40)
    for a, b in zip(pieces[:-1], pieces[1:]):
        assert np.array_equal(a.end, b.start)
    assert np.array_equal(pieces[0].start, curve.start) and np.array_equal(pieces[-1].end, curve.end)
    assert sum(p.length for p in pieces) == pytest.approx(curve.length, rel=1e-9)


def test_a_curve_smooth_everywhere_stays_one_segment():
    curve = Nurbs(3, np.array([[0, 0, 0], [1, 2, 0], [3, 2, 0], [4, 0, 0.0]]), np.ones(4),
                  np.r_[[0.0] * 4, [1.0] * 4], feed=10.0)
    assert split_nonsmooth(curve) == [curve]


def _g52(points, feed: int) -> list[str]:
    """LinuxCNC G5.2 of order 3 (degree 2) through ``points``: the curvature jumps at every knot."""
    head, *rest = points
    return ([f"G5.2 X{head[0]:.3f} Y{head[1]:.3f} P1 L3 F{feed}"]
            + [f"X{x:.3f} Y{y:.3f} P1" for x, y in rest] + ["G5.3"])


def _g62(points, feed: int) -> list[str]:
    """Fanuc G06.2 of order 2 (degree 1, a polyline with corners at its knots) from the current point."""
    n = len(points)
    knots = [0] * 2 + list(range(1, n - 1)) + [n - 1] * 2
    lines = [f"G06.2 P2 K0 X{points[0][0]:.3f} Y{points[0][1]:.3f} F{feed}"]
    lines += [f"K{k} X{x:.3f} Y{y:.3f}" for k, (x, y) in zip(knots[1:], points[1:])]
    return lines + [f"K{k}" for k in knots[n:]]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from([_g52, _g62]), st.integers(0, 2 ** 32 - 1),
       st.sampled_from(["G64", "G64 P0.01", "G61"]), st.sampled_from([600, 3000, 6000]))
def test_low_degree_curves_hold_every_axis_limit(curve, seed, mode, feed):
    rng = np.random.default_rng(seed)
    steps = rng.uniform(2.0, 8.0, (7, 1)) * np.column_stack([np.ones(7), rng.uniform(-1, 1, 7)])
    pts = np.round(np.cumsum(np.vstack([[0.0, 0.0], steps]), axis=0), 3)
    lines = ["G21 G90 G17 " + mode, "G0 X0 Y0 Z0"] + curve(pts, feed) + ["M2"]
    chunks = list(Pipeline(lines, M).chunks())
    s = np.concatenate([c.s for c in chunks])
    pos = np.concatenate([c.position for c in chunks])
    a = audit_arrays(s, pos, M.motion.period_s, axis_limits(M), path_limits(M))
    assert a.axes_held and a.path_held, a.lines()
    assert np.allclose(pos[-1], [*pts[-1], 0.0], atol=1e-9)


@pytest.mark.parametrize("degree, knots", [
    (2, [0, 0, 0, 1, 2, 3, 4, 4, 4]),                 # quadratic: every simple knot is only C1
    (3, [0, 0, 0, 0, 1, 1, 2, 3, 3, 3, 3]),           # cubic: the double knot at 1 is C1, 2 is C2
    (3, [0, 0, 0, 0, 0.5, 1, 1, 1, 2, 2, 2, 2]),      # a triple knot (C0: a corner) and a simple one
])
def test_pieces_match_scipys_evaluation_of_the_whole_curve(degree, knots):
    from scipy.interpolate import BSpline                    # an independent evaluator (tests only)
    knots = np.array(knots, dtype=float)
    n = len(knots) - degree - 1
    rng = np.random.default_rng(len(knots) + degree)
    pts, weights = rng.uniform(-10.0, 10.0, (n, 3)), rng.uniform(0.5, 2.0, n)
    h = BSpline(knots, np.hstack([pts * weights[:, None], weights[:, None]]), degree)
    pieces = split_nonsmooth(Nurbs(degree, pts, weights, knots, feed=10.0))
    assert len(pieces) == nonsmooth_knots(knots, degree).size + 1
    for piece in pieces:
        u = np.linspace(*piece.domain, 41)
        assert np.allclose(piece.evaluate(u), h(u)[:, :3] / h(u)[:, 3:], atol=1e-10, rtol=0)


QUADRATIC = """G21 G90 G94 G64 P0.01
G0 X0 Y0
G1 X1 F6000
G6.2 X1 Y0 R1 K0 P3
    X2 Y0 R1 K0
    X4 Y3 R1 K0
    X6 Y0 R1 K1
    X7 Y0 R1 K2
    X8 Y0 R1 K3
G6.2 K4
G6.2 K4
G6.2 K4
G1 X9
M2
"""


def test_quadratic_g62_posts_within_the_axis_limits(tmp_path):
    # its curvature jumps at knots 1, 2 and 3 (to 0 on the straight last piece): crossed whole, one
    # period's axis jerk was 1.5x the limit; finite differences of the setpoints are the truth
    rep, arrays, _ = post_text(tmp_path, QUADRATIC, M, "q.ngc")
    x = arrays["position"][:, :2]
    ts = float(arrays["period_s"])
    v = np.diff(x, axis=0) / ts
    a = np.diff(v, axis=0) / ts
    j = np.diff(a, axis=0) / ts
    slack = 1.0 + 1e-9
    assert np.all(np.abs(v) <= np.array(M.axes.max_velocity_mm_s[:2]) * slack)
    assert np.all(np.abs(a) <= np.array(M.axes.max_acceleration_mm_s2[:2]) * slack)
    assert np.all(np.abs(j) <= np.array(M.axes.max_jerk_mm_s3[:2]) * slack)
    assert np.allclose(x[-1], [9.0, 0.0])
    assert rep["corners"]["blended"] >= 3                    # the three jumps, besides the line joints
