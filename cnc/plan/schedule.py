"""The dispatcher: ``schedule(length, v_start, v_end, limits, period, method)`` -> Profile."""

from __future__ import annotations

from .du2015 import schedule_du2015
from .exact import schedule_exact
from .he2023 import schedule_he2023
from .limits import Limits
from .naive import schedule_naive
from .profile import Profile
from .validate import check_span

METHODS = {
    "exact": schedule_exact,     # the default: zero rounding error, every limit held (cnc/plan/exact.py)
    "he2023": schedule_he2023,   # the paper's scheme, Eq. 5 + corrected Eq. 12 (violations reported)
    "du2015": schedule_du2015,   # paper's ref. [16]: every phase rounded up, displacement residual
    "naive": schedule_naive,     # continuous profile sampled every Ts, last partial period cut off
}


def schedule(length: float, v_start: float, v_end: float, limits: Limits, period: float,
             method: str = "exact") -> Profile:
    """Schedule one span of `length` mm from v_start to v_end (mm/s) with period Ts = `period` (s).

    Raises ValueError for invalid input and InfeasibleSpan (a ValueError) when `exact` finds no
    integer-period profile. The returned Profile's v_end is the velocity actually reached (<= v_end)."""
    try:
        fn = METHODS[method]
    except KeyError:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}") from None
    check_span(length, v_start, v_end, limits, period)
    return fn(float(length), float(v_start), float(v_end), limits, float(period))


def max_reachable_velocity(length: float, v_from: float, limits: Limits, period: float,
                           scheduler=None) -> float:
    """Largest end velocity (mm/s) the `exact` scheduler reaches from v_from within `length` mm.

    It is the v_end of ``schedule(length, v_from, v_max)``: v_max when that is reached exactly, else the
    best reachable end velocity v, confirmed by ``schedule(length, v_from, v)`` reaching v exactly
    (lowered to that call's v_end otherwise). The exact scheduler searches mirror-symmetric candidates,
    so ``schedule(length, v, v_from)`` then decelerates to v_from: v is also the largest start velocity
    from which the span ends at v_from. One or two schedule calls (about 50-100 us).
    Raises InfeasibleSpan when no integer-period profile of this length starts at v_from.
    ``scheduler``: a drop-in for ``schedule`` (e.g. a memoizing wrapper; the look-ahead shares its calls)."""
    schedule_fn = schedule if scheduler is None else scheduler
    v = schedule_fn(length, v_from, limits.v_max, limits, period, "exact").v_end
    for _ in range(4):          # re-ask with the found target: its candidate set is the mirror-symmetric one
        if v == limits.v_max:
            return v
        again = schedule_fn(length, v_from, v, limits, period, "exact").v_end
        if again == v:
            return v
        v = again
    return v
