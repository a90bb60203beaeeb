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
