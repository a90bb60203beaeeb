"""The corner quintic as its own segment (cnc.blend.quintic.Quintic) against independent truths.

Truths: the project's NURBS evaluation (scipy's de Boor) of the same control points, adaptive quadrature
(scipy.integrate.quad) of the Bernstein hodograph for the arc length, the quintic's construction (end tangents
and curvature vectors, module docstring) and dense sampling of the curvature for its maxima.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from cnc.blend.quintic import Quintic, control_points
from cnc.geometry.nurbs import Nurbs


def as_nurbs(ctrl: np.ndarray) -> Nurbs:
    return Nurbs(5, ctrl, np.ones(6), np.r_[np.zeros(6), np.ones(6)], feed=10.0, tolerance=1e-6)


def hodograph_speed(ctrl: np.ndarray):
    """|C'(u)| from the degree-4 Bernstein form of the hodograph, 5 (P_{i+1} - P_i)."""
    d = 5.0 * np.diff(ctrl, axis=0)
    binom = [1, 4, 6, 4, 1]
    return lambda u: float(np.linalg.norm(sum(binom[i] * u ** i * (1 - u) ** (4 - i) * d[i] for i in range(5))))


def random_ctrl(seed: int, offset: float = 100.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(size=(6, 3)), axis=0) + offset


@pytest.mark.parametrize("seed", range(6))
def test_quintic_agrees_with_the_nurbs_of_its_control_points(seed):
    ctrl = random_ctrl(seed)
    q, n = Quintic(ctrl, feed=10.0), as_nurbs(ctrl)
    assert q.length == pytest.approx(n.length, rel=1e-12)
    s = np.linspace(0.0, q.length, 77)
    assert np.abs(q.point(s) - n.point(s)).max() <= 1e-10
    assert np.abs(q.tangent(s) - n.tangent(s)).max() <= 1e-10
    for a, b in zip(q.frenet(s), n.frenet(s)):
        assert np.abs(a - b).max() <= 1e-8 * max(1.0, np.abs(b).max())
    assert np.allclose(q.curvature(s), n.curvature(s), rtol=1e-9, atol=1e-12)
    u = np.linspace(0.0, 1.0, 31)
    for a, b in zip(q.derivatives(u, order=3), n.derivatives(u, order=3)):
        assert np.abs(a - b).max() <= 1e-9 * max(1.0, np.abs(b).max())
    assert np.allclose(q.curvature_maxima(), n.curvature_maxima(), atol=1e-9)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.floats(-500.0, 500.0))
def test_arc_length_against_quadrature_of_the_hodograph(seed, offset):
    ctrl = random_ctrl(seed, offset)
    q = Quintic(ctrl, feed=10.0)
    speed = hodograph_speed(ctrl)
    total = quad(speed, 0.0, 1.0, epsabs=1e-12, epsrel=1e-12, limit=200)[0]
    assert q.length == pytest.approx(total, abs=1e-9)
    # the map s -> u: the quadrature up to param(s) is s
    for s in np.linspace(0.0, q.length, 7):
        u = float(q.param(s)[0])
        assert quad(speed, 0.0, u, epsabs=1e-12, epsrel=1e-12, limit=200)[0] == pytest.approx(s, abs=1e-9)


def test_ends_are_exact_and_carry_the_neighbours_tangent_and_curvature():
    # the construction: r'(0) = T0, r''(0) = K0 and the same at the end (G2 with both neighbours)
    p0, p5 = np.array([1.0, 2.0, 3.0]), np.array([2.5, 2.8, 3.1])
    t0, t5 = np.array([1.0, 0.0, 0.0]), np.array([0.6, 0.8, 0.0])
    k0, k5 = 0.3 * np.array([0.0, 1.0, 0.0]), 0.5 * np.array([-0.8, 0.6, 0.0])
    q = Quintic(control_points(p0, t0, k0, p5, t5, k5), feed=5.0, deviation=1e-3)
    assert np.array_equal(q.point(0.0)[0], p0) and np.array_equal(q.point(q.length)[0], p5)
    (ta, ka, _), (tb, kb, _) = (x[0] for x in q.frenet(np.array([0.0]))), \
        (x[0] for x in q.frenet(np.array([q.length])))
    assert np.abs(ta - t0).max() <= 1e-12 and np.abs(ka - k0).max() <= 1e-12
    assert np.abs(tb - t5).max() <= 1e-12 and np.abs(kb - k5).max() <= 1e-12
    assert q.kind == "nurbs" and q.deviation == 1e-3 and q.feed == 5.0


def test_curvature_maxima_against_dense_sampling():
    ctrl = np.array([[0, 0, 0], [1, 0, 0], [2, 0.2, 0], [2.2, 1.5, 0], [1.5, 2.5, 0], [0, 3, 0]], dtype=float)
    q = Quintic(ctrl, feed=10.0)
    s = np.linspace(0.0, q.length, 200_001)
    k = q.curvature(s)
    inner = np.flatnonzero((k[1:-1] > k[:-2]) & (k[1:-1] >= k[2:])) + 1
    assert inner.size >= 1
    assert q.curvature_maxima() == pytest.approx(s[inner], abs=2 * q.length / 200_000)


def test_bad_control_points_are_refused():
    with pytest.raises(ValueError):
        Quintic(np.zeros((5, 3)), feed=1.0)
    with pytest.raises(ValueError):
        Quintic(np.zeros((6, 3)), feed=1.0)
    with pytest.raises(ValueError):
        Quintic(np.full((6, 3), math.nan), feed=1.0)


def distance_to_line_and_arc(p: np.ndarray, line, center: np.ndarray, radius: float, th0: float,
                             th1: float) -> np.ndarray:
    """Exact distance (n,) of points p (n, 3) in the XY plane from a line segment and a CCW XY arc of the
    circle (center, radius) over angles th0 .. th1 (rad): closed forms (foot point; radial within the sweep,
    else the nearer end)."""
    a, b = line.start, line.end
    d = b - a
    t = np.clip((p - a) @ d / (d @ d), 0.0, 1.0)
    to_line = np.linalg.norm(p - (a + t[:, None] * d), axis=1)
    rel = p - center
    ang = np.mod(np.arctan2(rel[:, 1], rel[:, 0]) - th0, 2 * math.pi)
    inside = ang <= th1 - th0
    ends = center + radius * np.array([[math.cos(th0), math.sin(th0), 0.0], [math.cos(th1), math.sin(th1), 0.0]])
    to_ends = np.min(np.linalg.norm(p[:, None, :] - ends[None], axis=2), axis=1)
    to_arc = np.where(inside, np.abs(np.linalg.norm(rel, axis=1) - radius), to_ends)
    return np.minimum(to_line, to_arc)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.3, 20.0), st.floats(-1.2, 1.2), st.floats(1e-3, 0.05))
def test_fit_deviation_bounds_the_exact_distance_from_the_programmed_path(radius, kink, tol):
    # a line along +X into a CCW arc (tangent when kink = 0, a corner of ``kink`` rad otherwise)
    from cnc.blend.quintic import fit
    from cnc.geometry import Arc, Line
    line = Line([0.0, 0.0, 0.0], [5.0, 0.0, 0.0], feed=10.0)
    p = line.end
    u = np.array([math.cos(kink), math.sin(kink), 0.0])
    center = p + radius * np.array([-u[1], u[0], 0.0])
    th0 = math.atan2(p[1] - center[1], p[0] - center[0])
    th1 = th0 + 1.5
    q_end = center + radius * np.array([math.cos(th1), math.sin(th1), 0.0])
    arc = Arc(p, q_end, center, plane=2, clockwise=False, feed=10.0)
    found = fit(line, 0.0, arc, tol, 0.5 * line.length, 0.5 * arc.length, abs(kink) < 1e-12)
    if found is None:
        return
    d, ctrl, dev = found
    assert dev <= tol
    q = Quintic(ctrl, feed=10.0, deviation=dev)
    pts = q.evaluate(np.linspace(0.0, 1.0, 20_001))
    exact = distance_to_line_and_arc(pts, line, center, radius, th0, th1)
    assert exact.max() <= dev


def test_fit_offered_the_whole_remainder_takes_it_when_rounding_makes_it_overlap():
    """A junction before took 0.1 mm of a 1 mm line and offers the remaining 0.9 mm; in floats
    1.0 - 0.9 < 0.1, so the cut's start lies 1e-17 mm inside the part already taken. That is rounding, not an
    overlap: the cut is the whole remainder (the deviation bound of a 90-degree corner cut d each side is
    d / sqrt(2) of the vertex's distance at most, here well inside the 1 mm tolerance), not half of it."""
    from cnc.blend.quintic import fit
    from cnc.geometry.line import Line
    a = Line((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), feed=10.0)
    b = Line((1.0, 0.0, 0.0), (1.0, 1.0, 0.0), feed=10.0)
    assert 1.0 - 0.9 < 0.1
    d, ctrl, dev = fit(a, 0.1, b, 1.0, 0.9, 0.9, False)
    assert d == 0.9
    np.testing.assert_allclose(ctrl[0], [0.1, 0.0, 0.0], atol=1e-15)     # starts where the part before ended
    np.testing.assert_allclose(ctrl[-1], [1.0, 0.9, 0.0], atol=1e-15)
    assert 0 < dev <= 0.9 / math.sqrt(2.0)
    # a real overlap (the offer longer than what is left) still shrinks the cut
    assert fit(a, 0.2, b, 1.0, 0.9, 0.9, False)[0] < 0.8
