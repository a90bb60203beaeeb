"""Method `naive`: the continuous S-curve sampled every Ts, the last partial period cut off.

The profile runs for P = floor(T/Ts) periods (T the continuous duration); the phase boundaries stay off
the grid and the motion stops short of S by whatever the cut-off part would have covered. The profile
is the continuous one truncated at P*Ts (``grid=False``); ``length`` and ``v_end`` are its values at
the cut, and ``counts[i]`` is the number of periods starting inside phase i.
Units: mm, s, mm/s, mm/s^2, mm/s^3.
"""

from __future__ import annotations

import dataclasses
import math

from .continuous import continuous_profile
from .limits import Limits
from .profile import Profile

GUARD = 1e-9


def schedule_naive(S: float, vs: float, ve: float, lim: Limits, ts: float) -> Profile:
    """Continuous profile truncated to whole periods (last partial period cut off)."""
    cont = continuous_profile(S, vs, ve, lim)
    periods = max(0, math.floor(cont.duration / ts + GUARD))
    cut, t, kept = periods * ts, 0.0, []
    for d in cont.durations:
        keep = min(d, max(cut - t, 0.0))
        kept.append(keep)
        t += d
    if periods and sum(kept) != cut:                      # make the truncated phases sum to P*Ts exactly
        last = max(i for i, d in enumerate(kept) if d > 0)
        kept[last] += cut - sum(kept)
    bounds, t = [0], 0.0
    for d in kept:
        t += d
        bounds.append(min(periods, math.ceil(t / ts - GUARD)))
    bounds[-1] = periods
    counts = tuple(bounds[i + 1] - bounds[i] for i in range(7))
    prof = Profile(counts, tuple(kept), cont.phase_jerks, vs, cont.v_peak, cont.v_end, S, ts, lim,
                   "naive", S, ve, grid=False)
    s_end, v_end, a_end = prof.forward_end()
    return dataclasses.replace(prof, length=s_end, v_end=v_end, a_end=a_end)
