"""Whether a corner's clothoid pair is crossed faster than a stop at the corner would take.

A sharp corner's pair at a small tolerance is short but has a large curvature derivative, so it is crossed
at a few mm/s (the axis jerk kappa' v^3 bounds it): its length at that velocity can take longer than
stopping at the vertex, where the S-curve's last part covers the same distance in less time. Both are
exact (a stop breaks no limit and leaves the path unchanged), so the choice only decides the cycle time.

The estimate, per side of a symmetric pair (half length L, trim d from the vertex, crossed at v_c), with a
symmetric S-curve from the approach velocity V (jerk J, acceleration A): slowing to v_e takes
T(V - v_e) = (V - v_e)/A + A/J (or 2 sqrt((V - v_e)/J) without reaching A) over (V + v_e) T / 2 mm. The
pair costs, against a stop, L/v_c + T(V - v_c) - T(V) + (D(V, 0) - D(V, v_c) - d)/V seconds, the time from
the same point at V to the vertex either way. v_c is an upper bound of the cutter's cap (the axis bounds
at the pair's middle with no tangential share) and V a lower bound of the approach on each side (what the
straight run before or after the vertex allows from rest at its middle: the collinear lines of one feed before
it, the next line after it), so a corner is stopped at only when its pair would surely be slower.

Units: mm, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class CornerLimits:
    """The smallest path and axis limits: velocity (mm/s), acceleration (mm/s^2), jerk (mm/s^3)."""

    v: float
    a: float
    j: float

    @classmethod
    def of_machine(cls, machine) -> "CornerLimits":
        """The machine's path limits and X, Y, Z axis limits, the smallest of each."""
        m, ax = machine.motion, machine.axes
        return cls(min(max(m.max_feed_mm_s, m.rapid_feed_mm_s), min(ax.max_velocity_mm_s)),
                   min(m.tangential_acceleration_mm_s2, min(ax.max_acceleration_mm_s2)),
                   min(m.tangential_jerk_mm_s3, min(ax.max_jerk_mm_s3)))

    def ramp_time(self, dv: float) -> float:
        """Duration (s) of a symmetric S-curve changing the velocity by ``dv`` >= 0 (mm/s)."""
        a, j = self.a, self.j
        return dv / a + a / j if dv >= a * a / j else 2.0 * math.sqrt(dv / j)

    def reach(self, x: float) -> float:
        """Velocity (mm/s) a symmetric S-curve from rest reaches within ``x`` mm (the velocity limit aside)."""
        a, j = self.a, self.j
        if x >= a ** 3 / (j * j):                # x = v (v/A + A/J) / 2
            return 0.5 * a * (-a / j + math.sqrt((a / j) ** 2 + 8.0 * x / a))
        return (x * x * j) ** (1.0 / 3.0)        # x = v sqrt(v/J)

    def crossing(self, deflection: float, half: float) -> float:
        """Upper bound (mm/s) of the velocity a clothoid pair of ``deflection`` (rad) and half length ``half``
        (mm) is crossed at: kappa v^2 <= A and kappa'^2 + kappa^4 times v^6 <= J^2 at its middle."""
        k, dk = deflection / half, deflection / (half * half)
        return min(self.v, math.sqrt(self.a / k), (self.j / math.sqrt(dk * dk + k ** 4)) ** (1.0 / 3.0))

    def pair_slower(self, deflection: float, half: float, trim: float, feed: float, run_in: float,
                    run_out: float) -> bool:
        """True when the pair (``deflection`` rad, ``half`` and ``trim`` mm) takes longer than a stop at the
        vertex: the two sides' costs summed, each approached at the velocity ``feed`` (mm/s) or what half
        of its straight run (``run_in`` before the vertex, ``run_out`` after it, mm) allows from rest."""
        vc = self.crossing(deflection, half)
        cost = 0.0
        for run in (run_in, run_out):
            v = min(feed, self.v, self.reach(0.5 * run))
            if not (0.0 < vc < v):
                return False                     # not slowed down for the pair on that side: no estimate
            t_stop, t_pair = self.ramp_time(v), self.ramp_time(v - vc)
            d_stop, d_pair = 0.5 * v * t_stop, 0.5 * (v + vc) * t_pair
            cost += half / vc + t_pair - t_stop + (d_stop - d_pair - trim) / v
        return cost > 0.0
