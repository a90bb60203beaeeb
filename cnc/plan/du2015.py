"""Method `du2015`: baseline after Du, Huang & Zhu 2015 (ref. [16] of He et al. 2023).

Every phase of the continuous S-curve is rounded *up* to whole periods and the jerks are recomputed
so that each part keeps its velocity change (v_start -> v_peak -> v_end):
J1 = (v_peak - v_start) / (T1'(T1'+T2')), J2 = (v_peak - v_end) / (T7'(T7'+T6')).
The cruise velocity stays v_peak, so the displacement is no longer S: the residual is the rounding
error, and ``Profile.length`` is what is actually travelled (Du et al. then compensate it; not modelled).
Units: mm, s, mm/s, mm/s^2, mm/s^3.
"""

from __future__ import annotations

import dataclasses
import math

from .continuous import continuous_profile
from .limits import Limits
from .profile import Profile

GUARD = 1e-9


def schedule_du2015(S: float, vs: float, ve: float, lim: Limits, ts: float) -> Profile:
    """Round every phase up, keep the velocity changes, report the displacement residual."""
    cont = continuous_profile(S, vs, ve, lim)
    T = cont.durations
    n1, n2, n4, n6, n7 = (max(0, math.ceil(T[i] / ts - GUARD)) for i in (0, 1, 3, 5, 6))
    vp, v_end = cont.v_peak, cont.v_end
    j1 = (vp - vs) / (n1 * ts * (n1 + n2) * ts) if n1 else 0.0
    j2 = (vp - v_end) / (n7 * ts * (n7 + n6) * ts) if n7 else 0.0
    prof = Profile.on_grid((n1, n2, n1, n4, n7, n6, n7), j1, j2, vs, vp, v_end, S, ts, lim, "du2015", S, ve)
    return dataclasses.replace(prof, length=prof.forward_end()[0])
