"""Input checks shared by every scheduling method."""

from __future__ import annotations

import math

from .limits import LIMIT_RTOL, Limits


def check_span(length: float, v_start: float, v_end: float, limits: Limits, period: float) -> None:
    """Raise ValueError with a clear message for invalid span input (units mm, mm/s, s)."""
    if (type(length) is float and type(v_start) is float and type(v_end) is float and type(period) is float
            and type(limits) is Limits and math.isfinite(length + v_start + v_end + period)
            and length >= 0.0 and v_start >= 0.0 and v_end >= 0.0 and period > 0.0
            and v_start <= limits.v_max * (1.0 + LIMIT_RTOL) and v_end <= limits.v_max * (1.0 + LIMIT_RTOL)):
        return          # the common case, four floats in range (anything else: the checks below)
    if not isinstance(limits, Limits):
        raise ValueError(f"limits must be a cnc.plan.Limits, got {type(limits).__name__}")
    for name, value in (("length", length), ("v_start", v_start), ("v_end", v_end), ("period", period)):
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if length < 0:
        raise ValueError(f"length must be >= 0 mm, got {length!r}")
    if v_start < 0 or v_end < 0:
        raise ValueError(f"velocities must be >= 0 mm/s, got v_start={v_start!r}, v_end={v_end!r}")
    if period <= 0:
        raise ValueError(f"period must be > 0 s, got {period!r}")
    for name, value in (("v_start", v_start), ("v_end", v_end)):
        if value > limits.v_max * (1.0 + LIMIT_RTOL):
            raise ValueError(f"{name}={value!r} mm/s exceeds v_max={limits.v_max!r} mm/s")
