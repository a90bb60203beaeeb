"""Per-axis limits at every period (cnc.audit, cnc.spans.limits.Budget): random programs of lines, arcs,
helices and NURBS posted and audited from their setpoints; the audit's differences against a direct
computation; the budget's bounds against the exact axis derivatives of a curve."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cnc.audit import audit_arrays, audit_npz, axis_limits, path_limits
from cnc.cli import main
from cnc.config import Machine
from cnc.post import Pipeline
from cnc.spans.limits import Budget, velocity_limit

M = Machine()
TS = M.motion.period_s


def setpoints(lines: list[str]) -> tuple[np.ndarray, np.ndarray]:
    chunks = list(Pipeline(lines, M).chunks())
    return np.concatenate([c.s for c in chunks]), np.concatenate([c.position for c in chunks])


def padded_differences(p: np.ndarray) -> list[np.ndarray]:
    """Independent: backward differences of the rows with 3 rest rows before and after."""
    q = np.concatenate([np.repeat(p[:1], 3, axis=0), p, np.repeat(p[-1:], 3, axis=0)])
    v = np.diff(q, axis=0) / TS
    a = np.diff(v, axis=0) / TS
    return [v, a, np.diff(a, axis=0) / TS]


def move(kind: int, x: float, y: float, z: float, u: float, w: float, f: int) -> tuple[str, tuple]:
    """One block from (x, y, z): 0 line, 1 arc, 2 helix, 3 NURBS (degree 3, 4 control points)."""
    if kind == 0:
        p = (x + u, y + w, z + 0.3 * w)
        return f"G1 X{p[0]:.4f} Y{p[1]:.4f} Z{p[2]:.4f} F{f}", p
    if kind in (1, 2):
        r = 1.0 + abs(u)
        cx, cy = x + r, y
        ang = math.pi * (0.3 + 0.5 * abs(w) / 3)
        p = (cx - r * math.cos(ang), cy + r * math.sin(ang), z + (0.5 * w if kind == 2 else 0.0))
        return f"G2 X{p[0]:.4f} Y{p[1]:.4f} Z{p[2]:.4f} I{r:.4f} J0 F{f}", p
    pts = [(x + 2 * i + u * (i == 1), y + w * (i % 2), z) for i in range(4)]
    text = [f"G5.2 X{pts[1][0]:.4f} Y{pts[1][1]:.4f} P1 L4 F{f}"] + \
           [f"X{a:.4f} Y{b:.4f} P1" for a, b, _ in pts[2:]] + ["G5.3"]
    return "\n".join(text), pts[-1]


moves = st.lists(st.tuples(st.integers(0, 3), st.floats(-3, 3), st.floats(-3, 3),
                           st.sampled_from([600, 3000, 6000])), min_size=1, max_size=5)


@settings(max_examples=24, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(moves, st.sampled_from(["G64", "G61", "G64 P0.01"]))
def test_random_programs_hold_every_axis_limit_at_every_period(blocks, mode):
    lines, p = ["G21 G90 G17 " + mode, "G0 X0 Y0 Z0"], (0.0, 0.0, 0.0)
    length = 0.0
    for kind, u, w, f in blocks:
        if abs(u) < 0.05 and abs(w) < 0.05:
            u = 0.5
        text, q = move(kind, *p, u, w, f)
        lines.extend(text.split("\n"))
        p = tuple(float(f"{c:.4f}") for c in q)          # the point as written
    lines.append("M2")
    try:
        s, pos = setpoints(lines)
    except Exception as exc:                        # a NURBS the parser refuses is no case of this test
        if "NURBS" in str(exc) or "G5.2" in str(exc):
            return
        raise
    a = audit_arrays(s, pos, TS, axis_limits(M), path_limits(M))
    assert a.axes_held and a.path_held, a.lines()
    # the audit's maxima are the differences' maxima
    for q, d in enumerate(padded_differences(pos)):
        assert np.array_equal(a.axis_max[q], np.abs(d).max(axis=0))
    # increments sum to the final position, which is the program's last point
    assert np.allclose(pos[0] + np.diff(pos, axis=0).sum(axis=0), pos[-1], atol=1e-9)
    assert np.allclose(pos[-1], p, atol=1e-9)


def test_audit_counts_periods_over_and_the_rest_state():
    # a step of 1 um in one period from rest: v = 1 mm/s, a = 1000 mm/s^2, j = 1e6 mm/s^3 at the start
    pos = np.zeros((5, 3))
    pos[1:, 0] = 0.001
    s = pos[:, 0].copy()
    a = audit_arrays(s, pos, TS, axis_limits(M), path_limits(M))
    assert a.axis_max[0, 0] == pytest.approx(1.0) and a.axis_max[2, 0] == pytest.approx(2e6)
    # over jerk: windows with the step in the third difference: + 1e6, - 2e6, + 1e6 (jerk of a step)
    assert a.axis_over[2, 0] == 3 and a.axis_over[1, 0] == 0 and not a.held
    assert a.axis_over[:, 1:].sum() == 0 and a.path_over[2] == 3


def test_budget_bounds_hold_on_a_circle_against_exact_axis_derivatives():
    # uniform motion on a circle at the budget's velocity: axis a and j of r(t) = R (cos wt, sin wt)
    b = Budget.of(M)
    R = 2.0
    th = np.linspace(0, 2 * math.pi, 721)
    t = np.column_stack([-np.sin(th), np.cos(th), 0 * th])
    r2 = -np.column_stack([np.cos(th), np.sin(th), 0 * th]) / R
    r3 = -t / R ** 2
    v = float(velocity_limit(t, r2, r3, b).min())
    w = v / R
    acc = R * w * w                         # |a| per axis at most R w^2 (a pure rotation, s'' = 0)
    jerk = R * w ** 3
    assert acc <= 1000 * (1 + 1e-12) and jerk <= 30000 * (1 + 1e-12)
    # with the worst tangential share the vector lengths still fit: sqrt(a_t^2 + (v^2/R)^2) <= A
    assert math.hypot(b.a_curve, v * v / R) <= 1000 * (1 + 1e-9)


def test_cnc_audit_command_on_a_post(tmp_path, capsys):
    prog = tmp_path / "sq.ngc"
    prog.write_text("G21 G90 G64 P0.5 G1 X10 F3000\nY10\nX0\nY0\nM2\n")
    out = tmp_path / "sq.post"
    assert main(["post", str(prog), "-o", str(out)]) == 0
    rep = json.loads((out / "report.json").read_text())
    # the corners are blended within the G64 tolerance (0.5 mm; within 0.01 mm a stop would be faster):
    # that is the contour deviation
    assert rep["limits_held"] and 0.0 < rep["contour_deviation_mm"] <= 0.5 * (1 + 1e-9)
    assert main(["audit", str(out)]) == 0
    text = capsys.readouterr().out
    assert "limits held    yes" in text
    res = audit_npz(out)
    assert res.held and res.axis_max[2].max() <= 30000 * (1 + 1e-9)
    assert res.axis_max.tolist() == [list(rep[k].values()) for k in
                                     ("axis_max_velocity_mm_s", "axis_max_acceleration_mm_s2", "axis_max_jerk_mm_s3")]
    # a tampered npz: a 1 um jump in the positions breaks the jerk limit, the audit says so (exit 3)
    with np.load(out / "setpoints.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["position"][len(arrays["position"]) // 2:, 1] += 0.001
    np.savez(out / "setpoints.npz", **arrays)
    assert main(["audit", str(out)]) == 3
    assert main(["audit", str(tmp_path / "missing")]) == 1


def _bisected(t, r2, r3, budget, per_axis, steps=80):
    """Second method: the largest v of the bounds' predicate by plain bisection on [0, 2 v_cap]."""
    from cnc.spans.limits import _admissible
    ok = _admissible(t, r2, r3, budget, per_axis)
    hi = np.full(t.shape[0], 2.0 * budget.v_cap)
    top, lo = ok(hi), np.zeros(t.shape[0])
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        good = ok(mid)
        lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
    return np.where(top, np.inf, lo)


@pytest.mark.parametrize("share", [None, (0.1, 0.1), (0.5, 0.9), (0.95, 0.3)])
def test_axis_velocity_roots_equal_bisection_of_the_bounds(share):
    from cnc.geometry.frenet import frenet
    from cnc.geometry.nurbs import Nurbs
    from cnc.spans.limits import axis_velocity
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-5, 5, 12), rng.uniform(-5, 5, 12), rng.uniform(-1, 1, 12)])
    knots = np.r_[np.zeros(4), np.linspace(0, 1, 10)[1:-1], np.ones(4)]
    g = Nurbs(3, pts, rng.uniform(0.5, 2.0, 12), knots, feed=100.0)
    fr = frenet(g, np.linspace(0.0, g.length, 3000))
    b = Budget.of(M).shared(share)
    for per_axis in (True, False):
        got, ref = axis_velocity(*fr, b, per_axis), _bisected(*fr, b, per_axis)
        assert np.array_equal(np.isinf(got), np.isinf(ref))
        fin = np.isfinite(ref)
        assert np.all(got[fin] <= ref[fin] * (1 + 1e-15))            # admissible: never above the root
        assert np.all(got[fin] >= ref[fin] * (1 - 1e-10))            # and within round-off of it


def test_velocity_limit_is_the_lower_of_curvature_and_bisected_axis_limits_with_singular_points():
    # second method: the curvature limits (closed form) and the bounds' predicate bisected; a singular point
    # (nan derivatives) gets 0; with ``at``, a point whose velocity holds every limit gets inf
    from cnc.geometry.frenet import frenet
    from cnc.geometry.nurbs import Nurbs
    from cnc.spans.limits import curvature_velocity, velocity_limit
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-5, 5, 8), rng.uniform(-5, 5, 8), rng.uniform(-1, 1, 8)])
    g = Nurbs(3, pts, np.ones(8), np.r_[np.zeros(4), np.linspace(0, 1, 6)[1:-1], np.ones(4)], feed=100.0)
    t, r2, r3 = (x.copy() for x in frenet(g, np.linspace(0.0, g.length, 400)))
    b = Budget.of(M).shared((0.5, 0.5))
    ref = np.minimum(curvature_velocity(np.linalg.norm(r2, axis=1), M.motion), _bisected(t, r2, r3, b, True))
    r2[7], t[11, 2], r3[13, 0] = np.nan, np.inf, np.nan
    ref[[7, 11, 13]] = 0.0
    got = velocity_limit(t, r2, r3, b)
    assert np.all(got <= ref * (1 + 1e-15)) and np.all(got >= ref * (1 - 1e-10))
    at = ref * np.where(np.arange(ref.size) % 2 == 0, 0.5, 2.0)         # every other point above its limit
    got = velocity_limit(t, r2, r3, b, at=at)
    above = (at > ref) | (ref == 0.0)
    assert np.all(np.isinf(got[~above]))
    assert np.all(got[above] <= ref[above] * (1 + 1e-15)) and np.all(got[above] >= ref[above] * (1 - 1e-10))


def test_share_keeps_the_velocity_the_curvature_alone_allows():
    # on a 90 degree corner's clothoid pair at 0.01 mm: kappa = D / L, kappa' = D / L^2 (closed form); the
    # curvature terms alone allow v0 = min(sqrt(A / kappa), (J / sqrt(kappa^4 + kappa'^2))^(1/3)); with the
    # span's share the vector bounds still hold at 0.95 v0
    from cnc.blend.clothoid import shape_ratios
    from cnc.spans.limits import axis_velocity
    D = math.pi / 2
    L = 0.01 / shape_ratios(D)[1]
    k, dk = D / L, D / L ** 2
    A, J = 1000.0, 30000.0 * (1 - 1e-3)
    v0 = min(math.sqrt(A / k), (J / math.hypot(k * k, dk)) ** (1 / 3))
    t, r2, r3 = np.array([[1.0, 0, 0]]), np.array([[0, k, 0]]), np.array([[-k * k, dk, 0]])
    b = Budget.of(M)
    share = b.share_at(t, r2, r3, 100.0, floor=1e-6)
    assert 0 < share[0] < 0.05 and 0 < share[1] < 1
    v = float(axis_velocity(t, r2, r3, b.shared(share), per_axis=False)[0])
    assert v == pytest.approx(0.95 * v0, rel=1e-9)
    # a gentle arc (R = 500 mm) at 100 mm/s keeps nearly all of the budget for its tangential motion
    share = b.share_at(t, np.array([[0, 0.002, 0]]), np.array([[-4e-6, 0, 0]]), 100.0)
    assert share[0] > 0.97 and share[1] > 0.97


def test_falling_roots_find_closed_form_roots_together():
    from cnc.geometry.nurbs import falling_roots
    f = lambda x: np.cos(x) - x / 10.0                    # noqa: E731  falling through a root in each bracket
    lo, hi = np.array([0.5, 6.3]), np.array([2.5, 7.5])
    got = falling_roots(f, lo, hi, f(lo), f(hi), 1e-14)
    g = lambda x: np.cos(x) - x / 10.0                    # noqa: E731
    from scipy.optimize import brentq
    ref = [brentq(g, a, c, xtol=1e-15) for a, c in zip(lo, hi)]
    assert np.allclose(got, ref, rtol=0, atol=1e-12)
    cubic = lambda x: -(x - 0.3) * (x * x + 1.0)          # noqa: E731  one real root, 0.3
    assert falling_roots(cubic, np.zeros(1), np.ones(1), cubic(np.zeros(1)), cubic(np.ones(1)), 1e-15)[0] \
        == pytest.approx(0.3, abs=1e-14)


def test_straight_transition_with_the_whole_acceleration_share_has_no_limit_from_curvature():
    # a straight piece (kappa = 0) whose tangential share is the whole axis acceleration: the acceleration
    # bound sqrt(a_t^2 + kappa^2 v^4) <= A holds at every v (it was 0 / 0 in the closed form), so only the
    # X axis's velocity limit V / |T_x| = 100 mm/s bounds it; the vector form has no velocity term
    from cnc.spans.limits import axis_velocity
    t, zero = np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 3))
    b = Budget.of(M).shared((1.0, 1.0))
    assert b.a_curve == 1000.0
    assert axis_velocity(t, zero, zero, b, True)[0] == pytest.approx(100.0, rel=1e-9)
    assert axis_velocity(t, zero, zero, b, False)[0] == pytest.approx(100.0, rel=1e-9)
    # and the program that found it: a line into a NURBS leaving in the same direction
    lines = ["G21 G90 G17 G64", "G0 X0 Y0 Z0", "G1 X0.5 Y0 Z0 F600", "G5.2 X-0.5 Y0 P1 L4 F600",
             "X4.5 Y0 P1", "X6.5 Y0 P1", "G5.3", "M2"]
    s, pos = setpoints(lines)
    a = audit_arrays(s, pos, TS, axis_limits(M), path_limits(M))
    assert a.axes_held and a.path_held and np.allclose(pos[-1], (6.5, 0, 0), atol=1e-9)


def test_cubic_root_equals_the_companion_matrix_root_and_its_limits():
    # second method: the real root of c3 v^3 + c1 v - c0 from the eigenvalues of the companion matrix
    # (np.roots), over 18 decades of c1 / c3; then the limit cases: no cubic term (linear), no linear term
    # (a cube root), nothing to solve (c0 = 0) and no bound (c3 = c1 = 0)
    from cnc.spans.limits import cubic_root
    rng = np.random.default_rng(11)
    c3, c1, c0 = (10.0 ** rng.uniform(lo, hi, 300) for lo, hi in ((-9, 3), (-9, 9), (-3, 6)))
    got = cubic_root(c3, c1, c0)
    for a, b, c, v in zip(c3, c1, c0, got):
        roots = np.roots([1.0, 0.0, b / a, -c / a])
        ref = roots[np.argmin(np.abs(roots.imag))].real
        assert v == pytest.approx(ref, rel=1e-12)
        assert abs(a * v ** 3 + b * v - c) <= 1e-13 * c
    got = cubic_root(np.array([0.0, 8.0, 2.0, 0.0]), np.array([4.0, 0.0, 5.0, 0.0]), np.array([2.0, 27.0, 0.0, 1.0]))
    assert got.tolist() == [0.5, pytest.approx(1.5, rel=1e-15), 0.0, math.inf]


def test_share_of_points_is_the_lowest_share_of_each_point_at_the_velocity_of_the_worst():
    # the share's velocity v = 0.95 min(sqrt(A / kappa), (J / |r'''|)^(1/3), curvature limits) over the
    # samples, computed here from the norms; at that v each point alone (v_max = v) gives its acceleration
    # share, and the samples' share is the lowest of them
    from cnc.geometry.frenet import frenet
    from cnc.geometry.nurbs import Nurbs
    from cnc.spans.limits import SHARE_MAX, SHARE_SPEED, curvature_velocity
    rng = np.random.default_rng(7)
    pts = np.column_stack([rng.uniform(-5, 5, 8), rng.uniform(-5, 5, 8), rng.uniform(-1, 1, 8)])
    g = Nurbs(3, pts, np.ones(8), np.r_[np.zeros(4), np.linspace(0, 1, 6)[1:-1], np.ones(4)], feed=100.0)
    t, r2, r3 = frenet(g, np.linspace(0.0, g.length, 50))
    b = Budget.of(M)
    k, g3 = np.linalg.norm(r2, axis=1), np.linalg.norm(r3, axis=1)
    v = min(500.0, SHARE_SPEED * float(np.min([np.sqrt(b.a_min / k), np.cbrt(b.j_min / g3),
                                                curvature_velocity(k, M.motion)])))
    assert v < 100.0
    each = min(b.share_at(t[[i]], r2[[i]], r3[[i]], v, floor=1e-6)[0] for i in range(50))
    whole = b.share_at(t, r2, r3, 500.0, floor=1e-6)[0]
    assert whole == pytest.approx(min(max(each, 1e-6), SHARE_MAX), rel=1e-12)
