"""NURBS cut where the curvature may jump (knots of multiplicity > degree - 2): the pieces are the same
curve (checked with scipy's B-spline evaluator in homogeneous coordinates, an independent method), each is
C2 inside, and a quadratic G06.2 curve whose curvature jumps at its knots now posts within every axis
limit (finite differences of the 1 ms setpoints)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline

from cnc.config import Machine
from cnc.geometry.nurbs_split import split_below_c2
from posting import post_text


def curve(points, weights, knots, degree):
    """Evaluator u -> points of the rational curve, by scipy."""
    h = BSpline(knots, np.hstack([points * weights[:, None], weights[:, None]]), degree)
    return lambda u: h(u)[:, :3] / h(u)[:, 3:]


@pytest.mark.parametrize("degree, knots", [
    (2, [0, 0, 0, 1, 2, 3, 4, 4, 4]),                 # quadratic: every simple knot is only C1
    (3, [0, 0, 0, 0, 1, 1, 2, 3, 3, 3, 3]),           # cubic: the double knot at 1 is C1, 2 is C2
    (3, [0, 0, 0, 0, 0.5, 1, 1, 1, 2, 2, 2, 2]),      # a triple knot (C0: a corner) and a simple one
])
def test_pieces_are_the_same_curve_and_c2_inside(degree, knots):
    knots = np.array(knots, dtype=float)
    n = len(knots) - degree - 1
    rng = np.random.default_rng(len(knots) + degree)
    points = rng.uniform(-10.0, 10.0, (n, 3))
    weights = rng.uniform(0.5, 2.0, n)
    pieces = split_below_c2(degree, points, weights, knots)
    inner, counts = np.unique(knots[degree + 1:-degree - 1], return_counts=True)
    cuts = inner[counts > degree - 2]
    assert len(pieces) == len(cuts) + 1
    whole = curve(points, weights, knots, degree)
    edges = np.concatenate([[knots[0]], cuts, [knots[-1]]])
    for (p, w, k), a, b in zip(pieces, edges[:-1], edges[1:]):
        assert k[0] == a and k[-1] == b and len(k) == len(p) + degree + 1
        _, m = np.unique(k[degree + 1:-degree - 1], return_counts=True)
        assert np.all(m <= degree - 2)
        u = np.linspace(a, b, 41)
        assert np.allclose(curve(p, w, k, degree)(u), whole(u), atol=1e-10, rtol=0)


@pytest.mark.parametrize("degree, knots", [(3, [0, 0, 0, 0, 1, 2, 3, 3, 3, 3]),     # C2 at simple knots
                                           (1, [0, 0, 1, 2, 3, 4, 5, 5])])         # a polyline
def test_c2_curves_and_polylines_are_not_cut(degree, knots):
    knots = np.array(knots, dtype=float)
    points = np.arange(18, dtype=float).reshape(6, 3) ** 1.5
    ((p, w, k),) = split_below_c2(degree, points, np.ones(6), knots)
    assert np.array_equal(p, points) and np.array_equal(k, knots)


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


def test_quadratic_nurbs_posts_within_the_axis_jerk(tmp_path):
    """Its curvature jumps at knots 1, 2 and 3 (to 0 on the straight last piece): crossed without a cut,
    one period's axis jerk was 1.5x the limit."""
    m = Machine()
    rep, arrays, _ = post_text(tmp_path, QUADRATIC, m, "q.ngc")
    x = arrays["position"][:, :2]
    ts = float(arrays["period_s"])
    v = np.diff(x, axis=0) / ts
    a = np.diff(v, axis=0) / ts
    j = np.diff(a, axis=0) / ts
    lim = m.axes
    slack = 1.0 + 1e-6
    assert np.all(np.abs(v) <= np.array(lim.max_velocity_mm_s[:2]) * slack)
    assert np.all(np.abs(a) <= np.array(lim.max_acceleration_mm_s2[:2]) * slack)
    assert np.all(np.abs(j) <= np.array(lim.max_jerk_mm_s3[:2]) * slack)
    assert np.allclose(x[-1], [9.0, 0.0])
