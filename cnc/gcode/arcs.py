"""G2/G3 arc arithmetic for the interpreter: centre from I/J/K or R, LinuxCNC's radius rule, axis extremes.

Planes are named by the index of their normal axis: 2 = G17 (XY), 1 = G18 (ZX), 0 = G19 (YZ). In each
plane the in-plane axes are ordered (first, second) as LinuxCNC orders them: XY, ZX, YZ, so that a
counter-clockwise (G3) arc turns positively about the +normal axis. All coordinates are mm.
"""

from __future__ import annotations

import math

PLANE_AXES = {2: (0, 1), 1: (2, 0), 0: (1, 2)}
"""Plane -> (first, second) in-plane axis indices."""

CENTRE_WORDS = {2: ("I", "J"), 1: ("K", "I"), 0: ("J", "K")}
"""Plane -> centre-offset letters for (first, second) axis."""

FORBIDDEN_CENTRE = {2: "K", 1: "J", 0: "I"}
"""Plane -> the centre letter of the normal axis (an error in I/J/K format, as in LinuxCNC)."""

PLANE_NAMES = {2: "G17 (XY)", 1: "G18 (ZX)", 0: "G19 (YZ)"}


def centre_from_radius(a0: float, b0: float, a1: float, b1: float, radius: float, clockwise: bool,
                       tolerance: float) -> tuple[float, float]:
    """Centre (first, second) of the arc of signed ``radius`` from (a0, b0) to (a1, b1) (mm).

    Positive R: the arc of at most 180 degrees; negative R: more than 180 degrees (RS274/NGC).
    Raises ValueError if the end point equals the start or the radius cannot reach the end point
    (half-chord exceeds |R| by more than ``tolerance``; within it the arc is a semicircle).
    """
    if a1 == a0 and b1 == b0:
        raise ValueError("R-format arc with the end point equal to the start point (a full circle "
                         "needs I/J/K)")
    r = abs(radius)
    ma, mb = (a0 + a1) / 2.0, (b0 + b1) / 2.0
    half = math.hypot(a1 - ma, b1 - mb)
    if half - r > tolerance:
        raise ValueError(f"arc radius R{radius:g} mm is too small to reach the end point "
                         f"(half chord {half:.6g} mm)")
    half = min(half, r)
    # centre lies on the chord's perpendicular bisector; side chosen by direction and sign of R
    left = (not clockwise) == (radius > 0)
    theta = math.atan2(b1 - b0, a1 - a0) + (math.pi / 2 if left else -math.pi / 2)
    offset = math.sqrt(max(r * r - half * half, 0.0))
    return ma + offset * math.cos(theta), mb + offset * math.sin(theta)


TOLERANCE_MM = 2 * 0.01 * math.sqrt(2)
"""LinuxCNC's default end-radius tolerance in G21 programs, mm (interp_internal.hh)."""

TOLERANCE_INCH = 2 * 0.001 * math.sqrt(2)
"""LinuxCNC's default end-radius tolerance in G20 programs, inch."""

REL_TOLERANCE = 0.001
"""LinuxCNC's relative end-radius tolerance (a fraction of the larger radius)."""


def radius_mismatch(r_start: float, r_end: float, tol: float) -> bool:
    """LinuxCNC's rule (interp_arc.cc, arc_data_ijk): with abs_err = |r_end - r_start| and
    rel_err = abs_err / max(r_start, r_end), the arc is an error when abs_err > 100 tol, or when
    rel_err > 0.001 and abs_err > tol (radii and ``tol`` in one unit, the program's). An accepted arc
    with unequal radii is a spiral."""
    err = abs(r_end - r_start)
    return err > 100.0 * tol or (err > tol and err > REL_TOLERANCE * max(r_start, r_end))


SAME_POINT = 1e-10
"""Start and end closer than this (relative to max(r, 1 mm)) in-plane make a full circle (as cnc.geometry.Arc)."""


def sweep_angle(a0: float, b0: float, a1: float, b1: float, ca: float, cb: float, clockwise: bool,
                turns: int) -> float:
    """Signed swept angle (rad, + = counter-clockwise) of an arc about (ca, cb) from (a0, b0) to (a1, b1).

    End == start in-plane (within SAME_POINT) is a full circle; ``turns`` > 1 adds whole revolutions.
    """
    t0 = math.atan2(b0 - cb, a0 - ca)
    sign = -1.0 if clockwise else 1.0
    d = (sign * (math.atan2(b1 - cb, a1 - ca) - t0)) % (2 * math.pi)
    r = math.hypot(a0 - ca, b0 - cb)
    if d == 0.0 or math.hypot(a1 - a0, b1 - b0) <= SAME_POINT * max(r, 1.0):
        d = 2 * math.pi
    return sign * (d + 2 * math.pi * (turns - 1))


def arc_extremes(start, end, centre, plane: int, sweep: float) -> tuple[list[float], list[float]]:
    """Exact per-axis (min, max) over an arc/helix/spiral of signed ``sweep`` (rad, + = CCW), in mm.

    The in-plane radius varies linearly with the angle from the start to the end radius (as in
    cnc.geometry.Arc); extremes of the in-plane axes occur at the end points or where the arc crosses an
    axis direction; the normal axis moves linearly, so its extremes are the end points. For a circle this
    is exact; for a spiral (radii within the arc tolerance) the crossing radius is widened by
    min((dr/dtheta)^2 / r, distance to the larger radius), so the box always contains the arc and exceeds
    it by less than |r_end - r_start|.
    """
    i, j = PLANE_AXES[plane]
    s0, s1, s2 = start
    e0, e1, e2 = end
    lo = [s0 if s0 < e0 else e0, s1 if s1 < e1 else e1, s2 if s2 < e2 else e2]
    hi = [s0 if s0 > e0 else e0, s1 if s1 > e1 else e1, s2 if s2 > e2 else e2]
    ca, cb = centre[i], centre[j]
    da, db = start[i] - ca, start[j] - cb
    r0 = math.hypot(da, db)
    dr = math.hypot(end[i] - ca, end[j] - cb) - r0
    t0 = math.atan2(db, da)
    q = math.pi / 2
    lo_t, hi_t = (t0, t0 + sweep) if sweep > 0 else (t0 + sweep, t0)
    k = math.ceil(lo_t / q)
    lo_a, hi_a, lo_b, hi_b = lo[i], hi[i], lo[j], hi[j]
    slope2 = (dr / sweep) ** 2                 # (dr/dtheta)^2, zero for a circle
    r_max = r0 + max(dr, 0.0)
    while k * q <= hi_t:
        r = r0 + dr * (k * q - t0) / sweep
        # a spiral's extreme sits slightly past the axis crossing, r'^2 / (2 r) further out: bound it
        # (never beyond the larger radius, which bounds every point of the arc)
        r = min(r + slope2 / r, r_max)
        quadrant = k % 4                      # the crossing of +a, +b, -a or -b: exact cos/sin 0, +-1
        if quadrant == 0:
            hi_a = max(hi_a, ca + r)
        elif quadrant == 1:
            hi_b = max(hi_b, cb + r)
        elif quadrant == 2:
            lo_a = min(lo_a, ca - r)
        else:
            lo_b = min(lo_b, cb - r)
        k += 1
    lo[i], hi[i], lo[j], hi[j] = lo_a, hi_a, lo_b, hi_b
    return lo, hi
