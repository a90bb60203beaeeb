"""Line and Arc geometry against closed forms, an independent rotation (Rodrigues) and brute-force polylines."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc.geometry import Arc, Blend, Line, Segment

AXES = np.eye(3)


def rotate(p, c, axis: int, angle):
    """Rodrigues rotation of point p about the line through c along +axis (right-handed), vectorized in angle."""
    k = AXES[axis]
    v = np.asarray(p, float) - np.asarray(c, float)
    angle = np.atleast_1d(angle)[:, None]
    rot = v * np.cos(angle) + np.cross(k, v) * np.sin(angle) + k * (k @ v) * (1 - np.cos(angle))
    return np.asarray(c, float) + rot


def in_plane(p, axis: int):
    """Drop the normal coordinate: (n, 2)."""
    return np.delete(np.atleast_2d(p), axis, axis=1)


def r_centre(start, end, radius: float, plane: int, clockwise: bool):
    """Centre of an R-word arc (negative R: more than 180 degrees), computed here in the (u, v) plane."""
    u, v = {2: (0, 1), 1: (2, 0), 0: (1, 2)}[plane]
    a, b = np.array([start[u], start[v]]), np.array([end[u], end[v]])
    mid, chord = 0.5 * (a + b), b - a
    d = np.linalg.norm(chord)
    h = math.sqrt(radius * radius - d * d / 4)
    left = np.array([-chord[1], chord[0]]) / d           # centre of a CCW minor arc lies left of the chord
    side = (1.0 if not clockwise else -1.0) * (1.0 if radius > 0 else -1.0)
    cu, cv = mid + side * h * left
    c = np.array(start, float)
    c[u], c[v] = cu, cv
    return c


# ---------------------------------------------------------------------------------------------- Line

def test_line_lerp_tangent_curvature():
    a, b = np.array([1.0, -2.0, 0.5]), np.array([4.0, 2.0, 12.5])
    seg = Line(a, b, feed=50.0, line=7)
    assert seg.kind == "line" and isinstance(seg, Segment)
    assert seg.length == pytest.approx(13.0, rel=1e-15)                 # 3-4-12 -> 13
    s = np.linspace(0.0, 13.0, 27)
    np.testing.assert_allclose(seg.point(s), a + (s / 13.0)[:, None] * (b - a), rtol=0, atol=1e-13)
    np.testing.assert_allclose(seg.tangent(s), np.tile((b - a) / 13.0, (27, 1)), atol=1e-15)
    assert np.all(seg.curvature(s) == 0.0)
    assert seg.curvature_maxima().size == 0
    assert (seg.feed, seg.rapid, seg.line, seg.blend) == (50.0, False, 7, Blend())


def test_line_end_points_exact_and_clipped():
    a, b = [0.1, 0.2, 0.3], [0.7, 1.0 / 3.0, -2.2]
    seg = Line(a, b, feed=1.0, rapid=True)
    assert np.array_equal(seg.point(seg.length)[0], np.array(b))
    assert np.array_equal(seg.point(0.0)[0], np.array(a))
    assert np.array_equal(seg.point(seg.length + 5.0)[0], np.array(b))   # clipped to [0, length]
    assert np.array_equal(seg.point(-1.0)[0], np.array(a))
    assert seg.point(0.5).shape == (1, 3) and seg.curvature(0.5).shape == (1,)
    assert seg.rapid


def test_zero_length_line():
    seg = Line([1, 2, 3], [1, 2, 3], feed=10.0)
    assert seg.length == 0.0
    np.testing.assert_array_equal(seg.point([0.0, 1.0]), [[1, 2, 3], [1, 2, 3]])
    np.testing.assert_array_equal(seg.tangent([0.0]), [[0, 0, 0]])


@pytest.mark.parametrize("bad", [[0, 0], [0, 0, 0, 0], [0, np.nan, 0], [np.inf, 0, 0], "abc"])
def test_line_rejects_bad_points(bad):
    with pytest.raises(ValueError, match="three finite coordinates"):
        Line([0, 0, 0], bad, feed=1.0)


# ----------------------------------------------------------------------------------------------- Arc

def test_g17_g3_quarter_passes_through_expected_points():
    arc = Arc([1, 0, 0], [0, 1, 0], [0, 0, 0], plane=2, clockwise=False, feed=1.0)
    assert arc.kind == "arc" and isinstance(arc, Segment)
    assert arc.sweep == pytest.approx(math.pi / 2, rel=1e-15)
    assert arc.length == pytest.approx(math.pi / 2, rel=1e-15)
    h = math.sqrt(0.5)
    np.testing.assert_allclose(arc.point(arc.length / 2), [[h, h, 0]], atol=1e-15)
    np.testing.assert_allclose(arc.tangent(0.0), [[0, 1, 0]], atol=1e-15)   # CCW: leaves (1,0) towards +Y
    assert arc.curvature(0.3)[0] == pytest.approx(1.0, rel=1e-14)


def test_g17_g2_takes_the_long_way():
    arc = Arc([1, 0, 0], [0, 1, 0], [0, 0, 0], plane=2, clockwise=True, feed=1.0)
    assert arc.sweep == pytest.approx(1.5 * math.pi, rel=1e-15)
    h = math.sqrt(0.5)
    np.testing.assert_allclose(arc.point(arc.length / 2), [[-h, -h, 0]], atol=1e-15)
    np.testing.assert_allclose(arc.tangent(0.0), [[0, -1, 0]], atol=1e-15)


def test_g18_g3_turns_from_plus_z_towards_plus_x():
    # positive rotation about +Y carries +Z onto +X
    arc = Arc([0, 0, 1], [1, 0, 0], [0, 0, 0], plane=1, clockwise=False, feed=1.0)
    assert arc.sweep == pytest.approx(math.pi / 2, rel=1e-15)
    np.testing.assert_allclose(arc.tangent(0.0), [[1, 0, 0]], atol=1e-15)
    h = math.sqrt(0.5)
    np.testing.assert_allclose(arc.point(arc.length / 2), [[h, 0, h]], atol=1e-15)


def test_g19_g3_turns_from_plus_y_towards_plus_z():
    arc = Arc([0, 1, 0], [0, 0, 1], [0, 0, 0], plane=0, clockwise=False, feed=1.0)
    assert arc.sweep == pytest.approx(math.pi / 2, rel=1e-15)
    np.testing.assert_allclose(arc.tangent(0.0), [[0, 0, 1]], atol=1e-15)


@pytest.mark.parametrize("plane", [0, 1, 2])
@pytest.mark.parametrize("clockwise", [False, True])
def test_arc_matches_rodrigues_rotation(plane, clockwise):
    rng = np.random.default_rng(plane * 2 + clockwise)
    c = rng.uniform(-50, 50, 3)
    start = rotate(c + 7.5 * np.roll([1.0, 0.0, 0.0], plane + 1), c, plane, 0.3)[0]
    sweep = 2.2                                                       # rad, more than 90 degrees
    sign = -1.0 if clockwise else 1.0
    end = rotate(start, c, plane, sign * sweep)[0]
    arc = Arc(start, end, c, plane=plane, clockwise=clockwise, feed=1.0)
    assert arc.radius == pytest.approx(7.5, rel=1e-13) and arc.radius_end == pytest.approx(7.5, rel=1e-13)
    assert arc.sweep == pytest.approx(sweep, rel=1e-13)
    assert arc.length == pytest.approx(7.5 * sweep, rel=1e-13)
    np.testing.assert_allclose(arc.center, c, atol=1e-13)
    s = np.linspace(0, arc.length, 101)
    np.testing.assert_allclose(arc.point(s), rotate(start, c, plane, sign * s / 7.5), atol=1e-12)
    assert np.array_equal(arc.point(arc.length)[0], end)


@pytest.mark.parametrize("plane", [0, 1, 2])
@pytest.mark.parametrize("clockwise", [False, True])
@pytest.mark.parametrize("radius", [5.0, -5.0])
def test_r_word_centres(plane, clockwise, radius):
    start = np.array([1.0, 2.0, 3.0])
    end = start.copy()
    u, v = {2: (0, 1), 1: (2, 0), 0: (1, 2)}[plane]
    end[u] += 6.0
    end[v] += 2.0                                                       # chord sqrt(40) < 10
    c = r_centre(start, end, radius, plane, clockwise)
    arc = Arc(start, end, c, plane=plane, clockwise=clockwise, feed=1.0)
    minor = 2 * math.asin(math.sqrt(40.0) / 10.0)
    sweep = minor if radius > 0 else 2 * math.pi - minor
    assert arc.radius == pytest.approx(5.0, rel=1e-13)
    assert arc.sweep == pytest.approx(sweep, rel=1e-13)
    assert arc.length == pytest.approx(5.0 * sweep, rel=1e-13)
    pts = arc.point(np.linspace(0, arc.length, 50))
    np.testing.assert_allclose(np.linalg.norm(in_plane(pts - c, plane), axis=1), 5.0, rtol=1e-13)


@pytest.mark.parametrize("turns", [1, 2])
def test_full_circles(turns):
    start, c = [3.0, 0.0, -1.0], [0.0, 0.0, -1.0]
    arc = Arc(start, start, c, plane=2, clockwise=False, turns=turns, feed=1.0)
    assert arc.sweep == pytest.approx(2 * math.pi * turns, rel=1e-15)
    assert arc.length == pytest.approx(6 * math.pi * turns, rel=1e-15)
    np.testing.assert_allclose(arc.point(arc.length / (4 * turns)), [[0, 3, -1]], atol=1e-14)
    assert np.array_equal(arc.point(arc.length)[0], np.array(start))


def test_turns_add_full_revolutions():
    arc = Arc([1, 0, 0], [0, 1, 0], [0, 0, 0], plane=2, clockwise=False, turns=3, feed=1.0)
    assert arc.sweep == pytest.approx(math.pi / 2 + 4 * math.pi, rel=1e-15)


def test_radial_end_at_the_start_angle_is_one_spiral_turn():
    # start and end at the same angle but different radii: LinuxCNC sweeps a full turn
    arc = Arc([1, 0, 0], [1.001, 0, 0], [0, 0, 0], plane=2, clockwise=True, feed=1.0)
    assert arc.sweep == pytest.approx(2 * math.pi, rel=1e-15)
    assert arc.length == pytest.approx(2 * math.pi * 1.0005, rel=1e-6)
    theta = arc.angle(arc.length / 4)[0]
    assert theta == pytest.approx(math.pi / 2, rel=1e-3)                # speed varies by 0.1 %
    x, y, _ = arc.point(arc.length / 4)[0]
    assert math.atan2(y, x) == pytest.approx(-theta, rel=1e-12)         # G2: via -Y
    assert math.hypot(x, y) == pytest.approx(1 + 0.001 * theta / (2 * math.pi), rel=1e-12)


def test_helix_closed_forms():
    r, h, sweep = 4.0, 3.0, 2.5 * math.pi           # G17 G3 from (4,0,0), 1.25 turns, Z rises 3 mm
    end = np.array([r * math.cos(sweep), r * math.sin(sweep), h])
    arc = Arc([r, 0, 0], end, [0, 0, 0], plane=2, clockwise=False, turns=2, feed=1.0)
    assert arc.sweep == pytest.approx(sweep, rel=1e-14)
    assert arc.length == pytest.approx(math.hypot(r * sweep, h), rel=1e-14)
    c = h / sweep
    s = np.linspace(0, arc.length, 77)
    np.testing.assert_allclose(arc.curvature(s), r / (r * r + c * c), rtol=1e-13)
    p = arc.point(s)
    np.testing.assert_allclose(p[:, 2], h * s / arc.length, atol=1e-13)   # Z linear in arc length
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), r, rtol=1e-14)
    t = arc.tangent(s)
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, rtol=1e-14)
    np.testing.assert_allclose(t[:, 2], h / arc.length, rtol=1e-13)
    assert np.array_equal(arc.point(arc.length)[0], end)


def test_tangent_and_curvature_match_finite_differences_on_a_helical_spiral():
    arc = Arc([10, 0, 0], [0, -10.3, 2.0], [0, 0, 0], plane=2, clockwise=True, feed=1.0)
    s = np.linspace(0.5, arc.length - 0.5, 40)
    d = 1e-5
    fd = (arc.point(s + d) - arc.point(s - d)) / (2 * d)
    np.testing.assert_allclose(arc.tangent(s), fd, atol=1e-8)
    dt = (arc.tangent(s + d) - arc.tangent(s - d)) / (2 * d)
    np.testing.assert_allclose(arc.curvature(s), np.linalg.norm(dt, axis=1), rtol=1e-6)


def spiral_polyline(r0, r1, h0, h1, phi0, sweep, sign, n=1_000_000):
    """The LinuxCNC spiral rule written out: radius and height linear in the angle (G17, centre 0)."""
    th = np.linspace(0.0, sweep, n + 1)
    r = r0 + (r1 - r0) * th / sweep
    phi = phi0 + sign * th
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), h0 + (h1 - h0) * th / sweep])


def test_spiral_end_exact_and_length_matches_polyline():
    start, end = np.array([10.0, 0.0, 1.0]), np.array([-0.05, 10.4, 0.2])   # radius 10 -> ~10.4001
    arc = Arc(start, end, [0, 0, 0], plane=2, clockwise=False, feed=1.0)
    assert np.array_equal(arc.point(arc.length)[0], end)
    assert np.array_equal(arc.point(0.0)[0], start)
    r1 = math.hypot(end[0], end[1])
    assert (arc.radius, arc.radius_end) == (pytest.approx(10.0), pytest.approx(r1))
    poly = spiral_polyline(10.0, r1, 1.0, 0.2, 0.0, arc.sweep, 1.0)
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    assert arc.length == pytest.approx(seg.sum(), abs=1e-8)             # chord error ~1e-13 at 1e6 points
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    idx = np.linspace(0, len(poly) - 1, 41).astype(int)
    np.testing.assert_allclose(arc.point(cum[idx]), poly[idx], atol=1e-8)


def test_spiral_length_matches_closed_form():
    # L = (F(r1) - F(r0)) / r',  F(r) = (r sqrt(r^2 + a^2) + a^2 asinh(r / a)) / 2,  a^2 = r'^2 + h'^2
    arc = Arc([5, 0, 0], [0, 6, 3], [0, 0, 0], plane=2, clockwise=False, turns=2, feed=1.0)
    rp, hp = (6.0 - 5.0) / arc.sweep, 3.0 / arc.sweep
    a = math.hypot(rp, hp)
    big_f = lambda r: 0.5 * (r * math.hypot(r, a) + a * a * math.asinh(r / a))  # noqa: E731
    assert arc.length == pytest.approx((big_f(6.0) - big_f(5.0)) / rp, rel=1e-12)
    theta = np.linspace(0, arc.sweep, 9)
    s = np.array([(big_f(5.0 + rp * t) - big_f(5.0)) / rp for t in theta])
    np.testing.assert_allclose(arc.angle(s), theta, atol=1e-11)


@pytest.mark.parametrize("kwargs, message", [
    (dict(start=[0, 0, 0], end=[1, 0, 0], center=[0, 0, 0]), "start point coincides with the centre"),
    (dict(start=[1, 0, 0], end=[0, 0, 5], center=[0, 0, 0]), "end point coincides with the centre"),
    (dict(start=[1, 0, 0], end=[0, 1, 0], center=[0, 0, 0], plane=3), "plane"),
    (dict(start=[1, 0, 0], end=[0, 1, 0], center=[0, 0, 0], turns=0), "turns"),
    (dict(start=[1, 0, 0], end=[0, 1, 0], center=[0, 0, 0], turns=1.5), "turns"),
    (dict(start=[1, 0, 0], end=[0, 1, np.nan], center=[0, 0, 0]), "finite"),
])
def test_degenerate_arcs_raise(kwargs, message):
    args = dict(plane=2, clockwise=False, feed=1.0) | kwargs
    with pytest.raises(ValueError, match=message):
        Arc(args.pop("start"), args.pop("end"), args.pop("center"), **args)


coord = st.floats(-100, 100, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(cu=coord, cv=coord, h0=coord, h1=coord, r=st.floats(0.01, 200), phi0=st.floats(-4, 4),
       dphi=st.floats(-7, 7), mismatch=st.floats(-0.002, 0.002), plane=st.sampled_from([0, 1, 2]),
       clockwise=st.booleans(), turns=st.integers(1, 3))
def test_random_arcs_end_exact_and_unit_tangent(cu, cv, h0, h1, r, phi0, dphi, mismatch, plane,
                                                clockwise, turns):
    u, v = {2: (0, 1), 1: (2, 0), 0: (1, 2)}[plane]
    start, end, c = np.zeros(3), np.zeros(3), np.zeros(3)
    c[u], c[v] = cu, cv
    start[u], start[v], start[plane] = cu + r * math.cos(phi0), cv + r * math.sin(phi0), h0
    r1 = r + mismatch * r
    end[u], end[v], end[plane] = cu + r1 * math.cos(phi0 + dphi), cv + r1 * math.sin(phi0 + dphi), h1
    arc = Arc(start, end, c, plane=plane, clockwise=clockwise, turns=turns, feed=1.0)
    assert np.array_equal(arc.point(arc.length)[0], end)
    assert np.array_equal(arc.point(0.0)[0], start)
    assert 0 < arc.sweep <= 2 * math.pi * turns + 1e-12
    s = np.linspace(0, arc.length, 33)
    np.testing.assert_allclose(np.linalg.norm(arc.tangent(s), axis=1), 1.0, rtol=1e-13)
    dist = np.linalg.norm(in_plane(arc.point(s) - c, plane), axis=1)
    lo, hi = min(arc.radius, arc.radius_end), max(arc.radius, arc.radius_end)
    assert np.all(dist >= lo * (1 - 1e-12) - 1e-12) and np.all(dist <= hi * (1 + 1e-12) + 1e-12)
    # length: at least the in-plane circumference swept at the smaller radius, at most that plus the
    # rise plus the radial travel (triangle inequality on the three components of dP/dtheta)
    assert lo * arc.sweep * (1 - 1e-12) <= arc.length <= hi * arc.sweep + abs(h1 - h0) + hi - lo + 1e-9
