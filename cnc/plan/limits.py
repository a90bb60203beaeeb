"""Kinematic limits of one span: the bounds every scheduled profile must respect.

Units: v_max mm/s, a_max mm/s^2, j_max mm/s^3 (tangential limits; the paper's Table 1 machine:
100 mm/s, 1000 mm/s^2, 30000 mm/s^3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Relative tolerance of every limit check: float noise of the sampled polynomials stays far below it.
LIMIT_RTOL = 1e-9


@dataclass(frozen=True)
class Limits:
    """Velocity, acceleration and jerk bounds (mm/s, mm/s^2, mm/s^3), all finite and > 0."""

    v_max: float
    a_max: float
    j_max: float

    def __post_init__(self) -> None:
        for name in ("v_max", "a_max", "j_max"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"Limits.{name} must be a finite number > 0, got {value!r}")
