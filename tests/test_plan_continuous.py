"""Continuous reference S-curve: every shape, peak velocity to 1e-12, displacement, limits.

Independent truths: closed forms worked out here by hand, a 50-digit mpmath bisection of the displacement
equation written independently below, the profile re-integrated with numpy.polynomial, REFERENCE §3
(0 -> 50 mm from rest in 0.633333 s) and, when installed, Ruckig's continuous time-optimal duration.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import Polynomial as P

from cnc.plan import Limits
from cnc.plan.continuous import continuous_profile, ramp_distance

TABLE1 = Limits(v_max=100.0, a_max=1000.0, j_max=30000.0)


def integrate(cont):
    """End (s, v, a) and max |a|, max v of a continuous profile, re-integrated from its jerks."""
    s0, v0, a0, a_abs, v_hi = 0.0, cont.v_start, 0.0, 0.0, cont.v_start
    for T, j in zip(cont.durations, cont.phase_jerks):
        a = P([a0, j])
        v = a.integ(k=[v0])
        s = v.integ(k=[s0])
        if T > 0:
            tau = np.linspace(0, T, 33)
            a_abs, v_hi = max(a_abs, np.abs(a(tau)).max()), max(v_hi, v(tau).max())
        s0, v0, a0 = s(T), v(T), a(T)
    return s0, v0, a0, a_abs, v_hi


def mp_ramp(v0, v1, lim):
    """Ramp distance in 50-digit arithmetic, written independently of cnc.plan.continuous."""
    a, j, dv = mpmath.mpf(lim.a_max), mpmath.mpf(lim.j_max), abs(v1 - v0)
    dur = 2 * mpmath.sqrt(dv / j) if dv < a * a / j else dv / a + a / j
    return (v0 + v1) / 2 * dur


def mp_peak(S, vs, ve, lim):
    mpmath.mp.dps = 50
    S, vs, ve = mpmath.mpf(S), mpmath.mpf(vs), mpmath.mpf(ve)
    lo, hi = max(vs, ve), mpmath.mpf(lim.v_max)
    for _ in range(200):
        mid = (lo + hi) / 2
        if mp_ramp(vs, mid, lim) + mp_ramp(ve, mid, lim) < S:
            lo = mid
        else:
            hi = mid
    return float((lo + hi) / 2)


def test_reference_rest_to_rest():
    """REFERENCE §3: 0 -> 50 mm from rest: 0.633333 s; T1 = 1/30 s, T2 = 1/15 s, cruise 0.366667 s."""
    c = continuous_profile(50.0, 0.0, 0.0, TABLE1)
    assert c.shape == "cruise" and c.v_peak == 100.0
    assert c.duration == pytest.approx(0.6333333333333, abs=1e-12)
    assert c.durations[0] == pytest.approx(1 / 30) and c.durations[1] == pytest.approx(1 / 15)
    assert c.durations[3] == pytest.approx(0.3666666666667)


def test_peak_with_constant_acceleration_closed_form():
    """S = 10 mm, rest to rest: both ramps reach a_max; vp^2/a + vp a/j = S, i.e. vp^2 + 33.3 vp - 10^4 = 0."""
    c = continuous_profile(10.0, 0.0, 0.0, TABLE1)
    vp = (-100 / 3 + math.sqrt((100 / 3) ** 2 + 4e4)) / 2
    assert c.shape == "peak" and c.v_peak == pytest.approx(vp, rel=1e-14)
    assert c.durations[1] > 0 and c.durations[3] == 0


def test_peak_without_constant_acceleration_closed_form():
    """S = 1 mm, rest to rest, triangle ramps: S = 2 vp sqrt(vp/j) -> vp = (S sqrt(j) / 2)^(2/3)."""
    c = continuous_profile(1.0, 0.0, 0.0, TABLE1)
    assert c.shape == "peak" and c.durations[1] == 0.0
    assert c.v_peak == pytest.approx((math.sqrt(30000) / 2) ** (2 / 3), rel=1e-14)


def test_equal_velocities_short_span():
    c = continuous_profile(0.01, 50.0, 50.0, TABLE1)
    assert c.shape == "peak" and 50.0 < c.v_peak < 50.001 and c.v_end == 50.0


def test_pure_acceleration_reduces_end_velocity():
    c = continuous_profile(0.3, 20.0, 30.0, TABLE1)
    assert c.shape == "accel" and 20.0 < c.v_end < 30.0 and c.v_peak == c.v_end
    assert ramp_distance(20.0, c.v_end, TABLE1) == pytest.approx(0.3, rel=1e-13)
    assert float(mp_ramp(mpmath.mpf(20), mpmath.mpf(c.v_end), TABLE1)) == pytest.approx(0.3, rel=1e-13)


def test_pure_deceleration_cannot_slow_enough():
    c = continuous_profile(1.0, 90.0, 0.0, TABLE1)
    assert c.shape == "decel" and c.v_end > 0.0 and c.v_peak == 90.0
    assert float(mp_ramp(mpmath.mpf(90), mpmath.mpf(c.v_end), TABLE1)) == pytest.approx(1.0, rel=1e-9)


def test_zero_length():
    c = continuous_profile(0.0, 40.0, 40.0, TABLE1)
    assert c.shape == "rest" and c.duration == 0.0


limits_st = st.builds(Limits, v_max=st.floats(5.0, 500.0), a_max=st.floats(50.0, 20000.0),
                      j_max=st.floats(500.0, 2e6))


@settings(max_examples=150, deadline=None)
@given(lim=limits_st, fs=st.floats(0, 1), fe=st.floats(0, 1), x=st.floats(-4, 3))
def test_peak_velocity_and_displacement(lim, fs, fe, x):
    S, vs, ve = 10.0 ** x, fs * lim.v_max, fe * lim.v_max
    c = continuous_profile(S, vs, ve, lim)
    s_end, v_end, a_end, a_abs, v_hi = integrate(c)
    # v_peak (peak) or the reached v_end (accel/decel) is a double: allow its 1-ulp effect on the distance,
    # large when the ramps are tiny (distance ~ sqrt(dv))
    ulp_effect = 0.0
    if c.shape in ("accel", "decel"):
        x = c.v_end
        ulp_effect = 2 * abs(ramp_distance(vs, x + math.ulp(max(x, vs)), lim) - ramp_distance(vs, x, lim))
    elif c.shape == "peak":
        f = lambda vp: ramp_distance(vs, vp, lim) + ramp_distance(ve, vp, lim)
        ulp_effect = 2 * abs(f(c.v_peak + math.ulp(c.v_peak)) - f(c.v_peak))
    assert abs(s_end - S) <= 1e-12 * S + 1e-15 + ulp_effect
    assert v_end == pytest.approx(c.v_end, rel=1e-12, abs=1e-12) and abs(a_end) <= 1e-9 * lim.a_max
    assert a_abs <= lim.a_max * (1 + 1e-12) and v_hi <= lim.v_max * (1 + 1e-12)
    if c.shape == "peak":
        ref = mp_peak(S, vs, ve, lim)
        assert abs(c.v_peak - ref) <= 1e-12 * ref
        assert c.durations[3] == 0.0
    elif c.shape == "cruise":
        assert c.v_peak == lim.v_max and c.durations[3] >= 0.0
    else:
        assert c.shape in ("accel", "decel")
        assert S < ramp_distance(vs, ve, lim)


def test_duration_matches_ruckig_continuous():
    """Ruckig's continuous time-optimal duration equals the standard S-curve's when v_end is reachable."""
    ruckig = pytest.importorskip("ruckig")
    otg, traj, inp = ruckig.Ruckig(1), ruckig.Trajectory(1), ruckig.InputParameter(1)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [100.0], [1000.0], [30000.0]
    rng = np.random.default_rng(4)
    compared = 0
    for _ in range(300):
        S, vs, ve = 10 ** rng.uniform(-2, 2.7), rng.uniform(0, 100), rng.uniform(0, 100)
        c = continuous_profile(S, vs, ve, TABLE1)
        if c.shape in ("accel", "decel"):
            continue
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [vs], [0.0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [S], [ve], [0.0]
        otg.calculate(inp, traj)
        assert traj.duration == pytest.approx(c.duration, rel=1e-9, abs=1e-12)
        compared += 1
    assert compared > 100
