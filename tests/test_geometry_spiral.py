"""Spiral arcs (start and end radius differ) against high-precision references.

Truths used here, none of them the code's own output:
- the length integral S(theta) = int_0^theta sqrt(r(t)^2 + r'^2 + h'^2) dt by mpmath quadrature at 40 digits
  and by scipy.integrate.quad;
- the textbook closed form (F(r(theta)) - F(r0)) / r', F(u) = (u sqrt(u^2 + c^2) + c^2 asinh(u / c)) / 2,
  evaluated at 40 digits (so its cancellation for tiny r' does not matter), inverted by mpmath.findroot;
- positions from the LinuxCNC spiral rule written out here (radius and height linear in the angle).

Both inversion regimes of cnc.geometry.arc are covered: near-circular spirals (closed form + Newton, one or
two steps) and strongly spiral arcs (adaptive table), including both sides of each switch-over.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from scipy.integrate import quad

from cnc.geometry import Arc
from cnc.geometry.arc import spiral_length

mpmath.mp.dps = 40
EPS = np.finfo(float).eps

# min(r0, r1) / |r1 - r0| on both sides of the regime limits (10: table / Newton; 1000: two / one step)
RATIOS = [0.25, 1.0, 9.99, 10.01, 120.0, 999.0, 1001.0, 1e5, 1e10]


def mp_length(theta, r0, k, hp):
    """S(theta) mm by 40-digit quadrature of the speed sqrt((r0 + k t)^2 + k^2 + hp^2)."""
    r0, k, hp = mpmath.mpf(r0), mpmath.mpf(k), mpmath.mpf(hp)
    return mpmath.quad(lambda t: mpmath.sqrt((r0 + k * t) ** 2 + k * k + hp * hp), [0, mpmath.mpf(theta)])


def mp_inverse(s, r0, k, hp, theta_guess):
    """theta at arc length s from the 40-digit textbook closed form, by findroot."""
    r0, k, hp = mpmath.mpf(r0), mpmath.mpf(k), mpmath.mpf(hp)
    c2 = k * k + hp * hp

    def big_f(u):
        return (u * mpmath.sqrt(u * u + c2) + c2 * mpmath.asinh(u / mpmath.sqrt(c2))) / 2

    return mpmath.findroot(lambda t: (big_f(r0 + k * t) - big_f(r0)) / k - mpmath.mpf(s), mpmath.mpf(theta_guess))


def spiral_arc(ratio: float, r0: float, grow: bool, angle: float, rise: float, turns: int = 1, clockwise=False):
    """G17 spiral about the origin from (r0, 0, 0) whose min radius / radius change is ``ratio``."""
    r1 = r0 * (1 + 1 / ratio) if grow else r0 * ratio / (ratio + 1)
    phi = -angle if clockwise else angle
    end = [r1 * math.cos(phi), r1 * math.sin(phi), rise]
    return Arc([r0, 0.0, 0.0], end, [0.0, 0.0, 0.0], plane=2, clockwise=clockwise, turns=turns, feed=1.0), r1


def reference_points(arc: Arc, r1: float, s: np.ndarray) -> np.ndarray:
    """Positions (n, 3) at arc lengths s from the written-out spiral rule at the mpmath inverse angles."""
    k, hp = (r1 - arc.radius) / arc.sweep, arc.end[2] / arc.sweep
    speed = math.sqrt(arc.radius ** 2 + k * k + hp * hp)
    theta = np.array([float(mp_inverse(x, arc.radius, k, hp, x / speed)) for x in s])
    sign = -1.0 if arc.clockwise else 1.0
    r = arc.radius + k * theta
    return np.column_stack([r * np.cos(sign * theta), r * np.sin(sign * theta), hp * theta])


@pytest.mark.parametrize("r0, dr, sweep, rise", [
    (10.0, 0.002, 1.5, 0.0), (10.0, -0.002, 6.0, 3.0), (0.3, 1e-13, 2.0, 0.0), (50.0, 5.0, 12.0, -40.0),
    (2.0, 8.0, 3.0, 0.5), (7.0, -6.5, 0.2, 0.0), (1.0, 1e-9, 0.001, 2.0), (300.0, 0.3, 40.0, 1e3),
])
def test_spiral_length_to_an_ulp_of_40_digit_quadrature(r0, dr, sweep, rise):
    k, hp = dr / sweep, rise / sweep
    theta = np.linspace(0.0, sweep, 7)
    got, speed = spiral_length(theta, r0, k, k * k + hp * hp)
    ref = np.array([float(mp_length(t, r0, k, hp)) for t in theta])
    np.testing.assert_allclose(got, ref, rtol=4 * EPS, atol=0)
    np.testing.assert_allclose(speed, np.sqrt((r0 + k * theta) ** 2 + k * k + hp * hp), rtol=2 * EPS)
    scalar = spiral_length(sweep, r0, k, k * k + hp * hp, math.sqrt, math.asinh)[0]
    assert scalar == pytest.approx(ref[-1], rel=4 * EPS, abs=0)


@pytest.mark.parametrize("ratio", RATIOS)
@pytest.mark.parametrize("grow", [True, False])
def test_spiral_length_matches_scipy_quad(ratio, grow):
    arc, r1 = spiral_arc(ratio, 4.0, grow, 2.5, 1.5, turns=2)
    k, hp = (r1 - arc.radius) / arc.sweep, arc.end[2] / arc.sweep
    ref, _ = quad(lambda t: math.sqrt((arc.radius + k * t) ** 2 + k * k + hp * hp), 0.0, arc.sweep,
                    epsabs=0, epsrel=1e-13)
    assert arc.length == pytest.approx(ref, rel=1e-13)


@pytest.mark.parametrize("ratio", RATIOS)
@pytest.mark.parametrize("grow, r0, angle, rise, turns, clockwise", [
    (True, 10.0, 1.2, 0.0, 1, False), (False, 0.5, 5.5, -2.0, 1, True), (True, 120.0, 3.0, 30.0, 3, False),
])
def test_spiral_points_at_arc_length_match_the_mpmath_inverse(ratio, grow, r0, angle, rise, turns, clockwise):
    arc, r1 = spiral_arc(ratio, r0, grow, angle, rise, turns, clockwise)
    s = np.concatenate([np.linspace(0.0, arc.length, 25), arc.length * np.array([1e-9, 0.3, 1 - 1e-12])])
    ref = reference_points(arc, r1, s)
    err = np.linalg.norm(arc.point(s) - ref, axis=1)
    # contract: 1e-9 mm; both regimes reach rounding level of the path length (cos/sin included)
    assert np.all(err <= 1e-9)
    assert np.all(err <= 64 * EPS * max(arc.length, 1.0))


@pytest.mark.parametrize("ratio", RATIOS)
def test_spiral_ends_exact_and_angle_monotone(ratio):
    arc, _ = spiral_arc(ratio, 3.0, True, 4.0, -1.0, turns=2, clockwise=True)
    assert np.array_equal(arc.point(0.0)[0], arc.start)
    assert np.array_equal(arc.point(arc.length)[0], arc.end)
    assert np.array_equal(arc.point([-1.0, arc.length + 1.0]), np.array([arc.start, arc.end]))
    theta = arc.angle(np.linspace(0.0, arc.length, 2001))
    assert theta[0] == 0.0 and theta[-1] == pytest.approx(arc.sweep, rel=4 * EPS)
    assert np.all(np.diff(theta) > 0) and np.all(theta <= arc.sweep)


@pytest.mark.parametrize("limit", [10.0, 1000.0])
def test_switch_over_is_seamless(limit):
    """Arcs just either side of a regime limit differ by far less than their geometry does."""
    below, r1_below = spiral_arc(limit * (1 - 1e-12), 6.0, True, 2.0, 0.7)
    above, r1_above = spiral_arc(limit * (1 + 1e-12), 6.0, True, 2.0, 0.7)
    assert below._steps != above._steps                     # the two sides really take different paths
    s = np.linspace(0.0, min(below.length, above.length), 101)
    # the end radii differ by ~1e-12 mm: the positions may differ by a few times that, not more
    tol = 4 * abs(r1_below - r1_above) + 64 * EPS * below.length
    np.testing.assert_allclose(below.point(s), above.point(s), atol=tol, rtol=0)
    assert below.length == pytest.approx(above.length, abs=tol)
