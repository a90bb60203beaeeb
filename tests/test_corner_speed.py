"""How fast a blended corner is crossed, against the closed-form bound of its clothoid pair.

A corner of deflection D between two long lines under G64 P<tol> becomes a symmetric clothoid pair of half
length L = tol / (sqrt(pi / D) S(sqrt(D / pi))) (its deviation, Fresnel's S, computed here with scipy), peak
curvature kappa = D / L and |kappa'| = D / L^2. Crossed at a constant velocity v (a = j = 0) the axes see
acceleration kappa v^2 and jerk sqrt(kappa^4 + kappa'^2) v^3 at its middle, so no plan can cross it faster
than v* = min(sqrt(A / kappa), (J / sqrt(kappa^4 + kappa'^2))^(1/3)) by the vector-length bounds. The
transition's tangential share costs 3 kappa v a_t of that jerk; sized for the corner it costs a few
per cent, not half of v* (a share of 0.1 crossed a 0.01 mm hairpin at 0.57 v*). The setpoints' own finite
differences stay inside every axis limit (the audit)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import fresnel

from cnc.audit import audit_arrays, axis_limits, path_limits
from cnc.blend.stoptime import CornerLimits
from cnc.config import Machine
from cnc.post import Pipeline

M = Machine()
TS = M.motion.period_s
A, J = 1000.0, 30000.0 * (1 - 1e-3)          # Table 1 axis limits less the joints' share (cnc.spans.limits)


def clothoid_bound(deflection: float, tol: float) -> float:
    """v* (mm/s) of the symmetric pair of a corner of ``deflection`` (rad) sized to deviation ``tol`` (mm)."""
    t1 = math.sqrt(deflection / math.pi)
    half = tol / (math.sqrt(math.pi / deflection) * float(fresnel(t1)[0]))
    k, dk = deflection / half, deflection / half ** 2
    return min(math.sqrt(A / k), (J / math.hypot(k * k, dk)) ** (1.0 / 3.0))


def corner_speed(deg: float, tol: float) -> tuple[float, np.ndarray, np.ndarray, tuple]:
    """Slowest path speed (mm/s, from the setpoints' s) of a post of one corner between 20 mm lines, the
    path length s and positions of the setpoints, and the programmed end point."""
    th = math.radians(deg)                               # the second line turns by deg
    x, y = 20.0 + 20.0 * math.cos(th), 20.0 * math.sin(th)
    lines = ["G21 G90 G17", f"G64 P{tol}", "G0 X0 Y0 Z0", "G1 X20 Y0 F6000", f"G1 X{x:.9f} Y{y:.9f}", "M2"]
    chunks = list(Pipeline(lines, M).chunks())
    s = np.concatenate([c.s for c in chunks])
    pos = np.concatenate([c.position for c in chunks])
    v = np.diff(s) / TS
    inner = (s[1:] > 5.0) & (s[1:] < s[-1] - 5.0)        # away from the start and the stop
    return float(v[inner].min()), s, pos, (float(f"{x:.9f}"), float(f"{y:.9f}"), 0.0)


@pytest.fixture
def pairs_always(monkeypatch):
    """Every corner blended: the stage's choice of a stop where that is faster switched off."""
    monkeypatch.setattr(CornerLimits, "of_machine", classmethod(lambda cls, machine: None))


@pytest.mark.parametrize("deg", [60.0, 90.0, 135.0, 179.0])
def test_blended_corner_is_crossed_near_its_clothoid_bound(deg, pairs_always):
    v_min, s, pos, end = corner_speed(deg, 0.01)
    bound = clothoid_bound(math.radians(deg), 0.01)
    assert v_min >= 0.9 * bound, (v_min, bound)
    a = audit_arrays(s, pos, TS, axis_limits(M), path_limits(M))
    assert a.axes_held and a.path_held
    assert np.allclose(pos[-1], end, rtol=0, atol=1e-12)


def test_ninety_degree_corner_at_a_hundredth_beats_the_junction_model(pairs_always):
    # the junction model turns the velocity by A Ts per period: a 90 degree corner at A Ts / |t2 - t1| =
    # 1000 * 0.001 / sqrt(2) = 0.71 mm/s; the blended corner at 0.01 mm allows about 2.6 mm/s
    v_min = corner_speed(90.0, 0.01)[0]
    assert v_min > 2.0 * (1000.0 * TS / math.sqrt(2.0))


@pytest.mark.parametrize("c", [0.8, 1.3, 2.2])
def test_quintic_end_speed_keeps_tangent_and_curvature_at_both_ends(c):
    # r'(0) = c lambda T0 and r''(0) = (c lambda)^2 K0: the curvature vector (r'' - (r''.T) T) / |r'|^2 is K0
    # for any c; checked by finite differences of the points in arc length (second order, h = 1e-4 mm)
    from cnc.blend.quintic import Quintic, control_points
    p0, p5 = np.array([1.0, 2.0, 3.0]), np.array([2.5, 2.8, 3.1])
    t0, t5 = np.array([1.0, 0.0, 0.0]), np.array([0.6, 0.8, 0.0])
    k0, k5 = 0.3 * np.array([0.0, 1.0, 0.0]), 0.5 * np.array([-0.8, 0.6, 0.0])
    q = Quintic(control_points(p0, t0, k0, p5, t5, k5, c), feed=5.0)
    h = 1e-4
    a, b, e = q.point(np.array([0.0, h, 2 * h]))
    assert np.allclose((-3 * a + 4 * b - e) / (2 * h), t0, atol=1e-6)
    assert np.allclose((a - 2 * b + e) / h ** 2, k0, atol=2e-3)
    L = q.length
    a, b, e = q.point(np.array([L, L - h, L - 2 * h]))
    assert np.allclose((3 * a - 4 * b + e) / (2 * h), t5, atol=1e-6)
    assert np.allclose((a - 2 * b + e) / h ** 2, k5, atol=2e-3)


def line_arc_corner(deg: float) -> tuple[list[str], tuple]:
    """A 20 mm line along X, then a G3 arc of radius 20 starting in the direction turned by ``deg``."""
    th = math.radians(deg)
    cx, cy = 20.0 - 20.0 * math.sin(th), 20.0 * math.cos(th)     # centre left of the start tangent
    a1 = math.atan2(-cy, 20.0 - cx) + 0.5                         # 0.5 rad of arc, counter-clockwise
    x, y = cx + 20.0 * math.cos(a1), cy + 20.0 * math.sin(a1)
    return ["G21 G90 G17", "G64 P0.01", "G0 X0 Y0 Z0", "G1 X20 Y0 F6000",
            f"G3 X{x:.9f} Y{y:.9f} I{cx - 20.0:.9f} J{cy:.9f}", "M2"], (x, y)


@pytest.mark.parametrize("deg", [90.0, 150.0])
def test_line_arc_corner_quintic_is_crossed_near_the_clothoid_bound(deg):
    # a corner between a line and a gentle arc (kappa = 0.05 /mm) is nearly a line corner: its G2 quintic,
    # at the same tolerance, is crossed near the closed-form bound of the line corner's clothoid pair
    lines, end = line_arc_corner(deg)
    chunks = list(Pipeline(lines, M).chunks())
    s = np.concatenate([c.s for c in chunks])
    pos = np.concatenate([c.position for c in chunks])
    v = np.diff(s) / TS
    inner = (s[1:] > 5.0) & (s[1:] < s[-1] - 5.0)
    assert float(v[inner].min()) >= 0.85 * clothoid_bound(math.radians(deg), 0.01)
    a = audit_arrays(s, pos, TS, axis_limits(M), path_limits(M))
    assert a.axes_held and a.path_held
    assert np.allclose(pos[-1][:2], end, rtol=0, atol=1e-9)


def pair_bound(deflection: float, trim: float) -> float:
    """v* (mm/s) of the symmetric pair of ``deflection`` (rad) whose trim from the vertex is ``trim`` mm:
    d = a (C(t1) + S(t1) tan(D / 2)), a = L sqrt(pi / D), t1 = sqrt(D / pi) (Fresnel's C, S from scipy)."""
    t1 = math.sqrt(deflection / math.pi)
    s1, c1 = (float(x) for x in fresnel(t1))
    half = trim / (math.sqrt(math.pi / deflection) * (c1 + s1 * math.tan(0.5 * deflection)))
    k, dk = deflection / half, deflection / half ** 2
    return min(math.sqrt(A / k), (J / math.hypot(k * k, dk)) ** (1.0 / 3.0))


def test_one_sharp_corner_does_not_slow_a_whole_zigzag():
    # 300 corners of 90 degrees between 0.08 mm lines (each pair takes half of each line: trim 0.04 mm,
    # within the 0.01 mm tolerance), then a 125 degree corner into a 5 mm line (its pair, 0.7 times as fast, is
    # within the factor 2 that chains corners into one span). The zig-zag's corners share
    # one span; the sharp corner, crossed slower, must not cap them: the zig-zag is crossed near the bound
    # of its own pairs
    step = 0.08 / math.sqrt(2.0)
    lines = ["G21 G90 G17", "G64 P0.01", "G0 X0 Y0 Z0", "F6000"]
    y = 0.0
    for i in range(1, 302):
        y = step if i % 2 else 0.0
        lines.append(f"G1 X{i * step:.9f} Y{y:.9f}")
    x_end = 301 * step
    th = math.radians(125.0)                       # the last line turns by 125 degrees from (1, 1) / sqrt 2
    d = (math.cos(0.25 * math.pi - th), math.sin(0.25 * math.pi - th))
    lines += [f"G1 X{x_end + 5 * d[0]:.9f} Y{y + 5 * d[1]:.9f}", "M2"]
    chunks = list(Pipeline(lines, M).chunks())
    s = np.concatenate([c.s for c in chunks])
    pos = np.concatenate([c.position for c in chunks])
    v = np.diff(s) / TS
    zig = (pos[1:, 0] > 0.25 * x_end) & (pos[1:, 0] < 0.75 * x_end)
    bound = pair_bound(0.5 * math.pi, 0.04)
    assert float(v[zig].min()) >= 0.9 * bound, (float(v[zig].min()), bound)
    a = audit_arrays(s, pos, TS, axis_limits(M), path_limits(M))
    assert a.axes_held and a.path_held
