"""Method `he2023` (the seed paper): symbolic derivation of the jerk formulas, Eq. 5 rounding, the three
situations, displacement exactly S, and violations reported (not hidden).

The derivation integrates the 7-phase jerk profile with sympy from scratch (Eqs. 1-3), imposes constant
displacement and velocity continuity (Eqs. 7-11) and solves for J1, J2; the code's formulas must equal it.
The printed Eq. 12 is shown to differ (REFERENCE §1.1 errata), the REFERENCE's corrected form to agree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc.plan import Limits, schedule
from cnc.plan.continuous import ramp_distance
from cnc.plan.he2023 import jerk_pure_acc, jerks_two_part, round_counts

TABLE1 = Limits(v_max=100.0, a_max=1000.0, j_max=30000.0)
S, vs, ve, T1, T2, T4, T6, T7, J1, J2, t = sp.symbols("S v_s v_e T1 T2 T4 T6 T7 J1 J2 t", positive=True)


def integrate_phases(jerks, durations, v0):
    """(s, v) at the end of consecutive constant-jerk phases, integrated symbolically (Eqs. 1-3)."""
    s_end, v_end, a_end = sp.Integer(0), v0, sp.Integer(0)
    for j, T in zip(jerks, durations):
        a = a_end + sp.integrate(j, (t, 0, t))
        v = v_end + sp.integrate(a, (t, 0, t))
        s = s_end + sp.integrate(v, (t, 0, t))
        s_end, v_end, a_end = s.subs(t, T), v.subs(t, T), a.subs(t, T)
    return sp.expand(s_end), sp.expand(v_end), sp.simplify(a_end)


def derive_two_part(t4):
    s_end, v_end, a_end = integrate_phases((J1, 0, -J1, 0, -J2, 0, J2), (T1, T2, T1, t4, T7, T6, T7), vs)
    assert a_end == 0                                   # acceleration returns to 0 (Eq. 3)
    sol = sp.solve([s_end - S, v_end - ve], [J1, J2], dict=True)[0]
    return sol[J1], sol[J2]


def test_jerks_with_cruise_match_symbolic_derivation():
    j1, j2 = derive_two_part(T4)
    c1, c2, _ = jerks_two_part(S, vs, ve, T1, T2, T4, T6, T7)
    assert sp.simplify(c1 - j1) == 0 and sp.simplify(c2 - j2) == 0


def test_jerks_without_cruise_match_symbolic_derivation():
    """Situation (2), Eq. 15: the same with T4 = 0."""
    j1, j2 = derive_two_part(0)
    c1, c2, _ = jerks_two_part(S, vs, ve, T1, T2, 0, T6, T7)
    assert sp.simplify(c1 - j1) == 0 and sp.simplify(c2 - j2) == 0


def test_printed_eq12_has_two_errors_and_reference_correction_holds():
    j1, j2 = derive_two_part(T4)
    printed_j1 = (2 * S - vs * (4 * T1 + 2 * T2 + 2 * T4 + T6 + 2 * T7) - ve * (T6 + 2 * T7)) / (
        (T1 ** 2 + T1 * T2) * (2 * T1 + T2 + 2 * T4 + T6 + T7))
    printed_j2 = (2 * S - vs * (2 * T1 + 2 * T2) - ve * (2 * T1 + T2 + 2 * T4 + 2 * T6 + 4 * T7)) / (
        T7 ** 2 * (2 * T1 + T2 + 2 * T4 + 3 * T6 + 2 * T7) + T6 * T7 * (2 * T1 + T2 + 2 * T4 + T6))
    assert sp.simplify(printed_j1 - j1) != 0 and sp.simplify(printed_j2 - j2) != 0
    fixed_j1 = (2 * S - vs * (4 * T1 + 2 * T2 + 2 * T4 + T6 + 2 * T7) - ve * (T6 + 2 * T7)) / (
        T1 * (T1 + T2) * (2 * T1 + T2 + 2 * T4 + T6 + 2 * T7))
    fixed_j2 = (2 * S - vs * (2 * T1 + T2) - ve * (2 * T1 + T2 + 2 * T4 + 2 * T6 + 4 * T7)) / (
        T7 ** 2 * (2 * T1 + T2 + 2 * T4 + 3 * T6 + 2 * T7) + T6 * T7 * (2 * T1 + T2 + 2 * T4 + T6))
    assert sp.simplify(fixed_j1 - j1) == 0 and sp.simplify(fixed_j2 - j2) == 0


def test_pure_acceleration_eq18_matches_symbolic_derivation():
    s_end, v_end, _ = integrate_phases((J1, 0, -J1), (T1, T2, T1), vs)
    j1 = sp.solve(s_end - S, J1)[0]
    code_j1, code_v_end = jerk_pure_acc(S, vs, T1, T2)
    assert sp.simplify(code_j1 - j1) == 0
    assert sp.simplify(code_v_end - v_end.subs(J1, j1)) == 0


# ---- Eq. 5 and the three situations ---------------------------------------------------------------------
def test_eq5_rounding_of_rest_to_rest_50mm():
    """T1 = 1/30 s -> ceil 34, T2 = 1/15 s -> round 67, T4 = 0.36667 s -> round 367 (Ts = 1 ms)."""
    durations = (1 / 30, 1 / 15, 1 / 30, 0.36666666666666664, 1 / 30, 1 / 15, 1 / 30)
    assert round_counts(durations, 0.001) == (34, 67, 34, 367, 34, 67, 34)
    prof = schedule(50.0, 0.0, 0.0, TABLE1, 0.001, method="he2023")
    assert prof.counts == (34, 67, 34, 367, 34, 67, 34)


def check_exact_displacement(prof, S_req, ve_expected):
    s, v, a, _ = prof.sample()
    assert abs(s[-1] - S_req) <= 1e-9 * S_req
    assert abs(v[-1] - ve_expected) <= 1e-9 * 100
    assert abs(a[-1]) <= 1e-6


def test_situation_1_with_cruise():
    prof = schedule(50.0, 0.0, 0.0, TABLE1, 0.001, method="he2023")
    check_exact_displacement(prof, 50.0, 0.0)
    assert prof.v_peak < 100.0 and prof.violations == {}      # like the paper's 99.91 mm/s


def test_situation_2_acc_dec_only():
    prof = schedule(1.0, 0.0, 0.0, TABLE1, 0.001, method="he2023")
    assert prof.counts[3] == 0 and prof.counts[1] == 0
    n1 = math.ceil(math.sqrt((math.sqrt(30000) / 2) ** (2 / 3) / 30000) / 0.001)   # T1 of the triangle
    assert prof.counts[0] == n1
    check_exact_displacement(prof, 1.0, 0.0)


def test_situation_3_pure_acceleration_breaks_jerk_limit():
    """0.3 mm, 20 -> 30 mm/s: T1 = 7.2 ms -> 8 periods; Eq. 18 gives J1 = 2(0.3 - 20*0.016)/(0.008^2*0.016)."""
    prof = schedule(0.3, 20.0, 30.0, TABLE1, 0.001, method="he2023")
    assert prof.counts == (8, 0, 8, 0, 0, 0, 0)
    j1 = 2 * (0.3 - 20 * 0.016) / (0.008 * 0.008 * 0.016)
    assert prof.jerks[0] == pytest.approx(j1, rel=1e-12)
    assert prof.violations["j"] == pytest.approx(abs(j1) / 30000, rel=1e-12)
    check_exact_displacement(prof, 0.3, 2 * 0.3 / 0.016 - 20)


def test_cruise_only_span_keeps_a_residual():
    """vs = ve = v_max over 5.00037 mm: no ramps in the continuous profile, Eq. 5 rounds the cruise."""
    prof = schedule(5.00037, 100.0, 100.0, TABLE1, 0.001, method="he2023")
    assert prof.counts == (0, 0, 0, 50, 0, 0, 0) and prof.length == pytest.approx(5.0, rel=1e-12)


def test_pure_deceleration_to_rest_goes_negative():
    """The paper's unhandled case: a pure deceleration to 0 rounded up ends with a negative velocity."""
    S_dec = ramp_distance(50.0, 0.0, TABLE1)
    prof = schedule(S_dec, 50.0, 0.0, TABLE1, 0.001, method="he2023")
    assert prof.v_end < 0 and prof.violations["v_neg"] < 0
    check_exact_displacement(prof, S_dec, prof.v_end)


limits_st = st.builds(Limits, v_max=st.floats(5.0, 500.0), a_max=st.floats(50.0, 20000.0),
                      j_max=st.floats(500.0, 2e6))


@settings(max_examples=150, deadline=None)
@given(lim=limits_st, fs=st.floats(0, 1), fe=st.floats(0, 1), x=st.floats(-2, 2.5),
       ts=st.sampled_from([5e-4, 1e-3, 2e-3]))
def test_displacement_is_exact(lim, fs, fe, x, ts):
    S_req, v0, v1 = 10.0 ** x, fs * lim.v_max, fe * lim.v_max
    prof = schedule(S_req, v0, v1, lim, ts, method="he2023")
    s, v, a, _ = prof.sample()
    if prof.counts[0] == prof.counts[6] == 0:        # documented: pure cruise keeps a residual
        assert v0 == v1 and prof.length == pytest.approx(v0 * prof.periods * ts, rel=1e-12)
        return
    assert abs(s[-1] - S_req) <= 1e-9 * S_req
    assert prof.length == S_req
    assert abs(v[-1] - prof.v_end) <= 1e-9 * lim.v_max and abs(a[-1]) <= 1e-9 * lim.a_max
    c = prof.counts
    assert c[2] == c[0] and c[4] == c[6]


def test_violations_are_common_on_random_spans():
    """REFERENCE §1.2: the printed scheme breaks a limit in about 1.5 % of random spans (here: some)."""
    rng = np.random.default_rng(12)
    broken = sum(bool(schedule(rng.uniform(0.5, 200), rng.uniform(0, 100), rng.uniform(0, 100),
                               TABLE1, 0.001, method="he2023").violations) for _ in range(600))
    assert 1 <= broken <= 60
