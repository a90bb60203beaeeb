"""Nurbs against a de Boor evaluation written here, closed forms (circle, ellipse, parabola) and the butterfly."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.special import ellipe

from cnc.geometry import Nurbs, Segment
from cnc.geometry.nurbs import BSpline

BUTTERFLY = Path(__file__).resolve().parents[2] / "shared" / "data" / "butterfly.json"
QUARTER = dict(degree=2, control_points=[[10, 0, 0], [10, 10, 0], [0, 10, 0]],
               weights=[1, math.sqrt(2) / 2, 1], knots=[0, 0, 0, 1, 1, 1])


# ------------------------------------------------------------------ independent evaluation (de Boor)

def de_boor(u, degree, points, weights, knots):
    """Rational de Boor in homogeneous coordinates, pure Python; works for complex u (complex step)."""
    n = len(points)
    x = u.real if isinstance(u, complex) else u
    span = degree
    while span < n - 1 and knots[span + 1] <= x:      # knots[span] <= x < knots[span + 1]
        span += 1
    d = [[points[j][0] * weights[j], points[j][1] * weights[j], points[j][2] * weights[j], weights[j]]
         for j in range(span - degree, span + 1)]
    for r in range(1, degree + 1):
        for j in range(degree, r - 1, -1):
            i = span - degree + j
            alpha = (u - knots[i]) / (knots[i + degree + 1 - r] - knots[i])
            d[j] = [(1 - alpha) * a + alpha * b for a, b in zip(d[j - 1], d[j])]
    w = d[degree][3]
    return [d[degree][k] / w for k in range(3)]


def de_boor_d1(u, curve, h=1e-30):
    """C'(u) by the complex step: exact to rounding."""
    return np.array([c.imag / h for c in de_boor(complex(u, h), *curve)])


def de_boor_d2(u, curve, h=1e-5):
    return (de_boor_d1(u + h, curve) - de_boor_d1(u - h, curve)) / (2 * h)


def as_curve(nurbs: Nurbs):
    return (nurbs.degree, nurbs.control_points.tolist(), nurbs.weights.tolist(), nurbs.knots.tolist())


def quad_length(curve, u0, u1, knots):
    """Arc length by scipy.integrate.quad on |C'| from the complex-step de Boor derivative."""
    inner = [k for k in sorted(set(knots)) if u0 < k < u1]
    total, edges = 0.0, [u0, *inner, u1]
    for a, b in zip(edges[:-1], edges[1:]):
        val, _ = quad(lambda u: float(np.linalg.norm(de_boor_d1(u, curve))), a, b, epsabs=1e-11,
                      epsrel=1e-13, limit=200)
        total += val
    return total


def random_nurbs(seed: int, n: int = 9, degree: int = 3) -> Nurbs:
    rng = np.random.default_rng(seed)
    inner = np.sort(rng.uniform(0.1, 0.9, n - degree - 1))
    knots = np.concatenate([[0.0] * (degree + 1), inner, [1.0] * (degree + 1)]) * 3.0 + 1.0
    return Nurbs(degree, rng.uniform(-20, 20, (n, 3)), rng.uniform(0.5, 2.0, n), knots, feed=10.0)


@pytest.fixture(scope="module")
def butterfly() -> Nurbs:
    if not BUTTERFLY.exists():
        pytest.skip("../shared/data/butterfly.json not present")
    data = json.loads(BUTTERFLY.read_text())
    pts = np.array(data["control_points"], float)
    pts = np.column_stack([pts, np.zeros(len(pts))])              # 2-D data: z = 0
    return Nurbs(data["degree"], pts, data["weights"], data["knots"], feed=100.0)


# ------------------------------------------------------------------------------ evaluation

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_evaluation_matches_de_boor(seed):
    nurbs = random_nurbs(seed)
    curve = as_curve(nurbs)
    u = np.random.default_rng(10 + seed).uniform(1.0, 4.0, 50)
    expected = np.array([de_boor(x, *curve) for x in u])
    np.testing.assert_allclose(nurbs.evaluate(u), expected, rtol=0, atol=1e-11)
    c, d1, d2 = nurbs.derivatives(u)
    np.testing.assert_allclose(c, expected, atol=1e-11)
    scale = np.abs(d1).max()
    np.testing.assert_allclose(d1, [de_boor_d1(x, curve) for x in u], atol=1e-11 * scale)
    np.testing.assert_allclose(d2, [de_boor_d2(x, curve) for x in u], atol=1e-6 * np.abs(d2).max())


def test_butterfly_matches_de_boor(butterfly):
    curve = as_curve(butterfly)
    u = np.linspace(0.0, 1.0, 301)
    np.testing.assert_allclose(butterfly.evaluate(u), [de_boor(x, *curve) for x in u], atol=1e-11)
    assert np.array_equal(butterfly.point(butterfly.length)[0], butterfly.control_points[-1])


def test_curvature_matches_independent_derivatives():
    nurbs = random_nurbs(3)
    curve = as_curve(nurbs)
    for u in np.linspace(1.05, 3.95, 12):
        d1, d2 = de_boor_d1(u, curve), de_boor_d2(u, curve)
        kappa = np.linalg.norm(np.cross(d1, d2)) / np.linalg.norm(d1) ** 3
        assert nurbs.curvature_at(u)[0] == pytest.approx(kappa, rel=1e-6)
        np.testing.assert_allclose(nurbs.tangent(nurbs.arclength(u))[0], d1 / np.linalg.norm(d1), atol=1e-9)


@pytest.mark.parametrize("weights", ["one", "random"])
def test_parametric_derivatives_match_independent_derivatives(weights):
    """C', C'' of polynomial (weights 1: C itself is not evaluated) and rational splines against the
    complex-step de Boor; the frame's r' is the unit tangent and |r''| the curvature."""
    nurbs = random_nurbs(4)
    if weights == "one":
        nurbs = Nurbs(3, nurbs.control_points, np.ones(len(nurbs.weights)), nurbs.knots, feed=10.0)
    curve = as_curve(nurbs)
    u = np.linspace(1.05, 3.95, 15)
    d1, d2, d3 = nurbs.parametric_derivatives(u, 3)
    scale = np.abs(d1).max()
    np.testing.assert_allclose(d1, [de_boor_d1(x, curve) for x in u], atol=1e-11 * scale)
    np.testing.assert_allclose(d2, [de_boor_d2(x, curve) for x in u], atol=1e-6 * np.abs(d2).max())
    np.testing.assert_allclose(d3, (nurbs.parametric_derivatives(u + 1e-6, 2)[1]
                                    - nurbs.parametric_derivatives(u - 1e-6, 2)[1]) / 2e-6,
                               atol=1e-5 * np.abs(d3).max())
    t, r2, _ = nurbs.frenet(nurbs.arclength(u))
    exact_d1 = np.array([de_boor_d1(x, curve) for x in u])
    np.testing.assert_allclose(t, exact_d1 / np.linalg.norm(exact_d1, axis=1)[:, None], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(r2, axis=1), nurbs.curvature_at(u), rtol=1e-9)


# ------------------------------------------------------------------------------ quarter circle

def test_quarter_circle_is_exact():
    q = Nurbs(**QUARTER, feed=10.0)
    assert q.kind == "nurbs" and isinstance(q, Segment) and not q.rapid
    s = np.linspace(0.0, q.length, 10001)
    p = q.point(s)
    assert np.abs(np.linalg.norm(p, axis=1) - 10.0).max() < 1e-9          # REFERENCE section 4
    assert abs(q.length - 5 * math.pi) < 1e-6
    np.testing.assert_allclose(q.curvature(s), 0.1, rtol=1e-9)
    # arc-length parametrization of a circle: the angle is s / r
    np.testing.assert_allclose(p[:, :2], np.column_stack([10 * np.cos(s / 10), 10 * np.sin(s / 10)]), atol=1e-6)
    t = q.tangent(s)
    np.testing.assert_allclose(np.einsum("ij,ij->i", t, p), 0.0, atol=1e-9)  # tangent is perpendicular to radius
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, rtol=1e-14)
    assert q.curvature_maxima().size == 0                                   # constant curvature: no maxima
    assert np.array_equal(q.point(q.length)[0], [0.0, 10.0, 0.0])


def test_quarter_circle_param_round_trip_against_quad():
    q = Nurbs(**QUARTER, feed=10.0)
    curve = as_curve(q)
    for s in np.linspace(0.0, q.length, 9):
        u = q.param(s)[0]
        assert quad_length(curve, 0.0, u, q.knots) == pytest.approx(s, abs=1e-6)


@pytest.mark.parametrize("seed", [4, 5])
def test_param_round_trip_against_quad(seed):
    nurbs = random_nurbs(seed)
    curve = as_curve(nurbs)
    assert nurbs.length == pytest.approx(quad_length(curve, 1.0, 4.0, nurbs.knots), abs=1e-6)
    for s in np.random.default_rng(seed).uniform(0, nurbs.length, 6):
        u = nurbs.param(s)[0]
        assert quad_length(curve, 1.0, u, nurbs.knots) == pytest.approx(s, abs=1e-6)


def test_butterfly_param_round_trip_against_quad(butterfly):
    curve = as_curve(butterfly)
    knots = butterfly.knots
    # cumulative quad length at the knots once, then only the last partial span per sample
    spans = np.unique(knots)
    at_knot = np.concatenate([[0.0], np.cumsum([quad_length(curve, a, b, knots)
                                                for a, b in zip(spans[:-1], spans[1:])])])
    assert butterfly.length == pytest.approx(at_knot[-1], abs=1e-6)
    for s in np.random.default_rng(7).uniform(0, butterfly.length, 8):
        u = butterfly.param(s)[0]
        j = np.searchsorted(spans, u, side="right") - 1
        assert at_knot[j] + quad_length(curve, spans[j], u, knots) == pytest.approx(s, abs=1e-6)


def test_param_is_vectorized_and_monotone(butterfly):
    s = np.linspace(0, butterfly.length, 100_001)
    u = butterfly.param(s)
    assert u.shape == s.shape and np.all(np.diff(u) > 0)
    assert u[0] == 0.0 and u[-1] == 1.0
    np.testing.assert_allclose(butterfly.arclength(u), s, atol=1e-9)      # table + Newton vs GL from nodes


def test_degree_one_is_the_control_polygon_whatever_the_weights():
    pts = np.array([[0, 0, 0], [3, 4, 0], [3, 4, 12], [-1, 1, 12]], float)
    poly = Nurbs(1, pts, [1.0, 3.0, 0.25, 2.0], [0, 0, 0.2, 0.7, 1, 1], feed=1.0)
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)                    # 5, 12, 5
    assert poly.length == pytest.approx(legs.sum(), abs=1e-9)
    corners = np.cumsum(legs)[:-1]
    np.testing.assert_allclose(poly.point(corners), pts[1:3], atol=1e-9)
    np.testing.assert_allclose(poly.point(2.5), [[1.5, 2.0, 0.0]], atol=1e-9)   # arc length, not parameter
    np.testing.assert_allclose(poly.curvature(np.array([1.0, 8.0, 20.0])), 0.0, atol=1e-12)


def test_zero_speed_at_the_start_is_handled():
    # P0 == P1: C'(0) = 0 (the curve still starts smoothly along P2 - P0)
    pts = [[0, 0, 0], [0, 0, 0], [10, 5, 0], [20, 0, 3]]
    cub = Nurbs(3, pts, [1, 2, 1, 1], [0, 0, 0, 0, 1, 1, 1, 1], feed=1.0)
    curve = as_curve(cub)
    assert cub.length == pytest.approx(quad_length(curve, 0.0, 1.0, cub.knots), abs=1e-6)
    for s in (1e-7, 1e-3, 0.5, 7.0, cub.length - 1e-6):
        assert quad_length(curve, 0.0, cub.param(s)[0], cub.knots) == pytest.approx(s, abs=1e-6)
    assert np.array_equal(cub.point(cub.length)[0], [20.0, 0.0, 3.0])


# ------------------------------------------------------------------------------ curvature maxima

def test_parabola_curvature_maximum_at_the_vertex():
    # the quadratic Bezier (-1,1), (0,-1), (1,1) is y = x^2 for x in [-1, 1]: kappa(0) = 2
    par = Nurbs(2, [[-1, 1, 0], [0, -1, 0], [1, 1, 0]], [1, 1, 1], [0, 0, 0, 1, 1, 1], feed=1.0)
    half = math.sqrt(5) / 2 + math.asinh(2) / 4                               # int_0^1 sqrt(1 + 4x^2) dx
    assert par.length == pytest.approx(2 * half, abs=1e-9)
    maxima = par.curvature_maxima()
    assert maxima.shape == (1,) and maxima[0] == pytest.approx(half, abs=1e-9)
    assert par.curvature(maxima)[0] == pytest.approx(2.0, rel=1e-12)
    np.testing.assert_allclose(par.point(maxima), [[0, 0, 0]], atol=1e-9)


def test_half_ellipse_curvature_maximum_at_the_vertex():
    # the half circle scaled by 2 in x: ellipse a = 20, b = 10; vertex (20, 0) has kappa = a / b^2 = 0.2
    h = math.sqrt(2) / 2
    ell = Nurbs(2, [[0, -10, 0], [20, -10, 0], [20, 0, 0], [20, 10, 0], [0, 10, 0]], [1, h, 1, h, 1],
                [0, 0, 0, 0.5, 0.5, 1, 1, 1], feed=1.0)
    quarter = 20 * ellipe(1 - (10 / 20) ** 2)                                # a E(e^2)
    assert ell.length == pytest.approx(2 * quarter, abs=1e-6)
    maxima = ell.curvature_maxima()
    assert maxima.shape == (1,) and maxima[0] == pytest.approx(quarter, abs=1e-6)
    assert ell.curvature(maxima)[0] == pytest.approx(0.2, rel=1e-9)


# ------------------------------------------------------------------------------ butterfly facts

def test_butterfly_reference_figures(butterfly):
    """REFERENCE section 2 (computed independently of this code)."""
    assert round(butterfly.length, 3) == 382.860
    maxima = butterfly.curvature_maxima()
    assert maxima.size == 37
    assert np.all(np.diff(maxima) > 0) and maxima[0] > 0 and maxima[-1] < butterfly.length
    kappa = butterfly.curvature(maxima)
    assert round(float(kappa.max()), 2) == 43.25
    u = np.linspace(0.0, 1.0, 200_001)
    assert round(float(butterfly.speed(u).min())) == 40
    assert float(butterfly.curvature_at(u).max()) <= kappa.max() * (1 + 1e-9)   # the refined max is the max
    p = butterfly.evaluate(u)
    np.testing.assert_allclose(p.min(axis=0)[:2], [5.9208, 6.7836], atol=1e-4)
    np.testing.assert_allclose(p.max(axis=0)[:2], [103.0828, 65.6658], atol=1e-4)


def test_butterfly_maxima_are_local_maxima(butterfly):
    maxima = butterfly.curvature_maxima()
    k0 = butterfly.curvature(maxima)
    for ds in (1e-3, -1e-3):
        assert np.all(butterfly.curvature(maxima + ds) < k0)


# ------------------------------------------------------------------------------ validation

@pytest.mark.parametrize("change, message", [
    (dict(degree=0), "degree must be a whole number >= 1"),
    (dict(degree=1.5), "degree must be a whole number >= 1"),
    (dict(control_points=[[10, 0], [10, 10], [0, 10]]), r"\(n, 3\)"),
    (dict(weights=[1, 1]), "one weight per control point"),
    (dict(weights=[1, 0, 1]), "weights must be > 0"),
    (dict(weights=[1, -2, 1]), "weights must be > 0"),
    (dict(knots=[0, 0, 0, 1, 1]), "knots"),
    (dict(knots=[0, 0, 0, 1, 1, 1, 1]), "knots"),
    (dict(knots=[0, 0, 0, 1, 1, 0.5]), "non-decreasing"),
    (dict(knots=[0, 0, 0.5, 1, 1, 1]), "clamped"),
    (dict(knots=[0, 0, 0, 0, 0, 0]), "no parameter range"),
    (dict(control_points=[[1, 1, 1]] * 3), "zero length"),
    (dict(control_points=[[10, 0, 0], [10, np.nan, 0], [0, 10, 0]]), "finite"),
    (dict(degree=3), "at least 4 control points"),
])
def test_invalid_nurbs_raise(change, message):
    with pytest.raises(ValueError, match=message):
        Nurbs(**(QUARTER | change), feed=1.0)


def test_interior_knot_multiplicity_above_degree_is_refused():
    with pytest.raises(ValueError, match="repeated more than degree"):
        Nurbs(1, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 0]], [1, 1, 1, 1], [0, 0, 0.5, 0.5, 1, 1], feed=1.0)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(4, 12), degree=st.integers(1, 3))
@example(seed=909, n=9, degree=1)
def test_random_nurbs_end_exact_and_unit_tangent(seed, n, degree):
    nurbs = random_nurbs(seed, n, degree)
    assert np.array_equal(nurbs.point(nurbs.length)[0], nurbs.control_points[-1])
    assert np.array_equal(nurbs.point(0.0)[0], nurbs.control_points[0])
    s = np.linspace(0, nurbs.length, 257)
    np.testing.assert_allclose(np.linalg.norm(nurbs.tangent(s), axis=1), 1.0, rtol=1e-12)
    # the arc-length map is consistent: chord lengths never exceed the arc-length steps, up to the map's
    # stated accuracy (each s within ``tolerance`` mm of the true arc length, so a step within 2 tolerance;
    # seed 909, with a knot interval of 2e-5, has a chord 1.4e-9 mm longer than its step)
    chords = np.linalg.norm(np.diff(nurbs.point(s), axis=0), axis=1)
    assert np.all(chords <= np.diff(s) + 2.0 * nurbs.tolerance)


def test_bench_script_runs():
    """tools/bench_geometry.py (figures in the README) runs; tiny sizes here, timing is not asserted."""
    bench = Path(__file__).resolve().parents[1] / "tools" / "bench_geometry.py"
    out = subprocess.run([sys.executable, str(bench), "--n", "1000", "--repeat", "1"], capture_output=True,
                         text=True, timeout=60, check=True).stdout
    assert "Line.point" in out and "Arc.point" in out


# ------------------------------------------------------------------ the B-spline evaluator itself

def random_bspline(rng, degree: int, n: int, dim: int, repeat: int):
    """Clamped knots (an interior knot ``repeat`` times, at most the degree) and (n, dim) coefficients of
    size ~10 about an offset of up to 500 (coordinates far from the origin)."""
    inner = np.sort(rng.uniform(0.0, 1.0, n - degree - 1))
    times = min(repeat, degree, inner.size)
    if times >= 2:
        inner[1:times] = inner[0]                             # a knot of multiplicity ``times``
        inner.sort()
    knots = np.concatenate([[0.0] * (degree + 1), inner, [1.0] * (degree + 1)]) * rng.uniform(0.1, 10.0) \
        + rng.uniform(-5.0, 5.0)
    return knots, rng.normal(size=(n, dim)) * 10.0 + rng.uniform(-500.0, 500.0, dim)


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), degree=st.integers(1, 5), extra=st.integers(0, 12),
       dim=st.integers(1, 4), repeat=st.integers(1, 5), count=st.sampled_from([1, 7, 300, 2500]),
       first=st.integers(0, 6), orders=st.integers(1, 4))
def test_bspline_matches_scipy(seed, degree, extra, dim, repeat, count, first, orders):
    """Values and derivatives (consecutive orders, some above the degree) agree with
    scipy.interpolate.BSpline's (de Boor) to 1e-12 of the curve's size (the spread of the coefficients for
    the value, the largest magnitude of each derivative for the derivatives) on random clamped knot vectors
    with repeated interior knots, at random parameters and at the knots themselves (the interval to the
    right is taken)."""
    from scipy.interpolate import BSpline as ScipyBSpline
    rng = np.random.default_rng(seed)
    knots, coefficients = random_bspline(rng, degree, degree + 1 + extra, dim, repeat)
    u = np.concatenate([rng.uniform(knots[0], knots[-1], count), knots])
    last = first + orders - 1
    got = BSpline(knots, np.ascontiguousarray(coefficients.T), degree).derivatives(u, first, last)
    assert got.shape == (orders, dim, u.size)
    reference = ScipyBSpline(knots, coefficients, degree)
    size = np.abs(coefficients - coefficients.mean(axis=0)).max()
    for nu, values in zip(range(first, last + 1), got):
        want = reference(u, nu)
        scale = size if nu == 0 else np.abs(want).max()
        np.testing.assert_allclose(values.T, want, rtol=0, atol=1e-12 * scale, err_msg=f"order {nu}")


@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_bspline_derivatives_are_the_slopes_of_the_lower_orders(degree):
    """Invariant: each derivative is the central difference of the order below, inside the knot intervals."""
    rng = np.random.default_rng(degree)
    knots, coefficients = random_bspline(rng, degree, degree + 9, 3, 1)
    inner = np.unique(knots)
    mid = 0.5 * (inner[:-1] + inner[1:])
    half = 0.25 * (inner[1:] - inner[:-1])
    u = (mid[:, None] + half[:, None] * np.linspace(-1.0, 1.0, 9)).reshape(-1)
    h = 1e-6 * (knots[-1] - knots[0])
    spline = BSpline(knots, np.ascontiguousarray(coefficients.T), degree)
    last = min(degree, 3)
    at, up, down = (spline.derivatives(x, 0, last) for x in (u, u + h, u - h))
    for nu in range(1, last + 1):
        slope = (up[nu - 1] - down[nu - 1]) / (2 * h)
        np.testing.assert_allclose(at[nu], slope, rtol=0, atol=1e-6 * np.abs(at[nu]).max())


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_rational_derivatives_match_scipy_homogeneous_quotient(degree):
    """Nurbs.derivatives (the quotient rule on the homogeneous spline) against the same rule applied to
    scipy.interpolate.BSpline's homogeneous derivatives, on random weights and knots with an interior knot
    repeated up to the degree."""
    from scipy.interpolate import BSpline as ScipyBSpline
    rng = np.random.default_rng(10 + degree)
    knots, points = random_bspline(rng, degree, degree + 8, 3, degree)
    weights = rng.uniform(0.5, 2.0, len(points))
    nurbs = Nurbs(degree, points, weights, knots, feed=10.0)
    w = weights[:, None]
    spline = ScipyBSpline(knots, np.column_stack([points * w, w]), degree)
    u = np.concatenate([rng.uniform(knots[0], knots[-1], 400), np.unique(knots)])
    h = [spline(u, nu) for nu in range(4)]
    c = h[0][:, :3] / h[0][:, 3:]
    c1 = (h[1][:, :3] - h[1][:, 3:] * c) / h[0][:, 3:]
    c2 = (h[2][:, :3] - 2 * h[1][:, 3:] * c1 - h[2][:, 3:] * c) / h[0][:, 3:]
    c3 = (h[3][:, :3] - 3 * h[1][:, 3:] * c2 - 3 * h[2][:, 3:] * c1 - h[3][:, 3:] * c) / h[0][:, 3:]
    size = np.abs(points - points.mean(axis=0)).max()
    for nu, (got, expected) in enumerate(zip(nurbs.derivatives(u, 3), (c, c1, c2, c3))):
        scale = size if nu == 0 else np.abs(expected).max()
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * scale, err_msg=f"order {nu}")
    np.testing.assert_allclose(nurbs.speed(u), np.linalg.norm(c1, axis=1), rtol=1e-12)


def test_end_knots_repeated_beyond_the_degree_are_refused():
    with pytest.raises(ValueError, match="repeated more than degree \\+ 1"):
        Nurbs(2, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 0]], [1, 1, 1, 1], [0, 0, 0, 1, 1, 1, 1], feed=1.0)
    with pytest.raises(ValueError, match="repeated more than degree \\+ 1"):
        Nurbs(1, [[0, 0, 0], [1, 0, 0], [1, 1, 0]], [1, 1, 1], [0, 0, 0, 1, 1], feed=1.0)
