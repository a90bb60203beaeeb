"""cnc.plan: the S-curve scheduler (pure math, no G-code dependency).

    from cnc.plan import Limits, schedule
    prof = schedule(length, v_start, v_end, Limits(v_max=100, a_max=1000, j_max=30000), 0.001)

Methods: ``exact`` (default; rounding eliminated, every limit held — see cnc/plan/exact.py), ``he2023``
(the scheme of He et al. 2023, see docs/design.md), ``du2015`` and ``naive`` (baselines). Units: mm, s, mm/s, mm/s^2, mm/s^3.
"""

from .errors import InfeasibleSpan
from .limits import Limits
from .profile import Profile
from .schedule import METHODS, max_reachable_velocity, schedule

__all__ = ["Limits", "Profile", "schedule", "InfeasibleSpan", "max_reachable_velocity", "METHODS"]
