"""Look-ahead: break-point velocities and the profiles of a window of spans (the paper's §4, Algorithm 1; see docs/design.md).

For a window of spans (break points b_0 .. b_m, b_0 = the committed start with its actual velocity):

1. Bidirectional scan of the look-ahead feedrate with reachability that matches the integer-period
   scheduler: backward from b_m (v = 0), v_{i-1} = min(limit_{i-1}, reach), where reach is the end
   velocity of the acceleration v_i -> limit_{i-1} the scheduler finds on span i (one call; its profile,
   reversed, is span i's deceleration when the forward pass arrives at exactly v_{i-1}, so a span is
   scheduled about once). The forward pass below carries the actual end velocities, so both directions
   are honoured.
2. Algorithm 1, forward scheduling with backtracking correction: span i is scheduled from the actual end
   velocity of span i-1 (v'_e, which a pure ACC/DEC reduction may leave below the look-ahead value) to
   the look-ahead value v_i. A deceleration (to rest in particular: the window's last span) is scheduled
   backwards, as an acceleration from v_i, and time-reversed; it is used when it meets the forward
   velocity exactly (equal velocity, zero acceleration at the split point).
3. In-span curvature check: on spans with NURBS pieces the profile is compared at every period with the
   curvature-limited velocity (cnc.spans.curvature_velocity) along the span; where it is exceeded the
   span is split at the worst point with that point's limit as a new break point, and the window is
   planned again. Near a span end (within CAP_PERIODS periods) a piece of that length at the end is cut
   off and capped at the lowest curvature-limited velocity on it instead: a split there would leave a
   piece too short for an integer-period profile.
4. Repairs when no integer-period profile exists (``InfeasibleSpan``, e.g. a span lasting under one
   period): merge the span with its successor (the break's limit caps the merged span, which takes only
   the first CAP_PERIODS periods of a long successor: the cost of a repair stays local), else lower the
   velocity at its start break point (backtracking), else keep the profile the previous window planned
   for it.

Bounded window: the look-ahead holds at most ``WINDOW_SPANS`` spans. The window's last break point is
planned as a stop (v = 0), so every committed plan can always come to rest inside the window: safety never
depends on spans not yet read. Only spans that end at least the braking distance from v_max
(``stop_distance``) before the window's end are committed (at least one); the rest are planned again
with the next spans. Memory is O(WINDOW_SPANS * MAX_PIECES), independent of program length.
Units: mm, s, mm/s, mm/s^2, mm/s^3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Iterator

import numpy as np

from cnc.geometry.frenet import row_norms
from cnc.config import Machine
from cnc.plan import InfeasibleSpan, Limits, Profile, schedule
from cnc.plan.continuous import ramp_distance
from cnc.spans import CAP_PERIODS, Hold, Span
from cnc.spans.limits import Budget, axis_excess, curvature_velocity

WINDOW_SPANS = 256          # spans held by the look-ahead at most
MIN_WINDOW_SPANS = 8        # plan once the window holds this many spans and ...
WINDOW_KEEPS = 8            # ... this many keep distances (the part after the last keep distance is planned
#   again with the next window, so 8 keep distances re-plan about an eighth of the window)
MAX_REPAIRS = 400           # repairs (merge / backtrack / split) per window before giving up
V_MATCH = 1e-11             # mm/s, velocities this close meet at a split point (jerk error < 1e-5 mm/s^3)
REL = 1e-9                  # relative tolerance of limit comparisons
TURN_SLACK = 1.1            # slack of the per-period tangent-turn check (kinks inside NURBS)
KINK_SHARE = 0.5            # share of the axis jerk a kink between two samples may take (below)
V_FLOOR = 1e-3              # mm/s, lowest span v_max the curvature check sets
SPLIT_NEAR_FACTOR = 1.25    # the capped piece reaches this many times the violation's distance from its end
# The integer-period reach (one 0.2-0.5 ms scheduler call) is skipped where the continuous reach (4 us)
# is at least REACH_FACTOR * limit + REACH_MARGIN: on random spans (default limits, S 0.01-30 mm,
# v 0.1-100 mm/s) the integer reach falls short of the continuous one by at most 21 % below 5 mm/s and
# 10 % above, so it still exceeds the limit there. A miss would cost one repair, never safety.
# `exact` plans with a_max (1 - 1e-7) and J_max (1 - 1e-5): the report's finite differences of the float64
# s array carry round-off up to 4 ulp(s)/Ts^2 and 8 ulp(s)/Ts^3 (1.5e-8 relative jerk at s = 500 mm,
# 4e-6 at s = 1e5 mm); with the margin they stay <= the machine's limits. Cost: 5e-6 relative time.
PLAN_MARGIN_A = 1e-7
PLAN_MARGIN_J = 1e-5
REACH_FACTOR = 1.3
REACH_MARGIN = 1.0          # mm/s
# Scheduler results by value: keyed by every argument of ``schedule`` (length, v_start, v_end, the Limits
# with v_max, a_max and j_max, the period and the method), so they are shared across re-planned windows,
# repaired spans and the reach confirmations. Bounded: cleared when full (a cache, results never depend on it).
RAW_MEMO_SIZE = 65536
CHECK_ROWS = 65536           # periods of one curvature-check block (bounded memory)


class PlanError(RuntimeError):
    """The look-ahead found no admissible plan (a bug or an impossible machine configuration)."""


@dataclass(frozen=True)
class Planned:
    """A committed span and its profile."""

    span: Span
    profile: Profile


def break_limit(before: Span, after: Span) -> float:
    """Velocity limit (mm/s) at the break point between two spans: the junction's and both spans' v_max."""
    return min(before.end_limit, before.v_max, after.v_max)


def stop_distance(v: float, a: float, j: float) -> float:
    """Braking distance (mm) of a continuous jerk-limited stop from v (mm/s) with a, j limits."""
    if v <= 0:
        return 0.0
    t = v / a + a / j if v >= a * a / j else 2.0 * math.sqrt(v / j)
    return 0.5 * v * t


class Lookahead:
    """Plans a stream of spans and holds into committed ``Planned`` profiles (see the module docstring)."""

    def __init__(self, machine: Machine, method: str = "exact") -> None:
        m = machine.motion
        self.machine, self.method, self.period = machine, method, m.period_s
        # `exact` gets every safety measure; the other methods reproduce the paper's pipeline as printed
        # (bidirectional scan + Algorithm 1 only): no in-span curvature check, their profiles taken as
        # they come (du2015/naive: the end velocity they reach is carried, capped at the next v_max).
        self.safe = method == "exact"
        self.budget = Budget.of(machine)
        # (a_max, j_max) of spans of lines only and of spans with curved pieces (cnc.spans.limits.Budget)
        fa, fj = (1.0 - PLAN_MARGIN_A, 1.0 - PLAN_MARGIN_J) if self.safe else (1.0, 1.0)
        self.margin = fa, fj
        self.a_max, self.j_max = (x * f for x, f in zip(self.budget.tangential(False), self.margin))
        # plan margin: the finite-difference figures stay <= the limits (see PLAN_MARGIN_*); the keep distance
        # is the braking distance with the curved spans' default bounds (a span with a smaller share is slow)
        curved = (x * f for x, f in zip(self.budget.tangential(True), self.margin))
        self.keep = 1.25 * stop_distance(max(m.max_feed_mm_s, m.rapid_feed_mm_s), *curved) + 1e-3
        self.repairs = 0          # statistics: repairs made over the whole program
        self.splits = 0           # spans split by the in-span curvature check
        self.schedules = 0        # scheduler calls
        # memo of reach / schedule results for the spans in the window (keys hold the Span itself)
        self._reach_memo: dict[tuple[Span, float, float], float] = {}
        self._back: dict[tuple[Span, float, float], Profile] = {}    # the scan's decelerations (see _reach)
        self._sched_memo: dict[tuple[Span, float, float], Profile | None] = {}
        # in-span check results by (span, id(profile)): a window planned again checks only new profiles
        self._checked: dict[tuple[Span, int], tuple[Profile, tuple[float, float] | None]] = {}
        self._raw_memo: dict[tuple[float, float, float, Limits, float, str], Profile | tuple] = {}
        # Limits by span v_max, curved and share (immutable, shared)
        self._limits: dict[tuple[float, bool, tuple[float, float] | None], Limits] = {}

    # -- helpers ---------------------------------------------------------------------------------------
    def limits(self, span: Span) -> Limits:
        """The scheduler's bounds for ``span``: its v_max, the tangential a and j of its kind and share
        (``Span.tangential``), with the plan margin."""
        key = (span.v_max, not span.lines_only, span.share, span.rotary)
        lim = self._limits.get(key)
        if lim is None:
            if len(self._limits) >= RAW_MEMO_SIZE:
                self._limits.clear()
            a, j = (x * f for x, f in zip(span.tangential(self.budget), self.margin))
            lim = self._limits[key] = Limits(v_max=span.v_max, a_max=a, j_max=j)
        return lim

    def _raw(self, length: float, vs: float, ve: float, lim: Limits, period: float,
             method: str | None = None) -> Profile:
        """``cnc.plan.schedule`` memoized by value (raises its ValueError / InfeasibleSpan again)."""
        if (vs == 0.0 and math.copysign(1.0, vs) < 0.0) or (ve == 0.0 and math.copysign(1.0, ve) < 0.0):
            return schedule(length, vs, ve, lim, period, method=method or self.method)   # keep -0.0 exact
        method = method or self.method
        key = (length, vs, ve, lim, period, method)
        hit = self._raw_memo.get(key)
        if hit is None:
            if len(self._raw_memo) >= RAW_MEMO_SIZE:
                self._raw_memo.clear()
            try:
                hit = schedule(length, vs, ve, lim, period, method=method)
            except ValueError as e:
                hit = (type(e), e.args)          # kept without its traceback; raised afresh on a hit
            self._raw_memo[key] = hit
        if type(hit) is tuple:
            raise hit[0](*hit[1])
        return hit

    def _schedule(self, span: Span, vs: float, ve: float) -> Profile | None:
        """Profile from vs (exactly) to at most ve, or None (memoized per window)."""
        key = (span, vs, ve)
        if key not in self._sched_memo:
            self._sched_memo[key] = self._schedule_new(span, vs, ve)
        return self._sched_memo[key]

    def _schedule_new(self, span: Span, vs: float, ve: float) -> Profile | None:
        """Profile from vs (exactly) to at most ve, or None. Decelerations are tried backwards first."""
        lim, S = self.limits(span), span.length
        ve = min(ve, span.v_max)
        if not self.safe:
            return self._schedule_baseline(span, vs, ve)
        tries = ("back", "fwd") if ve < vs or ve == 0.0 else ("fwd", "back")
        for how in tries:
            self.schedules += 1
            try:
                if how == "fwd":
                    p = self._raw(S, vs, ve, lim, self.period)
                    if p.periods >= 1 and abs(p.v_start - vs) <= V_MATCH and p.v_end <= ve + V_MATCH:
                        return p
                else:
                    p = self._back.get((span, ve, vs)) or self._raw(S, ve, vs, lim, self.period)
                    if p.periods >= 1 and abs(p.v_end - vs) <= V_MATCH and abs(p.v_start - ve) <= V_MATCH:
                        return p.reversed()
            except InfeasibleSpan:
                continue
            except ValueError:
                continue
        return None

    def _schedule_baseline(self, span: Span, vs: float, ve: float) -> Profile | None:
        """The paper's pipeline for he2023/du2015/naive: forward, the final deceleration to rest backwards."""
        lim, S = self.limits(span), span.length
        vs = min(vs, span.v_max)
        self.schedules += 1
        try:
            if ve == 0.0 and vs > 0.0:
                p = schedule(S, 0.0, vs, lim, self.period, method=self.method)
                if abs(p.v_end - vs) <= 1e-9 * max(vs, 1.0):
                    return p.reversed()
            return schedule(S, vs, ve, lim, self.period, method=self.method)
        except ValueError:
            return None

    def _raw_exact(self, length, vs, ve, lim, period, method="exact") -> Profile:
        if self.method == "exact":
            return self._raw(length, vs, ve, lim, period)
        return schedule(length, vs, ve, lim, period, method=method)

    def _reach(self, span: Span, v_from: float, target: float) -> float:
        """Highest start velocity <= target (mm/s) from which ``span`` decelerates to v_from: the v_end of the
        acceleration v_from -> target scheduled on the span (the scan's backward direction).

        One scheduler call: its profile, reversed, is the span's deceleration when the forward pass arrives
        at exactly that velocity (kept in ``_back``), so the forward pass schedules no second time."""
        key = (span, v_from, target)
        if key not in self._reach_memo:
            self._reach_memo[key] = self._reach_new(span, v_from, target)
        return self._reach_memo[key]

    def _reach_new(self, span: Span, v_from: float, target: float) -> float:
        self.schedules += 1
        vf = min(v_from, span.v_max)
        try:
            p = self._raw_exact(span.length, vf, min(target, span.v_max), self.limits(span), self.period)
        except InfeasibleSpan:
            # no whole-period profile from vf fits the span (too short to change velocity at all): not a
            # reason to stop there; the forward pass finds no profile into it either and merges it
            return min(vf, target)
        except ValueError:
            return 0.0
        if p.periods < 1 or abs(p.v_start - vf) > V_MATCH:
            return 0.0
        self._back[(span, vf, p.v_end)] = p
        return p.v_end

    def _curvature_violation(self, span: Span, p: Profile) -> tuple[float, float] | None:
        """(s, limit) of the worst point where the profile exceeds the curvature limit, or None.

        Two checks per period: the curvature-limited velocity at s_k, and the turn of the tangent between
        consecutive setpoints against the junction model (v_k |t_{k+1} - t_k| <= A_n Ts, with 10 %
        slack so smooth curves, already bounded by the normal-acceleration limit, never trip it): the
        second one catches kinks inside a NURBS (a zero derivative), where the curvature is singular at a
        single point between samples. The periods are checked ``CHECK_ROWS`` at a time (consecutive
        blocks share a sample, so every pair of neighbours is seen): memory stays bounded on a span of
        millions of periods (a slow feed), and the worst ratio is the same as over the whole span."""
        if not span.curved or not self.safe:
            return None
        worst = (1.0 + REL, None)
        for k0 in range(0, max(p.periods, 1), CHECK_ROWS):
            k = np.arange(k0, min(k0 + CHECK_ROWS, p.periods) + 1)
            ratio, found = self._curvature_block(span, *p.sample(k))
            if ratio > worst[0]:
                worst = (ratio, found)
        return worst[1]

    def _curvature_block(self, span: Span, s, v, a, j) -> tuple[float, tuple[float, float]]:
        """The worst ratio of velocity to its curvature/turn limit over consecutive samples, and (s, limit)
        there (``_curvature_violation``)."""
        motion = self.machine.motion
        with np.errstate(divide="ignore", invalid="ignore"):
            frame = span.frenet(s)
            k = np.sqrt(np.einsum("ij,ij->i", frame[1], frame[1]))
            vc = curvature_velocity(k, motion)
            # the axes: the profile's own motion, exactly; where it breaks a limit, the bounds' velocity limit
            # there (below v, the bounds being sufficient) is the split's cap
            over = np.flatnonzero(~(axis_excess(*frame, v, a, j, self.budget) <= 1.0) & (v > 0))
            if over.size:
                vc[over] = np.minimum(vc[over], span.velocity_limit(s[over], self.budget))
            tan = frame[0]
            turn = row_norms(np.diff(tan, axis=0))
            vt = np.where(turn > 0, TURN_SLACK * motion.normal_acceleration_mm_s2 * motion.period_s / turn,
                          np.inf)
            # a kink between samples (the tangent turns more than twice the curvature there explains, e.g. a
            # cusp where the NURBS reverses): the velocity vector turns by v |dt| there, an axis jerk of
            # v |dt| / Ts^2, so v <= KINK_SHARE J Ts^2 / |dt|
            bound = 2.0 * np.maximum(k[:-1], k[1:]) * np.diff(s) + 1e-9
            kink = turn > bound                        # (an undefined tangent: the curvature check)
            if kink.any():
                vk = KINK_SHARE * self.budget.j_min * motion.period_s ** 2 / turn
                vt = np.where(kink, np.minimum(vt, vk * TURN_SLACK), vt)
            vt = np.where(np.isnan(vt), 0.0, vt)
            vlim = vc.copy()
            vlim[:-1] = np.minimum(vlim[:-1], vt)
            vlim[1:] = np.minimum(vlim[1:], vt)
            ratio = np.where(v > 0, v / vlim, 0.0)
        i = int(np.argmax(ratio))
        return float(ratio[i]), (float(s[i]), float(min(vc[i], vlim[i] / TURN_SLACK if vlim[i] < vc[i] else vc[i])))

    # -- one window --------------------------------------------------------------------------------------
    def plan_window(self, spans: list[Span], v0: float, old: dict[int, Profile]) -> tuple[list[Span], list[Profile]]:
        """Profiles for ``spans`` from the committed velocity v0 to rest at the window's end."""
        spans = list(spans)
        caps: dict[int, float] = {}
        lim = self._break_limits(spans, v0, caps)
        for _ in range(MAX_REPAIRS):
            v = self._scan(spans, lim)
            out, fail = self._forward(spans, v, v0, old)
            if fail is None:
                return spans, out
            kind, i, data = fail
            self.repairs += 1
            if kind == "split":
                self._split_repair(spans, i, *data)
            elif kind == "merge":
                spans[i:i + 2] = self._merge_repair(spans[i], spans[i + 1])
            elif kind == "lower":
                caps[id(spans[i])] = 0.0 if min(lim[i], data) < 1e-3 else 0.5 * min(lim[i], data)
            lim = self._break_limits(spans, v0, caps)
        raise PlanError(f"no admissible plan near source line {spans[0].line} after {MAX_REPAIRS} repairs")

    def _split_repair(self, spans: list[Span], i: int, s_at: float, vlim: float) -> None:
        """Repair a curvature violation at s_at (mm) of spans[i], where the limit is vlim (mm/s).

        Far from the span's ends: split there with vlim as the new break point's limit. Within
        ``CAP_PERIODS`` periods (at vlim) of an end, such a split would leave a piece too short for an
        integer-period profile (whose merge repair then capped the whole span at vlim): a piece of
        max(CAP_PERIODS periods, SPLIT_NEAR_FACTOR x the distance) at the near end is cut off instead and
        only it is capped, at the lowest curvature-limited velocity on it (so the check cannot trip on it
        again). A span shorter than 3 such pieces is split at s_at as before (lowered, at an end).
        """
        sp = spans[i]
        length = sp.length
        edge = CAP_PERIODS * self.period * max(vlim, V_FLOOR)
        near = min(s_at, length - s_at)
        if near >= edge:
            spans[i:i + 1] = list(sp.split(s_at, vlim))
            self.splits += 1
            return
        if length < 3.0 * edge:                        # a short span: split it (or lower it at an end)
            a, b = sp.split(s_at, vlim)
            if a.length > 0 and b.length > 0:
                spans[i:i + 1] = [a, b]
                self.splits += 1
                return
            cap = max(min(sp.v_max, vlim), V_FLOOR)
            spans[i] = sp.capped(cap, min(sp.end_limit, vlim) if b.length <= 0 else sp.end_limit)
            return
        at_start = s_at < length - s_at
        cut = max(SPLIT_NEAR_FACTOR * near, edge)
        s_cut = cut if at_start else length - cut
        lo, hi = (0.0, s_cut) if at_start else (s_cut, length)
        cap = max(min(sp.v_max, vlim, self._lowest_curvature_velocity(sp, lo, hi)), V_FLOOR)
        a, b = sp.split(s_cut, sp.limit_at(s_cut, self.budget))
        if at_start:
            a = a.capped(cap, min(a.end_limit, cap))
        else:
            b = b.capped(cap, min(b.end_limit, cap))
        spans[i:i + 1] = [a, b]
        self.splits += 1

    def _merge_repair(self, short: Span, nxt: Span) -> list[Span]:
        """``short`` (no integer-period profile) merged with its successor ``nxt``.

        The removed break point's limit caps the merged span; so that the cap stays local, a long successor
        gives only its first max(short's length, CAP_PERIODS periods at the cap) to it (``Span.merged_near``;
        a merge that fails again takes twice as much).
        """
        cap = min(short.v_max, nxt.v_max, short.end_limit)
        keep = max(short.length, CAP_PERIODS * self.period * cap)
        parts = short.merged_near(nxt, math.inf, keep, self.budget)
        self.splits += len(parts) - 1
        return parts

    def _lowest_curvature_velocity(self, span: Span, lo: float, hi: float) -> float:
        """Lowest curvature-limited velocity (mm/s) on [lo, hi] mm of a span, sampled every 1/16 mm."""
        n = max(2, int(math.ceil((hi - lo) * 16.0)) + 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            vc = span.velocity_limit(np.linspace(lo, hi, n), self.budget)
        return float(np.min(vc))

    @staticmethod
    def _break_limits(spans: list[Span], v0: float, caps: dict[int, float]) -> list[float]:
        """lim[0] = v0 (committed), lim[i] = limit at the start of spans[i], lim[m] = 0 (planned stop)."""
        lim = [v0]
        for i, sp in enumerate(spans):
            if i + 1 < len(spans):
                nxt = spans[i + 1]
                lim.append(min(break_limit(sp, nxt), caps.get(id(nxt), math.inf)))
        lim.append(0.0)
        return lim

    def _scan(self, spans: list[Span], lim: list[float]) -> list[float]:
        """Backward scan: look-ahead velocities at the break points (v[0] is the committed start)."""
        m = len(spans)
        v = list(lim)
        v[m] = 0.0
        for i in range(m - 1, 0, -1):
            # reach(S, v) >= v except for spans too short to hold v: the forward pass repairs those
            if lim[i] <= v[i + 1] or self._reaches_continuous(spans[i], v[i + 1], REACH_FACTOR * lim[i] + REACH_MARGIN):
                v[i] = lim[i]
            else:
                v[i] = min(lim[i], self._reach(spans[i], v[i + 1], lim[i]))
        return v

    def _reaches_continuous(self, span: Span, v_from: float, x: float) -> bool:
        """True when the continuous minimum-time ramp from v_from reaches x (mm/s) within the span:
        x <= v_max and (x <= v_from or ramp_distance(v_from, x) <= length): the ramp distance rises with
        the end velocity, so this is "x <= the continuous reach" without solving for the reach."""
        vf = min(v_from, span.v_max)
        return x <= span.v_max and (x <= vf or ramp_distance(vf, x, self.limits(span)) <= span.length)

    def _forward(self, spans, v, v0, old):
        """Algorithm 1, forward part. Returns (profiles, None) or (partial, (kind, index, data))."""
        out: list[Profile] = []
        vs = v0
        for i, span in enumerate(spans):
            ve = v[i + 1]               # forward reachability: the scheduler lowers ve itself (pure ACC)
            p = self._schedule(span, vs, ve)
            if p is None and ve > 0 and vs == 0.0:
                p = self._schedule(span, 0.0, 0.0)     # rest to rest exists for every length > 0
            if p is None:
                if i == 0:
                    q = old.get(id(span))
                    if q is not None and abs(q.v_start - vs) <= V_MATCH:
                        out.append(q)
                        vs = q.v_end
                        continue
                    if i + 1 < len(spans) and spans[i].end_limit > 0 \
                            and min(span.v_max, spans[i + 1].v_max, span.end_limit) >= vs:
                        return out, ("merge", i, None)
                    raise PlanError(f"no admissible profile for the span at source line {span.line} "
                                    f"(length {span.length:.6g} mm, from {vs:.6g} mm/s)")
                if i + 1 < len(spans) and span.end_limit > 0 \
                        and min(span.v_max, spans[i + 1].v_max, span.end_limit) >= vs:
                    return out, ("merge", i, None)
                return out, ("lower", i, vs)
            hit = self._checked.get((span, id(p)))
            if hit is None or hit[0] is not p:
                hit = self._checked[(span, id(p))] = (p, self._curvature_violation(span, p))
            bad = hit[1]
            if bad is not None:
                return out, ("split", i, bad)
            out.append(p)
            vs = p.v_end
        return out, None

    # -- the stream ----------------------------------------------------------------------------------------
    def _commit_count(self, spans: list[Span]) -> int:
        tail, n = 0.0, len(spans)
        for i in range(len(spans) - 1, -1, -1):
            if tail >= self.keep:
                return i + 1
            tail += spans[i].length
        return max(1, n // 2) if n >= WINDOW_SPANS else 0

    def _forget(self, window: list[Span]) -> None:
        """Drop memo entries of spans no longer in the window."""
        live = set(map(id, window))
        self._reach_memo = {k: v for k, v in self._reach_memo.items() if id(k[0]) in live}
        self._sched_memo = {k: v for k, v in self._sched_memo.items() if id(k[0]) in live}
        self._back = {k: v for k, v in self._back.items() if id(k[0]) in live}
        self._checked = {k: v for k, v in self._checked.items() if id(k[0]) in live}

    def _full(self, spans: list[Span], length: float) -> bool:
        return len(spans) >= WINDOW_SPANS or (len(spans) >= MIN_WINDOW_SPANS
                                              and length >= WINDOW_KEEPS * self.keep)

    def run(self, stream: Iterable[Span | Hold]) -> Iterator[Planned | Hold]:
        """Committed profiles and holds, in program order; the stream starts and ends at rest."""
        it = iter(stream)
        window: list[Span] = []
        length, v0 = 0.0, 0.0
        old: dict[int, Profile] = {}
        while True:
            stop: Hold | str | None = None
            while not self._full(window, length):
                x = next(it, None)
                if x is None:
                    stop = "end"
                    break
                if isinstance(x, Hold):
                    stop = x
                    break
                window.append(x)
                length += x.length
            if window:
                window, profiles = self.plan_window(window, v0, old)
                n = len(window) if stop is not None else self._commit_count(window)
                if n == 0:
                    n = 1
                for sp, pr in zip(window[:n], profiles[:n]):
                    yield Planned(sp, pr)
                v0 = profiles[n - 1].v_end
                old = {id(sp): pr for sp, pr in zip(window[n:], profiles[n:])}
                window = window[n:]
                self._forget(window)
                length = float(sum(sp.length for sp in window))
            if stop == "end" and not window:
                return
            if isinstance(stop, Hold):
                if window:      # cannot happen: a stop commits the whole window
                    raise PlanError("internal: window not empty at a stop")
                yield stop
                v0 = 0.0


def plan(stream: Iterable[Span | Hold], machine: Machine, method: str = "exact") -> Iterator[Planned | Hold]:
    """Committed ``Planned`` profiles and ``Hold`` s for a stream of spans (see ``Lookahead``)."""
    return Lookahead(machine, method).run(stream)
