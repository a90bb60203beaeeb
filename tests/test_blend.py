"""Corner blending (cnc.blend): the clothoid pair against independent truths, and the stream transform.

Truths: numerical integration of the tangent angle (the clothoid's definition), chord sums (arc length),
finite differences of the points (tangent, curvature, curvature derivative), dense sampling of the distance
to the programmed polyline (deviation), and the setpoints of a post (positions within the tolerance).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from cnc.blend import BlendStats, Clothoid, blend_segments, corner_half, shape_ratios
from cnc.config import Machine
from cnc.gcode import iter_items
from cnc.geometry.frenet import frenet
from cnc.geometry import Arc, Blend, Dwell, Line, Stop
from cnc.post import Pipeline
from cnc import audit
import cnc.blend.stream as blend_stream
from cnc.blend.stoptime import CornerLimits

M = Machine()
SHARED = Path(__file__).resolve().parent.parent / ".." / "shared"


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def corner_dirs(angle_deg: float, tilt: float = 0.0, spin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions u1, u2 (deflection ``angle_deg``) in a plane turned by ``tilt`` and ``spin`` rad."""
    a = math.radians(angle_deg)
    u1, u2 = np.array([1.0, 0.0, 0.0]), np.array([math.cos(a), math.sin(a), 0.0])
    rx = np.array([[1, 0, 0], [0, math.cos(tilt), -math.sin(tilt)], [0, math.sin(tilt), math.cos(tilt)]])
    rz = np.array([[math.cos(spin), -math.sin(spin), 0], [math.sin(spin), math.cos(spin), 0], [0, 0, 1]])
    r = rz @ rx
    return r @ u1, r @ u2


def distance_to_polyline(p: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance (n,) of points p (n, 3) to the polyline through pts (m, 3)."""
    best = np.full(len(p), np.inf)
    for a, b in zip(pts[:-1], pts[1:]):
        d = b - a
        if not d @ d > 0:
            continue
        t = np.clip((p - a) @ d / (d @ d), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - (a + t[:, None] * d), axis=1))
    return best


def distance_to_items(p: np.ndarray, items: list) -> np.ndarray:
    """Exact distance (n,) of points p (n, 3) from a chain of Lines and circular XY arcs (closed forms: the
    segment's foot point; the circle where the point's angle lies within the sweep, else the nearer end)."""
    best = np.full(len(p), np.inf)
    for g in items:
        if g.kind == "line":
            d = g.end - g.start
            t = np.clip((p - g.start) @ d / (d @ d), 0.0, 1.0)
            dist = np.linalg.norm(p - (g.start + t[:, None] * d), axis=1)
        else:
            c, r = g.center, g.radius
            rel = p - c
            sign = -1.0 if g.clockwise else 1.0
            phi0 = math.atan2(g.start[1] - c[1], g.start[0] - c[0])
            delta = (sign * (np.arctan2(rel[:, 1], rel[:, 0]) - phi0)) % (2 * math.pi)
            on = delta <= g.sweep
            radial = np.hypot(np.hypot(rel[:, 0], rel[:, 1]) - r, rel[:, 2])
            ends = np.minimum(np.linalg.norm(p - g.start, axis=1), np.linalg.norm(p - g.end, axis=1))
            dist = np.where(on, radial, ends)
        best = np.minimum(best, dist)
    return best


def test_points_are_the_integral_of_the_tangent_angle():
    u1, u2 = corner_dirs(70.0, 0.4, 1.1)
    v = np.array([1.0, 2.0, 3.0])
    c = Clothoid(v, u1, u2, 0.7, feed=10.0)
    n = c.n
    # the definition: theta(s) = D s^2 / (2 L^2) on the first half, mirrored on the second
    def rhs(s, y):
        sig = s if s <= c.half else 2 * c.half - s
        th = 0.5 * c.deflection * (sig / c.half) ** 2
        if s > c.half:
            th = c.deflection - th
        return [math.cos(th), math.sin(th)]
    s_eval = np.linspace(0.0, c.length, 41)
    sol = solve_ivp(rhs, (0.0, c.length), [0.0, 0.0], t_eval=s_eval, rtol=1e-12, atol=1e-14, max_step=0.01)
    expect = c.start + sol.y[0][:, None] * u1 + sol.y[1][:, None] * n
    assert np.abs(c.point(s_eval) - expect).max() <= 1e-10
    assert np.array_equal(c.point(0.0)[0], c.start) and np.array_equal(c.point(c.length)[0], c.end)
    # start and end lie on the two lines, d from the vertex
    assert np.allclose(c.start, v - c.trim * u1, atol=1e-15) and np.allclose(c.end, v + c.trim * u2, atol=1e-15)


@pytest.mark.parametrize("angle", [0.5, 4.0, 45.0, 90.0, 135.0, 179.0])
def test_arc_length_tangent_curvature_against_the_points(angle):
    u1, u2 = corner_dirs(angle, 0.3, -0.8)
    c = Clothoid(np.zeros(3), u1, u2, 0.05, feed=10.0)
    s = np.linspace(0.0, c.length, 200001)
    p = c.point(s)
    chords = np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
    assert chords == pytest.approx(c.length, rel=1e-9)
    s = np.linspace(0.0, c.length, 1001)          # finite differences: h = 1e-4 mm (rounding ~1e-8)
    p = c.point(s)
    h = s[1] - s[0]
    t_fd = (p[2:] - p[:-2]) / (2 * h)
    third = c.peak_curvature ** 2 + c.deflection / c.half ** 2       # |P'''| <= kappa^2 + |kappa'|
    assert np.abs(t_fd - c.tangent(s[1:-1])).max() <= h * h * third / 6 + 1e-9
    k_fd = np.linalg.norm((p[2:] - 2 * p[1:-1] + p[:-2]) / h ** 2, axis=1)
    k = c.curvature(s[1:-1])
    inner = np.abs(s[1:-1] - c.half) > 1.5 * h      # the curvature has its corner (kappa' jumps) at the middle
    assert np.abs(k_fd - k)[inner].max() <= 1e-5 * c.peak_curvature
    dk = np.gradient(k, h)
    assert np.abs(dk[inner] - c.curvature_derivative(s[1:-1])[inner]).max() <= 1e-6 * c.deflection / c.half ** 2
    assert c.curvature(c.half)[0] == pytest.approx(c.peak_curvature) and c.curvature_maxima()[0] == c.half


@settings(max_examples=60, deadline=None)
@given(angle=st.floats(0.5, 179.0), la=st.floats(0.01, 50.0), lb=st.floats(0.01, 50.0),
       tol=st.floats(1e-4, 0.5), tilt=st.floats(-3.0, 3.0), spin=st.floats(-3.0, 3.0))
def test_random_corner_within_tolerance_and_curvature_continuous(angle, la, lb, tol, tilt, spin):
    u1, u2 = corner_dirs(angle, tilt, spin)
    v = np.array([3.0, -2.0, 1.0])
    a, b = v - la * u1, v + lb * u2
    items = [Line(a, v, feed=50.0, blend=Blend("G64", tol)), Line(v, b, feed=50.0, blend=Blend("G64", tol))]
    stats = BlendStats()
    out = list(blend_segments(items, 0.01, stats))
    assert stats.blended == 1 and stats.kept == 0 and [g.kind for g in out] == ["line", "clothoid", "line"]
    first, c, last = out
    # the chain is continuous; the first line (its start is no corner) gives at most 3/4, the second (the
    # corner at its start) at most half
    assert np.array_equal(first.end, c.start) and np.array_equal(c.end, last.start)
    assert np.array_equal(first.start, a) and np.array_equal(last.end, b)
    assert c.trim <= min(0.75 * la, 0.5 * lb) * (1 + 1e-12)
    # G2 at both ends: tangents and curvature (0 on a line) match the neighbours
    assert np.abs(c.tangent(0.0)[0] - u1).max() <= 1e-12 and np.abs(c.tangent(c.length)[0] - u2).max() <= 1e-12
    assert abs(c.curvature(0.0)[0]) <= 1e-9 and abs(c.curvature(c.length)[0]) <= 1e-9
    # deviation: dense sampling against the programmed polyline, within the tolerance and the closed form
    p = c.point(np.linspace(0.0, c.length, 4001))
    dev = distance_to_polyline(p, np.array([a, v, b])).max()
    assert dev <= tol and dev == pytest.approx(c.deviation, rel=1e-6, abs=1e-13)


def test_the_tolerance_binds_when_the_lines_are_long():
    u1, u2 = corner_dirs(90.0)
    half = corner_half(math.pi / 2, 0.01, 10.0)
    c = Clothoid(np.zeros(3), u1, u2, half, feed=1.0)
    assert c.deviation == pytest.approx(0.01, rel=1e-8) and c.deviation <= 0.01
    d_ratio, dev_ratio = shape_ratios(math.pi / 2)
    # symmetric pair: the middle point is on the bisector, at the deviation from both lines
    mid = c.point(c.half)[0]
    assert mid == pytest.approx([-c.deviation, c.deviation, 0.0], abs=1e-15)
    assert c.trim == pytest.approx(half * d_ratio)


def test_polyline_gets_its_real_curvature():
    # a circle of radius 5 approximated by 0.05 mm chords: the run is fitted by one spline whose curvature is
    # the circle's (1/r), not 0 on the chords and a peak at each joint, within the tolerance of the chords
    r, n = 5.0, 200
    ang = np.linspace(0.0, 2 * math.pi * n * 0.05 / (2 * math.pi * r), n + 1)
    pts = np.column_stack([r * np.cos(ang), r * np.sin(ang), np.zeros(n + 1)])
    items = [Line(p, q, feed=50.0) for p, q in zip(pts[:-1], pts[1:])]
    stats = BlendStats()
    out = list(blend_segments(items, 0.01, stats))
    assert [g.kind for g in out] == ["nurbs"] and stats.kept == 0
    curve = out[0]
    assert np.array_equal(curve.start, pts[0]) and np.array_equal(curve.end, pts[-1])
    s = np.linspace(0.0, curve.length, 2001)
    k = curve.curvature(s)
    inner = (s > 0.5) & (s < curve.length - 0.5)          # the free ends of the fit bend a little more or less
    assert np.abs(k[inner] * r - 1.0).max() <= 0.05
    assert distance_to_polyline(curve.point(s), pts).max() <= 0.01
    # the chords' own length and the curve's agree to the sag of the chords
    assert curve.length == pytest.approx(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum(), rel=1e-4)


def test_a_line_cut_into_short_pieces_is_not_fitted():
    # 40 collinear 0.025 mm pieces, then a 90 degree turn: no spline (its curvature would be noise), the
    # corner a clothoid pair within the tolerance of the vertex; the pieces stay the programmed lines
    xs = np.linspace(0.0, 1.0, 41)
    pts = [np.array([x, 0.0, 0.0]) for x in xs] + [np.array([1.0, 1.0, 0.0])]
    items = [Line(p, q, feed=50.0) for p, q in zip(pts[:-1], pts[1:])]
    stats = BlendStats()
    out = list(blend_segments(items, 0.01, stats))
    assert stats.fitted == 0 and stats.kept == 0 and stats.blended == 1
    assert [g.kind for g in out].count("clothoid") == 1 and "nurbs" not in [g.kind for g in out]
    assert distance_to_polyline(dense(out, 50), np.array(pts)).max() <= 0.01 * (1 + 1e-9)


@pytest.mark.parametrize("mode,p", [("G61", None), ("G61.1", None), ("G64", 0.0)])
def test_exact_modes_and_p0_keep_the_corner(mode, p):
    bl = Blend(mode, p)
    items = [Line([0, 0, 0], [1, 0, 0], feed=5.0, blend=bl), Line([1, 0, 0], [1, 1, 0], feed=5.0, blend=bl)]
    stats = BlendStats()
    out = list(blend_segments(items, 0.01, stats))
    assert out == items and (stats.blended, stats.kept) == (0, 1)


def g2_joints(segs: list, tol_kappa: float = 1e-9) -> None:
    """Every joint of a chain: the same point, unit tangent and curvature vector kappa N on both sides."""
    for g, h in zip(segs[:-1], segs[1:]):
        (ta, ka, _), (tb, kb, _) = (x[-1] for x in frenet(g, np.array([g.length]))), \
            (x[0] for x in frenet(h, np.array([0.0])))
        assert np.abs(g.end - h.start).max() <= 1e-9
        assert np.abs(ta - tb).max() <= 1e-9 and np.abs(ka - kb).max() <= tol_kappa


def dense(segs: list, n: int = 400) -> np.ndarray:
    return np.concatenate([g.point(np.linspace(0.0, g.length, n)) for g in segs])


def test_line_into_a_tangent_arc_gets_a_g2_quintic_within_tolerance():
    arc = Arc([2, 0, 0], [3, 1, 0], [2, 1, 0], plane=2, clockwise=False, feed=5.0)   # tangent to +X at start
    items = [Line([0, 0, 0], [2, 0, 0], feed=5.0), arc, Dwell(0.1), Line([3, 1, 0], [3, 2, 0], feed=5.0),
             Stop("M2")]
    stats = BlendStats()
    warnings: list[str] = []
    out = list(blend_segments(items, 0.01, stats, warnings))
    # line -> arc is tangent but the curvature jumps from 0 to 1: a quintic; the dwell ends the chain
    assert [getattr(g, "kind", type(g).__name__) for g in out] == ["line", "nurbs", "arc", "Dwell", "line", "Stop"]
    assert (stats.blended, stats.kept) == (1, 0) and not warnings
    chain = out[:3]
    g2_joints(chain)
    assert np.array_equal(chain[0].start, items[0].start) and np.array_equal(chain[-1].end, arc.end)
    assert distance_to_items(dense(chain, 1000), [items[0], arc]).max() <= 0.01


@settings(max_examples=20, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["line", "arc", "cw"]), st.floats(0.5, 5.0), st.floats(-2.5, 2.5)),
                min_size=2, max_size=6), st.floats(1e-3, 0.1))
def test_random_line_arc_chains_are_g2_and_within_tolerance(moves, tol):
    # a chain of lines and arcs turning by random angles at each joint (corners and tangent joints)
    p, heading, items = np.zeros(3), 0.0, []
    for kind, size, turn in moves:
        heading += turn if items else 0.0
        u = np.array([math.cos(heading), math.sin(heading), 0.0])
        if kind == "line":
            q = p + size * u
            items.append(Line(p, q, feed=20.0, blend=Blend("G64", tol)))
        else:
            left = np.array([-u[1], u[0], 0.0]) * (1 if kind == "arc" else -1)
            c = p + size * left
            sweep = 1.2
            ang0 = math.atan2(p[1] - c[1], p[0] - c[0]) + (sweep if kind == "arc" else -sweep)
            q = c + size * np.array([math.cos(ang0), math.sin(ang0), 0.0])
            items.append(Arc(p, q, c, plane=2, clockwise=kind == "cw", feed=20.0, blend=Blend("G64", tol)))
            heading += sweep if kind == "arc" else -sweep
        p = items[-1].end
    stats = BlendStats()
    out = list(blend_segments(items, 0.01, stats))
    assert np.array_equal(out[0].start, items[0].start) and np.array_equal(out[-1].end, items[-1].end)
    if stats.kept == 0:
        g2_joints(out, 1e-7)
    assert distance_to_items(dense(out, 200), items).max() <= tol * (1 + 1e-9)


def test_collinear_and_zero_length_lines():
    items = [Line([0, 0, 0], [1, 0, 0], feed=5.0), Line([1, 0, 0], [1, 0, 0], feed=5.0),
             Line([1, 0, 0], [2, 0, 0], feed=5.0)]
    stats = BlendStats()
    out = list(blend_segments(items, 0.01, stats))
    assert out == [items[0], items[2]] and (stats.blended, stats.kept) == (0, 0)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10), st.floats(-3, 3)), min_size=3, max_size=12),
       st.floats(1e-3, 0.2))
def test_random_chain_stays_within_tolerance(points, tol):
    pts = np.array(points)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-3])
    pts = pts[keep]
    if len(pts) < 3:
        return
    items = [Line(p, q, feed=20.0, blend=Blend("G64", tol)) for p, q in zip(pts[:-1], pts[1:])]
    out = list(blend_segments(items, 0.01))
    for g, h in zip(out[:-1], out[1:]):
        # two corners that took all of a line meet where it was (to rounding; the cutter's zero length)
        assert np.array_equal(g.end, h.start) or np.abs(g.end - h.start).max() <= 1e-9
        assert np.abs(g.tangent(g.length)[0] - h.tangent(0.0)[0]).max() <= 1e-9 or \
            {g.kind, h.kind} == {"line"}            # line -> line: a corner kept (never here) or collinear
        assert abs(g.curvature(g.length)[0] - h.curvature(0.0)[0]) <= 1e-9
    assert np.array_equal(out[0].start, pts[0]) and np.array_equal(out[-1].end, pts[-1])
    s = np.concatenate([g.point(np.linspace(0, g.length, 200)) for g in out])
    assert distance_to_polyline(s, pts).max() <= tol


def setpoints(lines: list[str]) -> np.ndarray:
    pipe = Pipeline(lines, M)
    return np.concatenate([c.position for c in pipe.chunks()]), pipe


@pytest.mark.parametrize("tol", [0.5, 1.0])
def test_post_of_a_square_follows_the_corner_within_tolerance(tol):
    sq = np.array([[0, 0, 0], [20, 0, 0], [20, 20, 0], [0, 20, 0], [0, 0, 0]], dtype=float)
    lines = ["G21 G90 G64 P%g G1 F3000" % tol] + [f"X{x:g} Y{y:g}" for x, y, _ in sq[1:]] + ["M2"]
    pos, pipe = setpoints(lines)
    dev = distance_to_polyline(pos, sq)
    assert dev.max() <= tol * (1 + 1e-9) and dev.max() > 0.5 * tol
    assert not any("not blended" in w for w in pipe.warnings)
    # the corners are crossed faster than a stop: the axis velocity never returns to 0 mid-program
    v = np.linalg.norm(np.diff(pos, axis=0), axis=1) / M.motion.period_s
    moving = v[np.argmax(v > 1.0):len(v) - np.argmax(v[::-1] > 1.0)]
    assert moving.min() > 0.1


def test_post_under_g61_counts_the_corners_it_cannot_blend():
    lines = ["G21 G90 G61 G1 F3000", "X10", "Y10", "G64 P0", "X0", "M2"]
    _, pipe = setpoints(lines)
    assert any(w.startswith("2 corners not blended") for w in pipe.warnings)


@pytest.mark.skipif(not (SHARED / "lcnc_tp" / "quick-tests-square.ngc").is_file(), reason="../shared absent")
def test_lcnc_square_stays_within_the_default_tolerance():
    path = SHARED / "lcnc_tp" / "quick-tests-square.ngc"
    items = [g for g in iter_items(path.read_text().splitlines(), M) if hasattr(g, "length")]
    programmed = np.concatenate([items[0].start[None, :]] + [g.end[None, :] for g in items])
    pos, _ = setpoints(path.read_text().splitlines())
    assert distance_to_polyline(pos, programmed).max() <= 0.01 * (1 + 1e-9)


@pytest.mark.parametrize("angle", [3.0, 90.0, 160.0])
def test_frenet_derivatives_are_those_of_the_points(angle):
    u1, u2 = corner_dirs(angle, 0.7, 0.2)
    c = Clothoid(np.array([1.0, 1.0, 1.0]), u1, u2, 0.2, feed=1.0)
    s = np.linspace(0.0, c.length, 4001)
    h = s[1] - s[0]
    t, r2, r3 = c.frenet(s)
    p = c.point(s)
    inner = slice(2, -2)
    assert np.abs(np.gradient(p, h, axis=0) - t)[inner].max() <= 1e-6
    away = np.abs(s - c.half) > 3 * h              # r'' has a corner and r''' a jump at the middle
    scale = c.peak_curvature
    assert np.abs(np.gradient(t, h, axis=0) - r2)[away][2:-2].max() <= 1e-5 * scale
    assert np.abs(np.gradient(r2, h, axis=0) - r3)[away][2:-2].max() <= 1e-5 * (scale / c.half + scale ** 2)
    assert np.allclose(np.linalg.norm(r2, axis=1), c.curvature(s), rtol=0, atol=1e-12)


def fillet_chain(sweep: float, radius: float, la: float, lb: float, tol: float) -> list:
    """Line along +X, a tangent CCW arc of ``radius`` turning by ``sweep`` (a CAM fillet), a tangent line."""
    p1 = np.array([la, 0.0, 0.0])
    c = p1 + np.array([0.0, radius, 0.0])
    p2 = c + radius * np.array([math.sin(sweep), -math.cos(sweep), 0.0])
    u = np.array([math.cos(sweep), math.sin(sweep), 0.0])
    mode = Blend("G64", tol)
    return [Line([0, 0, 0], p1, feed=13.0, blend=mode), Arc(p1, p2, c, plane=2, clockwise=False, feed=13.0, blend=mode),
            Line(p2, p2 + lb * u, feed=13.0, blend=mode)]


@settings(max_examples=25, deadline=None)
@given(st.floats(0.02, 1.2), st.floats(0.1, 2.0), st.floats(0.2, 3.0), st.floats(0.2, 3.0), st.floats(2e-3, 0.05))
def test_a_corner_rounding_arc_is_taken_whole_into_one_transition(sweep, radius, la, lb, tol):
    # the arc's distance from the corner of its tangents, r (sec(sweep/2) - 1), decides whether one transition
    # across it is tried; whatever is chosen, the path is G2 and within tol of the programmed lines and arc
    items = fillet_chain(sweep, radius, la, lb, tol)
    stats = BlendStats()
    out = list(blend_segments(items, 0.01, stats))
    assert np.array_equal(out[0].start, items[0].start) and np.array_equal(out[-1].end, items[-1].end)
    assert stats.kept == 0
    g2_joints(out, 1e-7)
    assert distance_to_items(dense(out, 400), items).max() <= tol * (1 + 1e-9)
    kinds = [g.kind for g in out]
    if stats.absorbed:
        assert kinds == ["line", "nurbs", "line"] and stats.blended == 2
    if radius * (1 / math.cos(sweep / 2) - 1) > 16 * tol or sweep >= math.pi / 2:
        assert stats.absorbed == 0


def test_a_fillet_is_absorbed_and_the_post_holds_every_limit(monkeypatch):
    # a CamBam-like fillet: 0.5 mm radius turning 10 degrees between two lines, 0.01 mm default tolerance
    items = fillet_chain(math.radians(10.0), 0.5, 2.0, 2.0, 0.01)
    stats = BlendStats()
    out = list(blend_segments(items, 0.01, stats))
    assert stats.absorbed == 1 and [g.kind for g in out] == ["line", "nurbs", "line"]
    assert out[1].deviation <= 0.01
    assert distance_to_items(dense(out[1:2], 2000), items).max() <= out[1].deviation * (1 + 1e-9)
    # posted: within the tolerance of the programmed lines and arc, every axis and path limit held, and
    # faster than a transition at each end of the arc (absorption switched off)
    a, c = items[1].end, items[1].center
    lines = ["G21 G90 G64 G1 F780", "X2", f"G3 X{a[0]:.6f} Y{a[1]:.6f} I0 J0.5", f"G1 X{items[2].end[0]:.6f} "
             f"Y{items[2].end[1]:.6f}", "M2"]
    pipe = Pipeline(lines, M)
    chunks = list(pipe.chunks())
    pos, s = np.concatenate([k.position for k in chunks]), np.concatenate([k.s for k in chunks])
    assert distance_to_items(pos, items).max() <= 0.01 * (1 + 1e-9)
    result = audit.audit_arrays(s, pos, M.motion.period_s, audit.axis_limits(M), audit.path_limits(M))
    assert not result.axis_over.any() and not result.path_over.any()
    monkeypatch.setattr(blend_stream, "ABSORB_MAX_SWEEP", 0.0)
    slow = np.concatenate([k.position for k in Pipeline(lines, M).chunks()])
    assert len(slow) > len(pos)


def _cycle(lines: list[str]) -> float:
    return (len(setpoints(lines)[0]) - 1) * M.motion.period_s


@pytest.mark.parametrize("leg,tol", [(20, 0.01), (20, 0.1), (20, 1.0), (5, 0.01), (5, 0.5)])
def test_square_corners_take_the_faster_of_pair_and_stop(leg, tol, monkeypatch):
    """The post's cycle is that of the faster of two independent posts: every corner stopped at (G61) and
    every corner blended (the stop-time choice switched off)."""
    sq = [(leg, 0), (leg, leg), (0, leg), (0, 0)] * 2
    prog = lambda mode: [f"G21 G90 {mode} G1 F3000"] + [f"X{x:g} Y{y:g}" for x, y in sq] + ["M2"]
    _faster_of_pair_and_stop(prog, tol, monkeypatch)


@pytest.mark.parametrize("step", [0.025, 0.2])
def test_runs_of_short_collinear_lines_take_the_faster_at_their_corner(step, monkeypatch):
    """A corner between two runs of short collinear lines is approached at the runs' speed, not a line's."""
    n = int(round(2.0 / step))
    run = lambda dy: [f"X{step * i:.4f} Y0" for i in range(1, n + 1)]
    # the stop at the corner alone: a dwell of no time there, the runs still blended (G61 would not be)
    prog = lambda mode: (["G21 G90 G64 P0.01 G1 F6000"] + run(0) + (["G4 P0"] if mode == "G61" else [])
                         + [f"X2 Y{step * i:.4f}" for i in range(1, n + 1)] + ["M2"])
    _faster_of_pair_and_stop(prog, 0.01, monkeypatch)


def _faster_of_pair_and_stop(prog, tol: float, monkeypatch) -> None:
    chosen, stop = _cycle(prog(f"G64 P{tol}")), _cycle(prog("G61"))
    monkeypatch.setattr(CornerLimits, "of_machine", classmethod(lambda cls, machine: None))
    blend = _cycle(prog(f"G64 P{tol}"))
    assert chosen == pytest.approx(min(stop, blend), abs=1.5 * M.motion.period_s)


def test_corner_limits_closed_forms():
    lim = CornerLimits(100.0, 1000.0, 30000.0)
    for x in (1e-4, 0.01, 0.1, 1.0, 10.0):            # both branches of the S-curve from rest
        v = lim.reach(x)
        assert 0.5 * v * lim.ramp_time(v) == pytest.approx(x, rel=1e-12)
    for dv in (1.0, 33.0, 34.0, 90.0):                 # T from the phases: jerk to A, constant A, jerk down
        a_peak = min(1000.0, math.sqrt(dv * 30000.0))
        assert lim.ramp_time(dv) == pytest.approx(2 * a_peak / 30000.0 + (dv - a_peak ** 2 / 30000.0) / a_peak)
    # the crossing bound is at least the cutter's cap of the same pair (any share)
    from cnc.spans.cut import _clothoid_cap
    from cnc.spans.limits import Budget
    for deg, tol in ((45, 0.01), (90, 0.01), (135, 0.1), (179, 0.01)):
        d = math.radians(deg)
        half = corner_half(d, tol, 10.0)
        budget = Budget.of(M)
        v = lim.crossing(d, half)
        for share in (1e-3, 0.5):
            assert v >= _clothoid_cap(d / half, d / half ** 2, budget.shared((share, share))) > 0
