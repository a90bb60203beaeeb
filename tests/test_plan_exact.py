"""Method `exact`: zero rounding error and every limit held, checked against independent evaluations.

Independent truths used here:
* the piecewise polynomials re-integrated from the jerk with numpy.polynomial (not the Profile's code),
  evaluated densely inside every phase (so interior extrema are seen, not only the samples);
* a brute-force search over raw period counts (n1, n2, n4, n6, n7) with the limits checked directly on
  J1, J2, J*T1, vc — no capacity argument — for the fewest periods;
* REFERENCE §1.2 / §3 figures (0 -> 50 mm in 634 periods; 80 -> 70 mm/s over 0.05 mm has no solution).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from numpy.polynomial import Polynomial as P

from cnc.plan import InfeasibleSpan, Limits, Profile, max_reachable_velocity, schedule
from cnc.plan.continuous import continuous_profile

TABLE1 = Limits(v_max=100.0, a_max=1000.0, j_max=30000.0)
RTOL = 1e-9


# ---- independent evaluation of a profile ---------------------------------------------------------------
def phase_polys(prof: Profile) -> list[tuple[float, P, P, P]]:
    """(t_start, s(tau), v(tau), a(tau)) per phase, integrated from the jerk with numpy.polynomial."""
    out, t, s0, v0, a0 = [], 0.0, 0.0, prof.v_start, prof.a_start
    for T, j in zip(prof.durations, prof.phase_jerks):
        a = P([a0, j])
        v = a.integ(k=[v0])
        s = v.integ(k=[s0])
        out.append((t, s, v, a))
        t, s0, v0, a0 = t + T, s(T), v(T), a(T)
    return out


def dense_extremes(prof: Profile, per_phase: int = 64) -> dict[str, float]:
    """max v, min v, max |a|, max |j| over a dense grid inside every phase (independent of Profile)."""
    v_hi, v_lo, a_abs, j_abs = prof.v_start, prof.v_start, 0.0, 0.0
    for (t0, s, v, a), T, j in zip(phase_polys(prof), prof.durations, prof.phase_jerks):
        if T <= 0:
            continue
        tau = np.linspace(0.0, T, per_phase)
        roots = [r.real for r in a.roots() if abs(r.imag) < 1e-300 and 0 < r.real < T] if j else []
        tau = np.concatenate([tau, roots])
        v_hi, v_lo = max(v_hi, v(tau).max()), min(v_lo, v(tau).min())
        a_abs, j_abs = max(a_abs, np.abs(a(tau)).max()), max(j_abs, abs(j))
    return {"v": v_hi, "v_min": v_lo, "a": a_abs, "j": j_abs}


def independent_sample(prof: Profile, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s, v, a at t = k*Ts from the re-integrated polynomials (phases found from integer counts)."""
    polys, ends = phase_polys(prof), np.cumsum(prof.counts)
    s, v, a = (np.empty(k.size) for _ in range(3))
    for n, kk in enumerate(k):
        i = min(int(np.searchsorted(ends, kk, side="right")), 6)
        t0, ps, pv, pa = polys[i]
        tau = (kk - (ends[i] - prof.counts[i])) * prof.period
        s[n], v[n], a[n] = ps(tau), pv(tau), pa(tau)
    return s, v, a


def assert_within_limits(prof: Profile, lim: Limits) -> None:
    ex = dense_extremes(prof)
    assert ex["v"] <= lim.v_max * (1 + RTOL), ex
    assert ex["v_min"] >= -RTOL * lim.v_max, ex
    assert ex["a"] <= lim.a_max * (1 + RTOL), ex
    assert ex["j"] <= lim.j_max * (1 + RTOL), ex
    assert prof.violations == {}


# ---- strategies ----------------------------------------------------------------------------------------
limits_st = st.builds(Limits, v_max=st.floats(5.0, 500.0), a_max=st.floats(50.0, 20000.0),
                      j_max=st.floats(500.0, 2e6))
fraction_st = st.one_of(st.just(0.0), st.just(1.0), st.floats(0.0, 1.0))
length_st = st.one_of(st.floats(-6.0, -2.0), st.floats(-2.0, 3.0)).map(lambda x: 10.0 ** x)
period_st = st.sampled_from([1e-4, 5e-4, 1e-3, 2e-3])


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lim=limits_st, fs=fraction_st, fe=fraction_st, S=length_st, ts=period_st)
def test_exact_properties(lim, fs, fe, S, ts):
    vs, ve = fs * lim.v_max, fe * lim.v_max
    assume(S / (min(lim.v_max, 1.0) * ts) < 5e6)          # keep sample() arrays small
    try:
        prof = schedule(S, vs, ve, lim, ts)
    except InfeasibleSpan:
        event("infeasible")
        return
    c = prof.counts
    assert len(c) == 7 and all(isinstance(n, int) and n >= 0 for n in c)
    assert c[2] == c[0] and c[4] == c[6] and prof.periods == sum(c)
    assert prof.durations == tuple(n * ts for n in c) and prof.duration == prof.periods * ts
    # zero rounding error: the sampled end position is S
    s, v, a, j = prof.sample()
    assert s.size == prof.periods + 1
    assert abs(s[-1] - S) <= 1e-9 * S + 1e-15
    assert prof.length == S
    assert (s[0], v[0], s[-1], v[-1], a[-1]) == (0.0, vs, S, prof.v_end, 0.0)   # both ends to the bit
    s_fwd, v_fwd, a_fwd = prof.forward_end()          # all 7 phases integrated from the start
    assert abs(s_fwd - S) <= 1e-9 * S + 1e-15 and abs(v_fwd - prof.v_end) <= 1e-9 * lim.v_max
    # velocities: never negative, never above the request, exact unless reduced
    assert 0.0 <= prof.v_end <= ve and abs(v[-1] - prof.v_end) <= 1e-9 * lim.v_max
    assert abs(v[0] - vs) == 0.0 and a[0] == 0.0 and abs(a[-1]) <= 1e-9 * lim.a_max
    # limits on the piecewise polynomials (dense + interior extrema) and at the samples
    assert_within_limits(prof, lim)
    assert v.max() <= lim.v_max * (1 + RTOL) and v.min() >= -RTOL * lim.v_max
    # continuity of v and a at phase boundaries: independent integration reaches v_peak / 0 there
    polys = phase_polys(prof)
    T = prof.durations
    v3, a3 = polys[2][2](T[2]), polys[2][3](T[2])
    assert abs(v3 - prof.v_peak) <= 1e-9 * lim.v_max and abs(a3) <= 1e-9 * lim.a_max
    # the sampler agrees with the independently integrated phase polynomials
    k = np.unique(np.r_[0, prof.periods, np.cumsum(c), np.linspace(0, prof.periods, 9).astype(int)])
    s_ref, v_ref, a_ref = independent_sample(prof, k)
    s_k, v_k, a_k, _ = prof.sample(k)
    assert np.allclose(s_k, s_ref, rtol=0, atol=1e-12 * max(S, 1.0))
    assert np.allclose(v_k, v_ref, rtol=0, atol=1e-10 * lim.v_max)
    assert np.allclose(a_k, a_ref, rtol=0, atol=1e-9 * lim.a_max)
    # the interpolator's s-only sampler is the same cubic: equal to the independent integration too
    s_only = prof.s_at(k)
    assert np.allclose(s_only, s_ref, rtol=0, atol=1e-12 * max(S, 1.0))
    assert np.array_equal(s_only, s_k) and np.array_equal(prof.reversed().s_at(k), prof.reversed().sample(k)[0])


@settings(max_examples=80, deadline=None)
@given(lim=limits_st, fs=fraction_st, fe=fraction_st, S=length_st, ts=period_st)
def test_reversed_invariants(lim, fs, fe, S, ts):
    try:
        prof = schedule(S, fs * lim.v_max, fe * lim.v_max, lim, ts)
    except InfeasibleSpan:
        event("infeasible")
        return
    assume(prof.periods <= 200_000)
    r = prof.reversed()
    assert r.counts == prof.counts[::-1] and r.jerks == prof.jerks[::-1]
    assert (r.v_start, r.v_end, r.v_peak, r.length) == (prof.v_end, prof.v_start, prof.v_peak, prof.length)
    n = prof.periods
    k = np.unique(np.linspace(0, n, 11).astype(int))
    s, v, a, _ = prof.sample(n - k)
    sr, vr, ar, _ = r.sample(k)
    assert np.allclose(sr, prof.length - s, rtol=0, atol=1e-9 * max(S, 1e-3))
    assert np.allclose(vr, v, rtol=0, atol=1e-9 * lim.v_max)
    assert np.allclose(ar, -a, rtol=0, atol=1e-9 * lim.a_max)
    assert r.violations == prof.violations == {}
    end = r.sample([n])
    assert (end[0][0], end[1][0]) == (prof.length, prof.v_start)       # e.g. a stop ends at exactly 0
    back = r.reversed()
    assert back.counts == prof.counts and back.jerks == prof.jerks


# ---- regression cases ----------------------------------------------------------------------------------
def test_reference_rest_to_rest_50mm():
    """REFERENCE §3: 0 -> 50 mm from rest, Table 1: 0.633333 s continuous; the lower bound is 634 periods."""
    prof = schedule(50.0, 0.0, 0.0, TABLE1, 0.001)
    assert prof.periods == math.ceil(0.633333333 / 0.001) == 634
    assert prof.v_peak <= 100.0 and prof.v_end == 0.0
    assert abs(prof.sample([634])[0][0] - 50.0) <= 1e-12
    assert_within_limits(prof, TABLE1)


def test_reference_infeasible_span():
    """REFERENCE §1.2: 80 -> 70 mm/s over 0.05 mm has no integer-period solution."""
    with pytest.raises(InfeasibleSpan):
        schedule(0.05, 80.0, 70.0, TABLE1, 0.001)
    assert issubclass(InfeasibleSpan, ValueError)


def test_cruise_at_vmax_exact_periods():
    """vs = ve = v_max and S a whole number of periods at v_max: pure cruise, no ramps."""
    prof = schedule(5.0, 100.0, 100.0, TABLE1, 0.001)
    assert prof.counts == (0, 0, 0, 50, 0, 0, 0) and prof.jerks == (0.0, 0.0)


def test_cruise_at_vmax_off_grid_dips():
    """vs = ve = v_max, S not on the grid: the integer profile must dip below v_max (never above)."""
    prof = schedule(5.00037, 100.0, 100.0, TABLE1, 0.001)
    assert prof.periods == math.ceil(5.00037 / (100.0 * 0.001))
    assert prof.v_peak < 100.0 and prof.v_end == 100.0
    assert_within_limits(prof, TABLE1)


def test_small_velocity_change_below_knee():
    """a_max^2 / j_max = 33.3 mm/s exceeds the change 10 -> 12 mm/s: no constant-acceleration phase needed."""
    prof = schedule(30.0, 10.0, 12.0, TABLE1, 0.001)
    assert prof.v_end == 12.0
    assert_within_limits(prof, TABLE1)


@pytest.mark.parametrize("S", [1e-9, 1e-6, 1e-3])
def test_tiny_span_from_rest(S):
    prof = schedule(S, 0.0, 0.0, TABLE1, 0.001)
    assert prof.v_end == 0.0 and abs(prof.sample([prof.periods])[0][0] - S) <= 1e-9 * S
    assert_within_limits(prof, TABLE1)


def test_very_long_span():
    prof = schedule(1e5, 0.0, 0.0, TABLE1, 0.001)
    assert prof.periods == math.ceil(continuous_profile(1e5, 0.0, 0.0, TABLE1).duration / 0.001 - 1e-9)
    assert abs(prof.sample([prof.periods])[0][0] - 1e5) <= 1e-9 * 1e5


def test_too_short_to_reach_end_velocity_is_reduced():
    """Pure ACC: 1 mm cannot take 0 -> 100 mm/s; the end velocity is reduced and reached exactly."""
    prof = schedule(1.0, 0.0, 100.0, TABLE1, 0.001)
    reach = continuous_profile(1.0, 0.0, 100.0, TABLE1).v_end          # continuous upper bound
    assert 0.9 * reach < prof.v_end < reach
    assert abs(prof.sample([prof.periods])[1][0] - prof.v_end) <= 1e-9


def test_deceleration_to_rest_never_negative():
    """Stopping spans end at exactly 0 (or are refused), never below — the paper's pure-DEC problem."""
    rng = np.random.default_rng(3)
    done = 0
    for _ in range(200):
        vs, S = rng.uniform(1, 100), 10 ** rng.uniform(-1, 1.5)
        try:
            prof = schedule(S, vs, 0.0, TABLE1, 0.001)
        except InfeasibleSpan:
            continue
        done += 1
        assert prof.v_end == 0.0
        assert dense_extremes(prof)["v_min"] >= -1e-12      # float noise of the polynomial evaluation
    assert done > 50


def test_zero_length():
    prof = schedule(0.0, 0.0, 0.0, TABLE1, 0.001)
    assert prof.periods == 0 and prof.sample()[0].tolist() == [0.0]
    with pytest.raises(InfeasibleSpan):
        schedule(0.0, 10.0, 10.0, TABLE1, 0.001)


@pytest.mark.parametrize("args", [
    (-1.0, 0.0, 0.0), (1.0, -1.0, 0.0), (1.0, 0.0, -1.0), (float("nan"), 0.0, 0.0), (1.0, 100.1, 0.0),
    (1.0, 0.0, 100.1), (float("inf"), 0.0, 0.0)])
def test_invalid_input(args):
    with pytest.raises(ValueError):
        schedule(*args, TABLE1, 0.001)


def test_invalid_limits_period_method():
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            Limits(v_max=bad, a_max=1.0, j_max=1.0)
        with pytest.raises(ValueError):
            schedule(1.0, 0.0, 0.0, TABLE1, bad)
    with pytest.raises(ValueError, match="unknown method"):
        schedule(1.0, 0.0, 0.0, TABLE1, 0.001, method="magic")


# ---- max_reachable_velocity ----------------------------------------------------------------------------
def test_max_reachable_velocity_is_reached_both_ways():
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(150):
        S, v = 10 ** rng.uniform(-2, 2.5), rng.choice([0.0, rng.uniform(0, 100)])
        try:
            m = max_reachable_velocity(S, v, TABLE1, 0.001)
        except InfeasibleSpan:
            continue
        checked += 1
        assert v <= m <= 100.0 or m < v            # may also be a reachable lower speed (short spans)
        assert schedule(S, v, m, TABLE1, 0.001).v_end == m
        assert schedule(S, m, v, TABLE1, 0.001).v_end == v       # the reverse decelerates exactly
        cont = continuous_profile(S, v, 100.0, TABLE1).v_end       # no integer profile beats continuous
        assert m <= cont * (1 + 1e-9)
    assert checked > 80


# ---- fewest periods: brute force over raw counts -------------------------------------------------------
def brute_force_min_periods(S, vs, ve, lim, ts, k1=10, k2=24, k4=40):
    """Fewest periods over all (n1, n2, n4, n6, n7) with n1, n7 >= 1 reaching ve exactly (limits checked
    directly on J1, J2, accelerations and vc), or None."""
    n1 = np.arange(1, k1 + 1)[:, None, None, None, None]
    n2 = np.arange(0, k2 + 1)[None, :, None, None, None]
    n4 = np.arange(0, k4 + 1)[None, None, :, None, None]
    n6 = np.arange(0, k2 + 1)[None, None, None, :, None]
    n7 = np.arange(1, k1 + 1)[None, None, None, None, :]
    T1, T2, T4, T6, T7 = n1 * ts, n2 * ts, n4 * ts, n6 * ts, n7 * ts
    da, dd = 2 * T1 + T2, 2 * T7 + T6
    vc = (2 * S - vs * da - ve * dd) / (da + 2 * T4 + dd)
    j1, j2 = (vc - vs) / (T1 * (T1 + T2)), (vc - ve) / (T7 * (T7 + T6))
    tol = 1 + RTOL
    ok = ((np.abs(j1) <= lim.j_max * tol) & (np.abs(j2) <= lim.j_max * tol)
          & (np.abs(j1) * T1 <= lim.a_max * tol) & (np.abs(j2) * T7 <= lim.a_max * tol)
          & (vc <= lim.v_max * tol) & (vc >= 0))
    n = (2 * n1 + n2 + n4 + n6 + 2 * n7) + 0 * vc
    return int(n[ok].min()) if ok.any() else None


@pytest.mark.parametrize("seed", range(6))
def test_fewest_periods_against_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    ts = 0.005                                 # coarse period: every count stays small
    S, vs, ve = rng.uniform(0.1, 3.0), rng.uniform(0, 60), rng.uniform(0, 60)
    best = brute_force_min_periods(S, vs, ve, TABLE1, ts)
    try:
        prof = schedule(S, vs, ve, TABLE1, ts)
    except InfeasibleSpan:
        assert best is None
        return
    if prof.v_end == ve and best is not None:
        c = prof.counts
        assert c[0] <= 10 and c[1] <= 24 and c[3] <= 40 and c[5] <= 24 and c[6] <= 10
        assert prof.periods == best
    else:
        assert best is None          # reduced end velocity only when ve cannot be reached exactly


def test_periods_never_below_the_continuous_bound():
    """The continuous S-curve is time-optimal under the same limits, so no integer-period profile reaching
    ve is shorter than ceil(T_continuous / Ts); most spans meet the bound or exceed it by one period."""
    rng = np.random.default_rng(41)
    gaps = []
    for _ in range(300):
        S, vs, ve = 10 ** rng.uniform(-1, 2.7), rng.uniform(0, 100), rng.uniform(0, 100)
        cont = continuous_profile(S, vs, ve, TABLE1)
        if cont.shape in ("accel", "decel"):
            continue
        try:
            prof = schedule(S, vs, ve, TABLE1, 0.001)
        except InfeasibleSpan:
            continue
        if prof.v_end == ve:
            gaps.append(prof.periods - math.ceil(cont.duration / 0.001 - 1e-9))
    assert len(gaps) > 150 and min(gaps) >= 0
    assert np.mean(np.array(gaps) <= 1) > 0.95


@pytest.mark.parametrize("seed", range(4))
def test_unreachable_bound_against_brute_force(seed):
    """Spans the bound calls too short to reach ve > vs (even with a dip) have no profile reaching ve in
    a brute-force search over raw counts, and none in the scheduler's widest candidate sets."""
    from cnc.plan import exact
    rng = np.random.default_rng(300 + seed)
    ts, hits = 0.005, 0
    for _ in range(40):
        vs, ve = rng.uniform(0, 3.0) if rng.random() < 0.5 else rng.uniform(0, 40), rng.uniform(5, 60)
        S = rng.uniform(0.02, 1.2) * ve * 0.05
        if not exact._unreachable(S, vs, ve, TABLE1):
            continue
        hits += 1
        assert brute_force_min_periods(S, vs, ve, TABLE1, ts) is None
        _, centers, total = exact._part_lengths(S, vs, ve, TABLE1, ts)
        for pairs in (exact._pairs([centers], TABLE1, ts, ladder=True), exact._wide_pairs([centers], total, TABLE1, ts)):
            assert exact._two_sided(S, vs, ve, TABLE1, ts, pairs) is None
    assert hits >= 5


def brute_force_one_ramp(S, vs, ve, lim, ts, parts, k4=400):
    """Highest end velocity w <= ve over every one-ramp-one-cruise profile with ramp length D in ``parts``
    (periods; all splits n1 + n2 + n1 = D) and n4 <= k4 cruise periods, before (DEC) or after (ACC) the
    ramp; the limits are checked directly on the ramp's jerk and acceleration. Displacement from the phase
    areas: ramp (v0 + v1) D Ts / 2, cruise v n4 Ts."""
    best = -math.inf
    n4 = np.arange(0, k4 + 1)
    for D in parts:
        for n1 in range(1, D // 2 + 1):
            T1, T2 = n1 * ts, (D - 2 * n1) * ts
            acc_w = (2 * S / ts - vs * D) / (D + 2 * n4)              # ACC: ramp vs -> w, cruise at w
            dec_w = (2 * S - 2 * vs * n4 * ts) / (D * ts) - vs        # DEC: cruise at vs, ramp vs -> w
            for w in (acc_w, dec_w):
                j = np.abs(w - vs) / (T1 * (T1 + T2))
                ok = ((j <= lim.j_max * (1 + RTOL)) & (j * T1 <= lim.a_max * (1 + RTOL)) & (w >= 0)
                      & (w <= min(ve, lim.v_max) * (1 + 1e-13)))
                if ok.any():
                    best = max(best, float(w[ok].max()))
    return best


@pytest.mark.parametrize("seed", range(3))
def test_one_ramp_search_against_brute_force(seed):
    """The one-sided search (pure ACC and pure DEC in one pass) finds the best end velocity a brute force
    over raw counts finds on the same ramp lengths, on spans too short to reach ve."""
    from cnc.plan import exact
    rng = np.random.default_rng(900 + seed)
    ts, checked = 0.001, 0
    for _ in range(60):
        vs, ve = rng.uniform(0, 30), rng.uniform(0, 60)
        S = rng.uniform(0.05, 0.6)
        shape, centers, total = exact._part_lengths(S, vs, ve, TABLE1, ts)
        if shape not in ("accel", "decel"):
            continue
        sums = [centers[0] + centers[1]]                          # the ramp-length centre, as search uses
        got = exact._one_sided(S, vs, ve, TABLE1, ts, sums)
        parts = sorted(set(exact.one_sided_lengths(sums)))
        want = brute_force_one_ramp(S, vs, ve, TABLE1, ts, parts)
        if got is None:
            assert want == -math.inf
            continue
        checked += 1
        assert got[0] == pytest.approx(want, rel=1e-12, abs=1e-12)
    assert checked >= 20


def test_quick_rejections_agree_with_the_full_search():
    """Every span refused by a quick bound is also refused by the candidate search run without it."""
    from cnc.plan.exact import search
    rng = np.random.default_rng(21)
    refused = 0
    for _ in range(400):
        S, vs, ve = 10 ** rng.uniform(-2, 0.5), rng.uniform(0, 100), rng.uniform(0, 100)
        try:
            schedule(S, vs, ve, TABLE1, 0.001)
            continue
        except InfeasibleSpan as exc:
            if "no integer-period profile" in str(exc):
                continue                                   # refused by the search itself
        refused += 1
        with pytest.raises(InfeasibleSpan):
            search(S, vs, ve, TABLE1, 0.001)
    assert refused > 100


def test_caches_keep_limits_and_periods_apart():
    """Capacity tables, candidate arrays and the off-grid memo are keyed by everything they depend on: a
    result computed after other limits and periods filled the caches equals the one from empty caches."""
    from cnc.plan import exact
    rng = np.random.default_rng(77)
    spans = [(10 ** rng.uniform(-1.5, 1.5), rng.uniform(0, 50), rng.uniform(0, 50)) for _ in range(40)]
    setups = [(TABLE1, 0.001), (Limits(50.0, 400.0, 9000.0), 0.001), (TABLE1, 0.002), (Limits(100.0, 1000.0, 3e5), 0.001)]

    def run(lim, ts):
        out = []
        for S, vs, ve in spans:
            try:
                p = schedule(S, vs, ve, lim, ts)
                out.append((p.counts, p.jerks, p.v_end))
            except InfeasibleSpan as exc:
                out.append(str(exc))
        return out

    def clear():
        for cache in (exact._CAP_CACHE, exact._CAP_VALUES, exact._SPLITS, exact._PAIR_CACHE, exact._CANDIDATES,
                      exact._GRID_CACHE):
            cache.clear()
        exact._cap_held[0] = 0

    fresh = []
    for lim, ts in setups:
        clear()
        fresh.append(run(lim, ts))
    clear()
    for _ in range(2):                                  # interleaved, caches warm with the other setups
        for (lim, ts), want in zip(setups, fresh):
            assert run(lim, ts) == want


@pytest.mark.parametrize("lim, ts", [(TABLE1, 0.001), (Limits(50.0, 400.0, 9000.0), 0.002),
                                     (Limits(100.0, 1000.0, 3e5), 0.001), (Limits(10.0, 7.0, 20.0), 0.001)])
def test_capacity_table_against_every_split(lim, ts):
    """The capacities the search reads (a cached table per set of limits, grown on demand) are the best
    velocity change over every split n1 + n2 + n1 = D of a D-period ramp (brute force, j_max and a_max
    bounds directly), times 1 + SLACK; the off-grid bound's table length follows the requests alone."""
    from cnc.plan import exact
    table = exact._cap_values(1500, lim, ts)
    assert table.size >= 1500 and not table.flags.writeable
    for d in list(range(0, 40)) + [97, 256, 257, 1023, 1499]:
        n1 = np.arange(1, d // 2 + 1)
        brute = np.minimum(lim.j_max * n1 * (d - n1) * ts * ts, lim.a_max * (d - n1) * ts).max(initial=0.0)
        assert table[d] == pytest.approx(brute * (1.0 + exact.SLACK), rel=1e-12, abs=0.0)
        assert table[d] == exact.capacity(np.array([d]), lim, ts)[0] * (1.0 + exact.SLACK)
    assert exact.capacity_table(10, lim, ts)[:10] == table[:10].tolist()
    exact._CAP_CACHE.clear()
    assert exact._cap_entry(100, lim, ts) == [2048] and exact._cap_entry(3000, lim, ts) == [4096]


def test_readme_examples():
    """The calls shown in the README section, checked against hand-derived values / invariants."""
    prof = schedule(50.0, 0.0, 0.0, TABLE1, 0.001)
    assert prof.periods == 634 and sum(prof.counts) == 634
    n1, n2 = prof.counts[0], prof.counts[1]
    assert prof.v_peak == 100.0                                     # cruise at v_max ...
    assert prof.jerks[0] == pytest.approx(100.0 / (n1 * 1e-3 * (n1 + n2) * 1e-3), rel=1e-12)  # ... Eq. 7
    reach = continuous_profile(0.3, 20.0, 30.0, TABLE1).v_end      # 21.56 mm/s continuous upper bound
    v_end = schedule(0.3, 20.0, 30.0, TABLE1, 0.001).v_end
    assert 20.0 < v_end < reach
    m = max_reachable_velocity(1.0, 0.0, TABLE1, 0.001)
    assert 0.95 * continuous_profile(1.0, 0.0, 100.0, TABLE1).v_end < m <= continuous_profile(
        1.0, 0.0, 100.0, TABLE1).v_end
    with pytest.raises(InfeasibleSpan):
        schedule(0.05, 80.0, 70.0, TABLE1, 0.001)


def test_a_candidate_over_a_limit_by_round_off_is_no_profile_not_a_crash():
    # jerk low against acceleration, Ts = 0.25 ms: the only candidate found ends with a 4-period bump whose
    # jerk lands 2e-9 above j_max after the divisions that give it; no profile may break a limit, so this
    # span has none (InfeasibleSpan, which the look-ahead repairs) -- and a profile, when one is returned,
    # holds every limit exactly as _verify states them
    lim = Limits(748.7677741025925, 8903.906886204968, 2205.531793514366)
    try:
        p = schedule(12.058518702508652, 294.50441950310307, 719.2531429744331, lim, 0.00025)
    except InfeasibleSpan as e:
        assert "round-off" in str(e)
    else:
        assert max(abs(j) for j in p.phase_jerks) <= lim.j_max * (1 + 1e-9)


@pytest.mark.parametrize("method", ["exact", "naive"])
def test_sample_against_exact_rational_integration(method):
    """Profile.sample (phases 1-4 from the start state, 5-7 from the end state, one cubic in the signed
    time from the phase's anchor) agrees with the 7 phase polynomials integrated forward in exact rational
    arithmetic from the start state (Eqs. 1-3), at every period, forward and time-reversed."""
    from fractions import Fraction as F
    rng = np.random.default_rng(58)
    checked = 0
    for _ in range(12):
        S, vs, ve = 10 ** rng.uniform(-0.5, 1.5), rng.uniform(0, 60), rng.uniform(0, 60)
        try:
            prof = schedule(S, vs, ve, TABLE1, 0.001, method)
        except InfeasibleSpan:
            continue
        for p in (prof, prof.reversed()):
            want = []
            for k in range(p.periods + 1):
                t, t0, s, v, a = F(k) * F(p.period), F(0), F(0), F(p.v_start), F(p.a_start)
                for T, j in zip(p.durations, p.phase_jerks):
                    T, j = F(T), F(j)
                    dt = min(max(t - t0, F(0)), T)           # time spent in this phase by t
                    if dt > 0:
                        s, v, a = s + dt * (v + dt * (a / 2 + dt * j / 6)), v + dt * (a + dt * j / 2), a + dt * j
                    t0 += T
                want.append((float(s), float(v), float(a)))
            s, v, a, _ = p.sample()
            want = np.array(want)
            scale = max(p.length, 1.0)
            assert np.allclose(s, want[:, 0], rtol=0, atol=1e-9 * scale)
            assert np.allclose(v, want[:, 1], rtol=0, atol=1e-9 * TABLE1.v_max)
            assert np.allclose(a, want[:, 2], rtol=0, atol=1e-8 * TABLE1.a_max)
            checked += 1
    assert checked >= 8
