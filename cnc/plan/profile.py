"""Profile: one scheduled span as plain data, with an exact vectorized sampler and a limit check.

A profile is the 7-phase S-curve of He et al. 2023 (Eqs. 1-3). Phase i lasts ``durations[i]`` seconds and
has the constant jerk ``phase_jerks[i]`` (mm/s^3); with the paper's signs (Eqs. 7-8) these are

    (+J1, 0, -J1, 0, -J2, 0, +J2)

so the acceleration part (phases 1-3) takes the velocity from v_start to v_peak and the deceleration part
(phases 5-7) from v_peak to v_end; a negative J1 or J2 means that part runs the other way.

For the integer-period methods every duration is ``counts[i] * period`` and the sampler locates phases by
integer arithmetic, so phase boundaries sit exactly on the period grid. Each sample is a closed-form cubic
of its phase, never an accumulation of increments: phases 1-4 are evaluated forward from the start state
(0, v_start, a_start), phases 5-7 backward from the end state (length, v_end, a_end), and the first and
last samples are those states, so both ends are exact (s = length and v = v_end at the last period, to
the bit); the float noise (~1e-15) sits in the middle of the profile.
Units: s mm, v mm/s, a mm/s^2, j mm/s^3, t s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Sequence

import numpy as np

from .limits import LIMIT_RTOL, Limits

PHASES = 7
ANCHOR_END = 4      # phases with index >= 4 (phases 5-7) are evaluated backward from the end state


def paper_phase_jerks(j1: float, j2: float) -> tuple[float, ...]:
    """Per-phase jerks (mm/s^3) of the paper's 7-phase profile with recalculated jerks J1, J2 (Eqs. 7-8)."""
    return (j1, 0.0, -j1, 0.0, -j2, 0.0, j2)


@dataclass(frozen=True)
class Profile:
    """One span's feedrate profile. Build with :meth:`on_grid` (integer-period methods) or directly."""

    counts: tuple[int, ...]          # periods of phases 1..7 (n3 == n1, n5 == n7 for the paper's shape)
    durations: tuple[float, ...]     # s, phase durations; == counts * period for integer-period methods
    phase_jerks: tuple[float, ...]   # mm/s^3, constant jerk of each phase
    v_start: float                   # mm/s
    v_peak: float                    # mm/s, cruise/junction velocity v3 = v4
    v_end: float                     # mm/s, velocity actually reached (may be below the request)
    length: float                    # mm, displacement actually scheduled
    period: float                    # s, interpolation period Ts
    limits: Limits
    method: str
    requested_length: float          # mm, the span length asked for (length - requested_length = rounding error)
    requested_v_end: float           # mm/s
    a_start: float = 0.0             # mm/s^2 (non-zero only for a reversed, truncated `naive` profile)
    grid: bool = field(default=True) # True: phase boundaries on the period grid (durations == counts*period)
    a_end: float = 0.0               # mm/s^2 (non-zero only for a truncated `naive` profile)

    # ---- construction -------------------------------------------------------------------------------
    @classmethod
    def on_grid(cls, counts, j1: float, j2: float, v_start: float, v_peak: float, v_end: float,
                length: float, period: float, limits: Limits, method: str,
                requested_length: float, requested_v_end: float) -> "Profile":
        """Integer-period profile from counts n1..n7 and the paper's jerks (J1, J2)."""
        counts = tuple(map(int, counts))
        self = object.__new__(cls)          # the dataclass __init__'s fields, set without its per-field cost
        self.__dict__.update(
            counts=counts, durations=tuple([n * period for n in counts]), phase_jerks=paper_phase_jerks(j1, j2),
            v_start=float(v_start), v_peak=float(v_peak), v_end=float(v_end), length=float(length),
            period=float(period), limits=limits, method=method, requested_length=float(requested_length),
            requested_v_end=float(requested_v_end), a_start=0.0, grid=True, a_end=0.0, periods=sum(counts))
        return self

    # ---- derived data -------------------------------------------------------------------------------
    @property
    def jerks(self) -> tuple[float, float]:
        """(J1, J2) with the paper's signs: phase 1 has jerk +J1, phase 7 has jerk +J2 (mm/s^3)."""
        return (self.phase_jerks[0], self.phase_jerks[6])

    @cached_property
    def periods(self) -> int:
        """Number of interpolation periods (sum of counts; kept once computed: the pipeline asks often)."""
        return int(sum(self.counts))

    @property
    def duration(self) -> float:
        """Duration in s (= periods * period)."""
        return self.periods * self.period

    @property
    def rounding_error(self) -> float:
        """mm, displacement scheduled minus displacement requested (0 for `exact` and `he2023`)."""
        return self.length - self.requested_length

    def forward_end(self) -> tuple[float, float, float]:
        """(s, v, a) at t = duration integrated forward from the start state through all 7 phases
        (Eqs. 1-3); used to define the end state of the methods that do not fix it (du2015, naive)."""
        s, v, a = 0.0, self.v_start, self.a_start
        for T, j in zip(self.durations, self.phase_jerks):
            s, v, a = s + T * (v + T * (a / 2.0 + T * j / 6.0)), v + T * (a + T * j / 2.0), a + T * j
        return s, v, a

    @cached_property
    def phase_states(self) -> tuple[np.ndarray, np.ndarray]:
        """(start, end): (s, v, a) at the start and at the end of each phase, arrays of shape (7, 3).

        Phases 1-4 forward from (0, v_start, a_start), phases 5-7 backward from (length, v_end, a_end)."""
        start, end = np.empty((PHASES, 3)), np.empty((PHASES, 3))
        s, v, a = 0.0, self.v_start, self.a_start
        for i in range(ANCHOR_END):
            T, j = self.durations[i], self.phase_jerks[i]
            start[i] = s, v, a
            s, v, a = s + T * (v + T * (a / 2.0 + T * j / 6.0)), v + T * (a + T * j / 2.0), a + T * j
            end[i] = s, v, a
        s, v, a = self.length, self.v_end, self.a_end
        for i in range(PHASES - 1, ANCHOR_END - 1, -1):
            T, j = self.durations[i], self.phase_jerks[i]
            end[i] = s, v, a
            s, v, a = s - T * (v - T * (a / 2.0 - T * j / 6.0)), v - T * (a - T * j / 2.0), a - T * j
            start[i] = s, v, a
        return start, end

    # ---- sampling -----------------------------------------------------------------------------------
    def sample(self, k=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Exact (s, v, a, j) at t = k*period; k=None gives k = 0..periods. k: int array in [0, periods].

        Each sample is the closed-form cubic of its phase in x, the signed time from the phase's anchor
        (its start for phases 1-4, its end for phases 5-7, as ``phase_states``): s0 + x (v0 + x (a0/2 +
        x j/6)) with x <= 0 backward, which is v1 - sig (a1 - sig j/2) etc. with sig = -x to the bit
        (negation is exact), so both directions are one expression."""
        if k is None:
            k = np.arange(self.periods + 1)
        else:
            k = np.asarray(k)
            if k.size and (k.min() < 0 or k.max() > self.periods):
                raise ValueError(f"sample index outside [0, {self.periods}]")
            if k.ndim != 1:                                   # any shape: computed flat, returned as k
                s, v, a, j = self.sample(k.reshape(-1))
                return s.reshape(k.shape), v.reshape(k.shape), a.reshape(k.shape), \
                    j.reshape(k.shape) if k.ndim else j[0]
        start, end = self.phase_states
        if self.grid:
            counts = np.asarray(self.counts)
            ends = np.cumsum(counts)
            idx = np.minimum(ends.searchsorted(k, side="right"), PHASES - 1)
            anchor = np.concatenate((ends[:ANCHOR_END] - counts[:ANCHOR_END], ends[ANCHOR_END:]))
            x = (k - anchor[idx]) * self.period                       # integer offset * Ts
        else:
            t = k * self.period
            dur = np.asarray(self.durations)
            ends = np.cumsum(dur)
            idx = np.minimum(np.searchsorted(ends, t, side="right"), PHASES - 1)
            x = t - (ends - dur)[idx]                                   # time into the phase
            back = idx >= ANCHOR_END
            x[back] -= dur[idx[back]]                                   # minus the time left in it
        j = np.asarray(self.phase_jerks)[idx]
        c = np.concatenate((start[:ANCHOR_END], end[ANCHOR_END:]))[idx]
        s0, v0, a0 = c[:, 0], c[:, 1], c[:, 2]
        xj = x * j
        a = a0 + xj
        v = v0 + x * (a0 + xj / 2.0)
        s = s0 + x * (v0 + x * (a0 / 2.0 + xj / 6.0))
        last, first = k == self.periods, k == 0              # the known end states, to the bit
        s[last], v[last], a[last] = self.length, self.v_end, self.a_end
        s[first], v[first], a[first] = 0.0, self.v_start, self.a_start
        return s, v, a, j

    def s_at(self, k) -> np.ndarray:
        """Path length s (mm) at t = k*period: ``sample(k)[0]`` for a k array in [0, periods], computed
        alone (``s_grid`` for a grid profile)."""
        k = np.asarray(k)
        if not self.grid:
            return self.sample(k)[0]
        if k.size and (k.min() < 0 or k.max() > self.periods):
            raise ValueError(f"sample index outside [0, {self.periods}]")
        return s_grid([self], np.zeros(k.shape, dtype=np.int64), k)

    # ---- limit check on the piecewise polynomials ---------------------------------------------------
    def extremes(self) -> dict[str, float]:
        """Worst values over all t of the piecewise polynomials, incl. interior velocity extrema:
        max v, min v (mm/s), max |a| (mm/s^2), max |j| (mm/s^3)."""
        start, end = self.phase_states
        v_hi = v_lo = self.v_start
        a_abs = abs(self.a_start)
        j_abs = 0.0
        for i, (T, j) in enumerate(zip(self.durations, self.phase_jerks)):
            if T <= 0.0:
                continue
            (_, v0, a0), (_, v1, a1) = start[i], end[i]
            cand = [v0, v1]
            if j != 0.0 and 0.0 < -a0 / j < T:                    # a(tau) = 0 inside: v has an extremum
                tau = -a0 / j
                cand.append(v0 + tau * (a0 + tau * j / 2.0))
            v_hi, v_lo = max(v_hi, *cand), min(v_lo, *cand)
            a_abs = max(a_abs, abs(a0), abs(a1))
            j_abs = max(j_abs, abs(j))
        return {"v": float(v_hi), "v_min": float(v_lo), "a": float(a_abs), "j": float(j_abs)}

    @property
    def violations(self) -> dict[str, float]:
        """Limits broken (relative tolerance 1e-9), worst values: 'v', 'a', 'j' as ratios over the limit,
        'v_neg' as the most negative velocity (mm/s). Empty when every limit holds."""
        ex, lim, out = self.extremes(), self.limits, {}
        for key, bound in (("v", lim.v_max), ("a", lim.a_max), ("j", lim.j_max)):
            if ex[key] > bound * (1.0 + LIMIT_RTOL):
                out[key] = ex[key] / bound
        if ex["v_min"] < -LIMIT_RTOL * lim.v_max:
            out["v_neg"] = ex["v_min"]
        return out

    # ---- time reversal ------------------------------------------------------------------------------
    def reversed(self) -> "Profile":
        """Time reversal: s_r(t) = length - s(T-t), v_r(t) = v(T-t), a_r(t) = -a(T-t), j_r(t) = j(T-t).

        A deceleration to rest is scheduled as an acceleration from rest and reversed (Algorithm 1)."""
        return Profile(self.counts[::-1], self.durations[::-1], self.phase_jerks[::-1], self.v_end,
                       self.v_peak, self.v_start, self.length, self.period, self.limits, self.method,
                       self.requested_length, self.v_start, a_start=-self.a_end, grid=self.grid,
                       a_end=-self.a_start)


def s_grid(profiles: Sequence[Profile], g: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Path lengths s (mm) of grid profiles at periods k: row i is ``profiles[g[i]]`` at t = k[i] Ts, with
    k[i] in [0, periods] (not checked). Vectorized over many profiles at once: each profile's phase states
    (Eqs. 1-3 forward from the start state for phases 1-4, backward from the end state for phases 5-7, as
    ``phase_states``), then per row the closed-form cubic of its phase from the phase's anchor; the first
    and last samples are the known end states (s = 0, s = length), to the bit."""
    m = len(profiles)
    counts = np.array([p.counts for p in profiles], dtype=np.int64).reshape(m, PHASES)
    dur = np.array([p.durations for p in profiles], dtype=np.float64).reshape(m, PHASES)
    jerk = np.array([p.phase_jerks for p in profiles], dtype=np.float64).reshape(m, PHASES)
    scal = np.array([(p.v_start, p.a_start, p.length, p.v_end, p.a_end, p.period) for p in profiles],
                    dtype=np.float64).reshape(m, 6)
    state = np.empty((m, PHASES, 3))                 # each phase's anchor state (s, v, a)
    s, v, a = np.zeros(m), scal[:, 0], scal[:, 1]
    for i in range(ANCHOR_END):                      # anchored at their start
        T, j = dur[:, i], jerk[:, i]
        state[:, i, 0], state[:, i, 1], state[:, i, 2] = s, v, a
        s, v, a = s + T * (v + T * (a / 2.0 + T * j / 6.0)), v + T * (a + T * j / 2.0), a + T * j
    s, v, a = scal[:, 2], scal[:, 3], scal[:, 4]
    for i in range(PHASES - 1, ANCHOR_END - 1, -1):  # anchored at their end
        T, j = dur[:, i], jerk[:, i]
        state[:, i, 0], state[:, i, 1], state[:, i, 2] = s, v, a
        s, v, a = s - T * (v - T * (a / 2.0 - T * j / 6.0)), v - T * (a - T * j / 2.0), a - T * j
    ends = np.cumsum(counts, axis=1)
    anchor = np.where(np.arange(PHASES) >= ANCHOR_END, ends, ends - counts)
    g, k = np.asarray(g, dtype=np.int64), np.asarray(k, dtype=np.int64)
    # the phase of period k: the number of its profile's phase ends at or before k, the last at most; one
    # searchsorted over (profile, phase end) keys, exact integers ordered profile by profile
    stride = int(ends[:, -1].max(initial=0)) + 1
    keys = (np.arange(m, dtype=np.int64)[:, None] * stride + ends).ravel()
    phase = np.searchsorted(keys, g * stride + k, side="right") - g * PHASES
    flat = g * PHASES + np.minimum(phase, PHASES - 1)
    x = (k - anchor.ravel()[flat]) * scal[g, 5]
    c = state.reshape(-1, 3)[flat]
    out = c[:, 0] + x * (c[:, 1] + x * (c[:, 2] / 2.0 + x * jerk.ravel()[flat] / 6.0))
    out[k == 0] = 0.0                                 # the known end states, to the bit
    last = k == ends[g, -1]
    out[last] = scal[g[last], 2]
    return out
