"""The continuous reference: the standard jerk-limited 7-phase S-curve (He et al. 2023, §2, Eqs. 1-4).

No period grid here: phase durations are real numbers. Every shape is produced —

* ``cruise``     full profile with a constant-velocity phase at v_max (Eq. 4);
* ``peak``       no cruise: the peak velocity v_p < v_max solves S_acc(v_p) + S_dec(v_p) = S;
* ``accel`` / ``decel``  S too short to reach v_end: a single ramp to the reachable end velocity;
* ``rest``       S = 0 and v_start = v_end (zero duration).

Each ramp (velocity change dv) is the symmetric jerk pulse: T1 = T3 = min(a_max/j_max, sqrt(dv/j_max)),
T2 = max(0, dv/a_max - a_max/j_max); it lasts D = 2*T1 + T2 and covers (v0 + v1)/2 * D.
The peak velocity is found by a safeguarded Newton iteration to ~1e-15 relative (tested against
50-digit mpmath). Units: mm, s, mm/s, mm/s^2, mm/s^3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .limits import Limits


def ramp_times(dv: float, lim: Limits) -> tuple[float, float]:
    """(T1, T2) in s of a minimum-time ramp changing the velocity by |dv| (mm/s), a = 0 at both ends."""
    dv = abs(dv)
    if dv * lim.j_max >= lim.a_max * lim.a_max:                       # a_max reached
        return lim.a_max / lim.j_max, dv / lim.a_max - lim.a_max / lim.j_max
    return math.sqrt(dv / lim.j_max), 0.0


def ramp_duration(dv: float, lim: Limits) -> float:
    """Duration (s) of a minimum-time ramp of |dv| mm/s."""
    t1, t2 = ramp_times(dv, lim)
    return 2.0 * t1 + t2


def ramp_distance(v0: float, v1: float, lim: Limits) -> float:
    """Distance (mm) covered by the minimum-time ramp from v0 to v1 (mm/s): mean velocity times duration."""
    return 0.5 * (v0 + v1) * ramp_duration(v1 - v0, lim)


def _peak_both_trapezoids(length: float, vs: float, ve: float, lim: Limits) -> float | None:
    """Closed-form peak when both ramps reach a_max: vp^2/a + vp a/j + c0 = 0; None if not that regime."""
    a, j = lim.a_max, lim.j_max
    c0 = -(vs * vs + ve * ve) / (2 * a) + (vs + ve) * a / (2 * j) - length
    b = a / j
    vp = (-b + math.sqrt(b * b - 4 * c0 / a)) * a / 2
    return vp if (vp - max(vs, ve)) * j >= a * a and vp <= lim.v_max else None


def _sum_ramps(u: float, base: float, starts: tuple[float, ...], lim: Limits) -> tuple[float, float]:
    """Sum over v0 in `starts` of ramp_distance(v0, base + u^2) (mm) and its derivative in u (mm)."""
    a, j = lim.a_max, lim.j_max
    vp = base + u * u
    total = slope = 0.0
    for v0 in starts:
        dv = vp - v0
        if dv * j >= a * a:                                  # trapezoid: a_max reached
            total += (vp * vp - v0 * v0) / (2 * a) + (v0 + vp) * a / (2 * j)
            slope += 2 * u * (vp / a + a / (2 * j))
        else:                                                # triangle: (v0 + vp) sqrt(dv / j)
            r = math.sqrt(dv / j)
            total += (v0 + vp) * r
            slope += 2 * u * r + ((v0 + vp) * u / (j * r) if r > 0 else (v0 + vp) / math.sqrt(j))
    return total, slope


def solve_ramps(length: float, base: float, starts: tuple[float, ...], v_hi: float, lim: Limits) -> float:
    """Velocity v in [base, v_hi] with sum of ramp distances from `starts` to v equal to `length`.

    Newton in u = sqrt(v - base), where every ramp distance is smooth, kept inside the bracket
    (bisection otherwise); the distance sum increases with v. Converges to ~1e-15 relative; stops when the
    bracket is one ulp wide (Newton may hop between two neighbouring floats there)."""
    lo, hi = 0.0, math.sqrt(max(v_hi - base, 0.0))
    u = 0.5 * hi
    for _ in range(100):
        f, df = _sum_ramps(u, base, starts, lim)
        f -= length
        if f > 0.0:
            hi = u
        elif f < 0.0:
            lo = u
        else:
            break
        un = u - f / df if df > 0.0 else -1.0
        if not lo <= un <= hi:
            un = 0.5 * (lo + hi)
        if abs(un - u) * (un + u) <= 2e-16 * (base + u * u) or hi - lo <= max(2.3e-16 * hi, 1e-300):
            u = un
            break
        u = un
    return base + u * u


@dataclass(frozen=True)
class ContinuousProfile:
    """Continuous 7-phase S-curve: durations T1..T7 (s) and jerks of each phase (mm/s^3)."""

    durations: tuple[float, ...]
    phase_jerks: tuple[float, ...]
    v_start: float
    v_peak: float
    v_end: float            # reached end velocity (differs from the request for 'accel'/'decel')
    length: float
    shape: str
    limits: Limits

    @property
    def duration(self) -> float:
        """Total duration (s)."""
        return float(sum(self.durations))


def _part(v0: float, v1: float, lim: Limits) -> tuple[float, float, float]:
    """(T1, T2, jerk of phase 1) of the ramp v0 -> v1; the jerk sign follows the direction."""
    t1, t2 = ramp_times(v1 - v0, lim)
    return t1, t2, (lim.j_max if v1 >= v0 else -lim.j_max)


def _build(vs: float, vp: float, ve: float, t4: float, length: float, shape: str,
           lim: Limits) -> ContinuousProfile:
    t1, t2, j1 = _part(vs, vp, lim)
    t7, t6, j2 = _part(ve, vp, lim)        # J2 > 0 when decelerating from vp down to ve (paper sign)
    durations = (t1, t2, t1, t4, t7, t6, t7)
    jerks = (j1, 0.0, -j1, 0.0, -j2, 0.0, j2)
    return ContinuousProfile(durations, jerks, vs, vp, ve, length, shape, lim)


def _decel_roots(length: float, vs: float, lim: Limits) -> list[float]:
    """Velocity drops dv > 0 whose deceleration ramp from vs covers exactly `length` (closed forms).

    Triangle (dv < a^2/j): (2 vs - dv) sqrt(dv / j) = S, a cubic in r = sqrt(dv): r^3 - 2 vs r + S sqrt(j) = 0.
    Trapezoid: (2 vs - dv)(dv + a^2/j) = 2 a S, a quadratic in dv."""
    a, j = lim.a_max, lim.j_max
    knee, out = a * a / j, []
    p, q = -2.0 * vs, length * math.sqrt(j)                      # depressed cubic r^3 + p r + q = 0
    disc = -(4 * p ** 3 + 27 * q * q)
    if disc >= 0 and p < 0:                                      # three real roots (trigonometric form)
        m = 2 * math.sqrt(-p / 3)
        arg = max(-1.0, min(1.0, 3 * q / (p * m)))
        for k in range(3):
            r = m * math.cos(math.acos(arg) / 3 - 2 * math.pi * k / 3)
            for _ in range(2):                                   # Newton polish
                d = 3 * r * r + p
                if d != 0:
                    r -= (r * r * r + p * r + q) / d
            if r > 0 and r * r < knee:
                out.append(r * r)
    b, c = -(2 * vs - knee), 2 * a * length - 2 * vs * knee
    d = b * b - 4 * c
    if d >= 0:
        for dv in ((-b + math.sqrt(d)) / 2, (-b - math.sqrt(d)) / 2):
            if dv >= knee:
                out.append(dv)
    return out


def _accel_rise(length: float, vs: float, lim: Limits) -> float:
    """Velocity rise dv >= 0 (mm/s) whose minimum-time ramp from vs covers exactly `length` mm (closed forms,
    the rise is unique: the ramp distance grows with it).

    Triangle (dv < a^2/j): (2 vs + dv) sqrt(dv / j) = S, a cubic in r = sqrt(dv) with one real root:
    r^3 + 2 vs r - S sqrt(j) = 0, r = 2 sqrt(p/3) sinh(asinh(3|q| / (2p) sqrt(3/p)) / 3) (p = 2 vs), polished
    by Newton. Trapezoid: (2 vs + dv)(dv + a^2/j) = 2 a S, a quadratic in dv (the stable root)."""
    a, j = lim.a_max, lim.j_max
    knee, q = a * a / j, length * math.sqrt(j)
    p = 2.0 * vs
    if p * p * p > 1e-30 * q * q:
        r = 2.0 * math.sqrt(p / 3.0) * math.sinh(math.asinh(1.5 * q / p * math.sqrt(3.0 / p)) / 3.0)
    else:                                                        # p r negligible (vs ~ 0): r = cbrt(S sqrt(j))
        r = q ** (1.0 / 3.0)
    for _ in range(2):                                           # Newton polish
        d = 3.0 * r * r + p
        if d > 0.0:
            r -= (r * r * r + p * r - q) / d
    if r * r < knee:
        return r * r
    b, c = p + knee, p * knee - 2.0 * a * length                 # dv^2 + b dv + c = 0, c < 0 here
    return -2.0 * c / (b + math.sqrt(b * b - 4.0 * c))


def reachable_end_velocity(length: float, v_start: float, v_end: float, lim: Limits) -> float:
    """End velocity (mm/s) of the single ramp from v_start towards v_end that covers exactly `length` mm.

    Only meaningful when `length` is shorter than the ramp v_start -> v_end. Acceleration: the unique
    root. Deceleration: the ramp distance is not monotone in the end velocity; the lowest end velocity
    in [v_end, v_start] whose ramp covers `length` is returned (closed forms)."""
    if v_end >= v_start:
        return min(v_start + _accel_rise(length, v_start, lim), v_end)
    drops = [dv for dv in _decel_roots(length, v_start, lim) if 0 <= dv <= v_start - v_end]
    return v_start - max(drops) if drops else v_start


def shape_velocities(length: float, v_start: float, v_end: float, lim: Limits) -> tuple[str, float, float, float]:
    """(shape, v_peak, v_end reached, cruise time s) of the continuous profile, without building it."""
    vs, ve = float(v_start), float(v_end)
    if length == 0.0 and vs == ve:
        return "rest", vs, vs, 0.0
    if length < ramp_distance(vs, ve, lim):                     # cannot reach v_end: pure ACC or pure DEC
        vr = reachable_end_velocity(length, vs, ve, lim)
        return ("accel", vr, vr, 0.0) if ve >= vs else ("decel", vs, vr, 0.0)
    d_vmax = ramp_distance(vs, lim.v_max, lim) + ramp_distance(ve, lim.v_max, lim)
    if d_vmax <= length:                                        # cruise at v_max (Eq. 4)
        return "cruise", lim.v_max, ve, (length - d_vmax) / lim.v_max
    vp = _peak_both_trapezoids(length, vs, ve, lim)
    if vp is None:
        vp = solve_ramps(length, max(vs, ve), (vs, ve), lim.v_max, lim)
    return "peak", vp, ve, 0.0


def continuous_profile(length: float, v_start: float, v_end: float, lim: Limits) -> ContinuousProfile:
    """Standard 7-phase S-curve covering `length` mm from v_start to v_end (mm/s) under `lim`.

    The peak velocity vp >= max(vs, ve) solves S_acc(vp) + S_dec(vp) = S (closed form when both ramps
    reach a_max, else Newton in sqrt(vp - max(vs, ve))), accurate to ~1e-15 relative."""
    shape, vp, v_reached, t4 = shape_velocities(length, v_start, v_end, lim)
    if shape == "rest":
        return ContinuousProfile((0.0,) * 7, (0.0,) * 7, vp, vp, vp, 0.0, shape, lim)
    return _build(float(v_start), vp, v_reached, t4, length, shape, lim)
