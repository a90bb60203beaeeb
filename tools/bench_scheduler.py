"""Benchmark of the S-curve schedulers (issue 3): rounding error, limit violations, periods, speed.

    python tools/bench_scheduler.py                 # 100,000 random spans, all methods + Ruckig
    python tools/bench_scheduler.py -n 5000 --seed 2

Cases: vs, ve uniform in [0, v_max], S log-uniform in [0.01, 500] mm, Table 1 limits, Ts = 1 ms.
Per method: max rounding error |s(T) - S| (mm; s(T) integrates the 7 phase polynomials forward from the
start, so float noise counts too — the sampler itself pins both end states), cases breaking
each limit on the piecewise polynomials (v > v_max, |a| > a_max, |j| > j_max, v < 0; relative tolerance
1e-9), mean periods over the lower bound ceil(T_continuous / Ts) and relative time overhead (on the spans
whose continuous profile reaches ve and the method reaches ve too), microseconds per call.
Ruckig (DurationDiscretization.Discrete) runs the same cases as the outside reference: its duration in
periods and how far its jerk switching times sit off the period grid.
A second table repeats REFERENCE §1.2 for he2023 (20,000 cases, vs, ve in [0, 100], S uniform in [0.5, 200]).
Output: markdown on stdout.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cnc.plan import InfeasibleSpan, Limits, schedule  # noqa: E402
from cnc.plan.continuous import continuous_profile     # noqa: E402

TABLE1 = Limits(v_max=100.0, a_max=1000.0, j_max=30000.0)
TS = 0.001
METHODS = ("exact", "he2023", "du2015", "naive")


def make_cases(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    S = 10.0 ** rng.uniform(math.log10(0.01), math.log10(500.0), n)
    return np.column_stack([S, rng.uniform(0, TABLE1.v_max, n), rng.uniform(0, TABLE1.v_max, n)])


def continuous_reference(cases: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T_continuous s, reaches_ve bool) per case."""
    T, reach = np.empty(len(cases)), np.empty(len(cases), bool)
    for i, (S, vs, ve) in enumerate(cases):
        c = continuous_profile(S, vs, ve, TABLE1)
        T[i], reach[i] = c.duration, c.shape not in ("accel", "decel")
    return T, reach


def time_method(method: str, cases: np.ndarray, repeats: int = 3) -> float:
    """Microseconds of CPU time per schedule() call (infeasible spans included), median of `repeats`
    passes (process_time: other processes on the machine do not count)."""
    rows = [(float(S), float(vs), float(ve)) for S, vs, ve in cases]
    passes = []
    for _ in range(repeats):
        t0 = time.process_time()
        for S, vs, ve in rows:
            try:
                schedule(S, vs, ve, TABLE1, TS, method)
            except InfeasibleSpan:
                pass
        passes.append(time.process_time() - t0)
    return float(np.median(passes)) / len(cases) * 1e6


def evaluate(method: str, cases: np.ndarray, T: np.ndarray, reach: np.ndarray) -> dict:
    n = len(cases)
    periods = np.full(n, -1)
    err = np.zeros(n)
    reached = np.zeros(n, bool)
    kinds = {"v": np.zeros(n, bool), "a": np.zeros(n, bool), "j": np.zeros(n, bool), "v_neg": np.zeros(n, bool)}
    worst = {"v": 1.0, "a": 1.0, "j": 1.0, "v_neg": 0.0}
    infeasible = 0
    for i, (S, vs, ve) in enumerate(cases):
        try:
            p = schedule(S, vs, ve, TABLE1, TS, method)
        except InfeasibleSpan:
            infeasible += 1
            continue
        periods[i] = p.periods
        err[i] = abs(p.forward_end()[0] - S)      # the 7 phase polynomials integrated start to end
        reached[i] = p.v_end == ve or method == "naive"     # naive: cut short by design
        for key, value in p.violations.items():
            kinds[key][i] = True
            worst[key] = min(worst[key], value) if key == "v_neg" else max(worst[key], value)
    lb = np.ceil(T / TS - 1e-9)
    use = reach & reached & (periods >= 0)
    over = periods[use] - lb[use]
    rel = (periods[use] * TS - T[use]) / np.maximum(T[use], 1e-300)
    return {"n": n, "infeasible": infeasible, "err": err.max(), "kinds": {k: int(v.sum()) for k, v in kinds.items()},
            "any": int(np.logical_or.reduce(list(kinds.values())).sum()), "worst": worst,
            "over": over.mean() if over.size else math.nan, "over_min": over.min() if over.size else 0,
            "rel_mean": rel.mean() if rel.size else math.nan, "rel_max": rel.max() if rel.size else math.nan,
            "used": int(use.sum()), "reduced": int(((periods >= 0) & ~reached).sum())}


def ruckig_eval(cases: np.ndarray, T: np.ndarray, reach: np.ndarray) -> dict | None:
    try:
        from ruckig import DurationDiscretization, InputParameter, Result, Ruckig, Trajectory
    except ImportError:
        return None
    otg, traj, inp = Ruckig(1, TS), Trajectory(1), InputParameter(1)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [TABLE1.v_max], [TABLE1.a_max], [TABLE1.j_max]
    inp.duration_discretization = DurationDiscretization.Discrete
    n = len(cases)
    periods, off, neg, failed = np.full(n, -1), np.zeros(n), np.zeros(n, bool), 0
    passes = []
    for _ in range(5):
        t0, failed = time.process_time(), 0
        for i, (S, vs, ve) in enumerate(cases):
            inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [vs], [0.0]
            inp.target_position, inp.target_velocity, inp.target_acceleration = [S], [ve], [0.0]
            if otg.calculate(inp, traj) not in (Result.Working, Result.Finished):
                failed += 1
                continue
            periods[i] = round(traj.duration / TS)
        passes.append((time.process_time() - t0) / n * 1e6)
    elapsed = float(np.median(passes))
    for i, (S, vs, ve) in enumerate(cases):            # second pass: inspect phases (not timed)
        if periods[i] < 0:
            continue
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [vs], [0.0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [S], [ve], [0.0]
        otg.calculate(inp, traj)
        prof = traj.profiles[0][0]
        switch = np.cumsum([t for t in prof.t])[:-1]
        switch = switch[(switch > 1e-12) & (switch < traj.duration - 1e-12)]
        frac = np.abs(switch / TS - np.round(switch / TS))
        off[i] = frac.max() if frac.size else 0.0
        neg[i] = min(prof.v) < -1e-9 * TABLE1.v_max
    lb = np.ceil(T / TS - 1e-9)
    use = reach & (periods >= 0)
    return {"us": elapsed, "failed": failed, "over": (periods[use] - lb[use]).mean(),
            "over_min": (periods[use] - lb[use]).min(), "offgrid": int((off[periods >= 0] > 1e-6).sum()), "neg_reach": int((neg & reach).sum()),
            "off_mean": off[periods >= 0].mean(), "neg": int(neg.sum()), "count": int((periods >= 0).sum())}


def reference_12(n: int, seed: int) -> str:
    """REFERENCE §1.2 repeated: he2023 on vs, ve in [0, 100], S uniform in [0.5, 200] mm."""
    rng = np.random.default_rng(seed)
    cases = np.column_stack([rng.uniform(0.5, 200, n), rng.uniform(0, 100, n), rng.uniform(0, 100, n)])
    T, reach = continuous_reference(cases)
    rows = []
    for method in ("he2023", "exact"):
        r = evaluate(method, cases, T, reach)
        neg_jerk = 0
        if method == "he2023":
            for S, vs, ve in cases:
                p = schedule(S, vs, ve, TABLE1, TS, method)
                c = continuous_profile(S, vs, ve, TABLE1)
                neg_jerk += any(pj * cj < 0 for pj, cj in zip(p.phase_jerks, c.phase_jerks))
        k, w = r["kinds"], r["worst"]
        rows.append(f"| {method} | {r['any']} ({100 * r['any'] / n:.2f} %) | {neg_jerk if method == 'he2023' else '-'} "
                    f"| {k['j']} (worst {w['j']:.3g}x) | {k['a']} (worst {w['a']:.3g}x) "
                    f"| {k['v']} (worst +{100 * (w['v'] - 1):.3f} %) | {r['infeasible']} "
                    f"| {r['over']:.2f} | {100 * r['rel_mean']:.2f} % / {100 * r['rel_max']:.1f} % |")
    head = ("| method | cases breaking a limit | jerk sign flipped | over j_max | over a_max | over v_max "
            "| infeasible | periods over bound | time overhead mean / worst |\n|---|---|---|---|---|---|---|---|---|")
    return head + "\n" + "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=100_000, help="number of random spans (default 100000)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--ref-n", type=int, default=20_000, help="cases of the REFERENCE §1.2 repeat (0: skip)")
    args = ap.parse_args(argv)
    cases = make_cases(args.n, args.seed)
    T, reach = continuous_reference(cases)
    timing_cases = cases[: min(len(cases), 20_000)]
    print(f"{args.n} spans: vs, ve ~ U[0, 100] mm/s, S log-uniform [0.01, 500] mm, Table 1 limits, Ts = 1 ms; "
          f"continuous profile reaches ve in {int(reach.sum())}.\n")
    print("| method | max rounding error (mm) | cases breaking a limit | v > v_max | abs(a) > a_max "
          "| abs(j) > j_max | v < 0 | no integer solution | ve reduced | mean periods over bound (min) "
          "| time overhead mean / worst | us per call |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    timing = {}
    for method in METHODS:
        r = evaluate(method, cases, T, reach)
        us = timing[method] = time_method(method, timing_cases, repeats=5 if method == "exact" else 3)
        k = r["kinds"]
        print(f"| {method} | {r['err']:.3g} | {r['any']} | {k['v']} | {k['a']} | {k['j']} | {k['v_neg']} "
              f"| {r['infeasible']} | {'-' if method == 'naive' else r['reduced']} | {r['over']:.3f} ({r['over_min']:.0f}) "
              f"| {100 * r['rel_mean']:.3f} % / {100 * r['rel_max']:.1f} % | {us:.1f} |")
    rk = ruckig_eval(cases, T, reach)
    if rk is not None:
        print(f"| ruckig (Discrete) | 0 (continuous phases) | {rk['neg']} | - | - | - | {rk['neg']} ({rk['neg_reach']}) "
              f"| {rk['failed']} failed | - | {rk['over']:.3f} ({rk['over_min']:.0f}) | - | {rk['us']:.1f} |")
        print(f"\nRuckig: jerk switching times off the period grid (> 1e-6 Ts) in {rk['offgrid']} of {rk['count']} "
              f"spans (mean offset {rk['off_mean']:.3f} Ts): its phases do not last whole periods, so the "
              f"per-period jerk/acceleration sequence is not its profile. v < 0: Ruckig runs backwards (in "
              f"brackets: spans whose continuous S-curve reaches ve); its phase velocities are checked only.")
    else:
        print("\n(ruckig not installed: pip install '.[bench]')")
    exact_us = timing["exact"]
    ref = "" if rk is None else f"; Ruckig {1e6 / rk['us']:,.0f}/s, exact/Ruckig time ratio {exact_us / rk['us']:.1f}"
    print(f"\nexact: {1e6 / exact_us:,.0f} schedules/s on one core (CPU time, median of 5 passes over "
          f"{len(timing_cases)} spans{ref}).")
    if args.ref_n:
        print(f"\nREFERENCE §1.2 repeated ({args.ref_n} spans, vs, ve ~ U[0, 100], S ~ U[0.5, 200] mm):\n")
        print(reference_12(args.ref_n, args.seed + 1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
