"""Baselines `du2015` (phases rounded up, displacement residual) and `naive` (continuous profile sampled,
last partial period cut off), plus properties every method shares (dispatch, reversal, sampler).

Independent truths: the continuous profile re-integrated with numpy.polynomial and evaluated at t = k*Ts,
ceil/floor of the continuous durations computed here, and the residual from an independent integration.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial as P

from cnc.plan import METHODS, InfeasibleSpan, Limits, schedule
from cnc.plan.continuous import continuous_profile

TABLE1 = Limits(v_max=100.0, a_max=1000.0, j_max=30000.0)
TS = 0.001
CASES = [(50.0, 0.0, 0.0), (1.0, 0.0, 0.0), (10.0, 50.0, 0.0), (200.0, 10.0, 90.0), (0.3, 20.0, 30.0),
         (3.0, 40.0, 45.0), (120.0, 100.0, 0.0)]


def evaluate(durations, jerks, v0, t):
    """s, v, a at times t of a piecewise-constant-jerk motion from (0, v0, 0), via numpy.polynomial."""
    t = np.asarray(t, float)
    s_out, v_out, a_out = (np.zeros(t.size) for _ in range(3))
    t0, s0, a0 = 0.0, 0.0, 0.0
    for k, (T, j) in enumerate(zip(durations, jerks)):
        a = P([a0, j])
        v = a.integ(k=[v0])
        s = v.integ(k=[s0])
        last = k == len(durations) - 1
        inside = (t >= t0) & ((t < t0 + T) | last)
        tau = t[inside] - t0
        s_out[inside], v_out[inside], a_out[inside] = s(tau), v(tau), a(tau)
        t0, s0, v0, a0 = t0 + T, s(T), v(T), a(T)
    return s_out, v_out, a_out


@pytest.mark.parametrize("S, vs, ve", CASES)
def test_du2015_rounds_every_phase_up_and_keeps_velocity_changes(S, vs, ve):
    cont = continuous_profile(S, vs, ve, TABLE1)
    prof = schedule(S, vs, ve, TABLE1, TS, method="du2015")
    want = [max(0, math.ceil(T / TS - 1e-9)) for T in cont.durations]
    assert list(prof.counts) == want
    j1, j2 = prof.jerks
    t1, t2, t6, t7 = (prof.counts[i] * TS for i in (0, 1, 5, 6))
    if t1:
        assert j1 * t1 * (t1 + t2) == pytest.approx(cont.v_peak - vs, rel=1e-12, abs=1e-12)
    if t7:
        assert j2 * t7 * (t7 + t6) == pytest.approx(cont.v_peak - cont.v_end, rel=1e-12, abs=1e-12)
    s_end, v_end, _ = evaluate(prof.durations, prof.phase_jerks, vs, [prof.duration])
    assert prof.length == pytest.approx(s_end[0], rel=1e-12)
    assert v_end[0] == pytest.approx(cont.v_end, abs=1e-9)
    if cont.shape in ("cruise", "peak"):
        assert prof.length >= S - 1e-12           # rounding up only adds time at >= the same speeds
    assert prof.rounding_error == pytest.approx(prof.length - S)


def test_du2015_leaves_a_residual():
    residuals = [abs(schedule(S, vs, ve, TABLE1, TS, method="du2015").rounding_error) for S, vs, ve in CASES]
    assert max(residuals) > 1e-3


@pytest.mark.parametrize("S, vs, ve", CASES)
def test_naive_samples_the_continuous_profile_and_cuts_the_last_period(S, vs, ve):
    cont = continuous_profile(S, vs, ve, TABLE1)
    prof = schedule(S, vs, ve, TABLE1, TS, method="naive")
    assert prof.periods == math.floor(cont.duration / TS + 1e-9) and sum(prof.counts) == prof.periods
    k = np.arange(prof.periods + 1)
    s_ref, v_ref, a_ref = evaluate(cont.durations, cont.phase_jerks, vs, k * TS)
    s, v, a, _ = prof.sample()
    assert np.allclose(s, s_ref, atol=1e-9) and np.allclose(v, v_ref, atol=1e-7)
    assert np.allclose(a, a_ref, atol=1e-5)
    assert prof.length == pytest.approx(s_ref[-1], abs=1e-12) and prof.length <= S + 1e-12
    assert prof.violations == {}                          # the continuous profile respects the limits


@pytest.mark.parametrize("method", sorted(METHODS))
@pytest.mark.parametrize("S, vs, ve", CASES)
def test_reversal_and_sampler_for_every_method(method, S, vs, ve):
    try:
        prof = schedule(S, vs, ve, TABLE1, TS, method=method)
    except InfeasibleSpan:
        assert method == "exact"
        return
    r = prof.reversed()
    n = prof.periods
    k = np.arange(n + 1)
    s, v, a, _ = prof.sample()
    sr, vr, ar, _ = r.sample(n - k)
    assert np.allclose(sr, prof.length - s, atol=1e-9) and np.allclose(vr, v, atol=1e-9)
    assert np.allclose(ar, -a, atol=1e-6)
    assert r.counts == prof.counts[::-1] and r.method == prof.method
    with pytest.raises(ValueError):
        prof.sample([n + 1])


def test_methods_are_listed():
    assert set(METHODS) == {"exact", "he2023", "du2015", "naive"}


def test_benchmark_tool_runs(capsys):
    """tools/bench_scheduler.py (the README's benchmark command) on a few spans: exact breaks nothing."""
    import importlib.util
    from pathlib import Path
    path = Path(__file__).resolve().parents[1] / "tools" / "bench_scheduler.py"
    spec = importlib.util.spec_from_file_location("bench_scheduler", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert bench.main(["-n", "300", "--ref-n", "0"]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("| exact |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[1]) <= 1e-9 and cells[2:7] == ["0"] * 5     # rounding error, limits broken
