"""Method `he2023`: the paper's scheme, faithfully (He et al. 2023, §3).

1. The continuous S-curve (cnc.plan.continuous) gives T1..T7.
2. Eq. 5 time rounding: n1 = n3 = ceil(T1/Ts), n7 = n5 = ceil(T7/Ts), n2, n4, n6 = round(T/Ts)
   (round half up; a 1e-9 guard absorbs float noise such as T/Ts = 5.0000000001).
3. Jerk recalculation from constant displacement + velocity continuity, three situations:
   (1) with cruise (Eq. 12), (2) ACC + DEC only (Eq. 15), (3) pure ACC or pure DEC (Eqs. 16-18, the end
   velocity changes). Eqs. 12 and 15 as printed have two errors (a term of J1's denominator and one of
   J2's numerator); the corrected forms below are derived in tests/test_plan_he2023.py with sympy.

Nothing is repaired: limit violations of the result are reported by ``Profile.violations`` (this is the
baseline `exact` beats). Cases the paper does not cover are handled as documented in
:func:`schedule_he2023`. Units: mm, s, mm/s, mm/s^2, mm/s^3.
"""

from __future__ import annotations

import math

from .continuous import continuous_profile
from .limits import Limits
from .profile import Profile

GUARD = 1e-9     # periods: float noise allowed before ceil/round step up


def jerks_two_part(S, vs, ve, T1, T2, T4, T6, T7):
    """(J1, J2, vc) of situations (1) and (2) (T4 = 0): the corrected Eq. 12 / Eq. 15 in compact form
    (derived with sympy in tests/test_plan_he2023.py). Written in plain arithmetic so that sympy symbols work as arguments.

        J1 = [2S - vs(4T1+2T2+2T4+T6+2T7) - ve(T6+2T7)] / [T1(T1+T2)(2T1+T2+2T4+T6+2T7)]
        J2 = [2S - vs(2T1+T2) - ve(2T1+T2+2T4+2T6+4T7)] / [T7(T7+T6)(2T1+T2+2T4+T6+2T7)]
    """
    da, dd = 2 * T1 + T2, 2 * T7 + T6
    vc = (2 * S - vs * da - ve * dd) / (da + 2 * T4 + dd)      # Eqs. 9-11
    return (vc - vs) / (T1 * (T1 + T2)), (vc - ve) / (T7 * (T7 + T6)), vc   # Eqs. 7-8


def jerk_pure_acc(S, vs, T1, T2):
    """(J1, v_end) of situation (3), pure ACC (Eq. 18): J1 = (2S - 2vs(2T1+T2)) / (T1(T1+T2)^2 + T1^2(T1+T2))."""
    j1 = (2 * S - 2 * vs * (2 * T1 + T2)) / (T1 * (T1 + T2) ** 2 + T1 ** 2 * (T1 + T2))
    return j1, vs + j1 * T1 * (T1 + T2)


def round_counts(durations, ts: float) -> tuple[int, ...]:
    """Eq. 5: (n1..n7) with ceil for T1 = T3 and T5 = T7, round for T2, T4, T6."""
    ceil = lambda t: max(0, math.ceil(t / ts - GUARD))
    rnd = lambda t: max(0, math.floor(t / ts + 0.5 - GUARD))
    n1, n2, n4, n6, n7 = ceil(durations[0]), rnd(durations[1]), rnd(durations[3]), rnd(durations[5]), \
        ceil(durations[6])
    return (n1, n2, n1, n4, n7, n6, n7)


def schedule_he2023(S: float, vs: float, ve: float, lim: Limits, ts: float) -> Profile:
    """The paper's scheme for one span. Situations, after Eq. 5 rounding:

    * n1 > 0 and n7 > 0: (1)/(2), corrected Eq. 12/15; reaches v_end exactly.
    * continuous shape 'accel' (S too short): (3) pure ACC, Eq. 18; v_end = 2S/Da - vs.
    * continuous shape 'decel': (3) pure DEC, the mirror of Eq. 18; v_end = 2S/Dd - vs, which can be
      negative when decelerating to rest (the paper's unhandled case; reported in ``violations``).
    * not in the paper: n1 = 0 (v_peak == vs, e.g. vs = v_max) keeps v = vs through T4 and frees the end
      velocity as in (3); n7 = 0 frees the cruise velocity = v_end; both 0 (vs == ve cruise) keeps
      v = vs for round(S/(vs Ts)) periods and leaves the displacement residual in ``length``.
    """
    cont = continuous_profile(S, vs, ve, lim)
    counts = round_counts(cont.durations, ts)
    n1, n2, _, n4, n7, n6, _ = counts
    T1, T2, T4, T6, T7 = n1 * ts, n2 * ts, n4 * ts, n6 * ts, n7 * ts
    make = lambda c, j1, j2, vc, v_end, length=S: Profile.on_grid(
        c, j1, j2, vs, vc, v_end, length, ts, lim, "he2023", S, ve)
    if S == 0.0 and vs == ve:
        return make((0,) * 7, 0.0, 0.0, vs, vs)
    if cont.shape == "decel" or (n1 == 0 and n7 > 0):          # (3) pure DEC (after a cruise at vs)
        c = (0, 0, 0, n4, n7, n6, n7)
        v_end = 2 * (S - vs * T4) / (2 * T7 + T6) - vs
        return make(c, 0.0, (vs - v_end) / (T7 * (T7 + T6)), vs, v_end)
    if cont.shape == "accel" and n1 > 0:                       # (3) pure ACC, Eq. 18
        j1, v_end = jerk_pure_acc(S, vs, T1, T2)
        return make((n1, n2, n1, 0, 0, 0, 0), j1, 0.0, v_end, v_end)
    if n1 > 0 and n7 == 0:                                     # no DEC part: cruise velocity is free
        da = 2 * T1 + T2
        vc = (2 * S - vs * da) / (da + 2 * T4)
        return make((n1, n2, n1, n4, 0, 0, 0), (vc - vs) / (T1 * (T1 + T2)), 0.0, vc, vc)
    if n1 == 0 and n7 == 0:                                    # pure cruise: displacement residual
        n = max(1, round(S / (vs * ts))) if vs > 0 else 0
        return make((0, 0, 0, n, 0, 0, 0), 0.0, 0.0, vs, vs, vs * n * ts)
    j1, j2, vc = jerks_two_part(S, vs, ve, T1, T2, T4, T6, T7)   # (1) / (2)
    return make(counts, j1, j2, vc, ve)
