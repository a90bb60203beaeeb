"""Spans: the units the scheduler schedules, cut from the parser's item stream.

A ``Span`` is a run of one or more path pieces (a whole segment or part of a NURBS) that the machine
traverses with one S-curve profile. Spans end (break points) at:

- program start and end, stops (M0/M1/M2/M30/M6) and dwells (G4): velocity 0, emitted as ``Hold``;
- every junction under G61 exact stop: velocity 0;
- feed changes and rapid/feed changes: velocity <= the lower of the two feeds;
- non-tangent junctions (junction model below) and local NURBS curvature maxima above K_cr.

Velocity limits at a break point of curvature k (radius rho = 1/k), in the paper's symbols:

    chord error          v <= (2/Ts) sqrt(2 rho delta - delta^2)
    normal acceleration  v <= sqrt(A_n rho)
    normal jerk          v <= (J_n rho^2)^(1/3)
    K_cr(v) = min(8 delta / ((v Ts)^2 + 4 delta^2), A_n / v^2, sqrt(J_n / v^3))

Junction model (non-tangent junction with unit tangents t1 -> t2): the velocity vector may change across
the junction by at most A_n * Ts, the change one period at full normal acceleration allows:
v |t2 - t1| <= A_n Ts, i.e. v <= A_n Ts / (2 sin(theta / 2)); 0 under G61. A junction whose bound is not
below the feeds on both sides is tangent: it is no break point.

A span's own ``v_max`` is its feed (clamped to the machine maximum), lowered to the curvature limit of its
arcs (constant or monotone curvature) and, when short spans are merged, to the limits of the junctions
merged inside it. NURBS pieces keep the feed: their interior curvature maxima lie below K_cr, and the
look-ahead checks the profile against the curvature limit along the whole piece (cnc.lookahead).

Units: mm, s, mm/s.

Modules: ``limits`` (velocity limits), ``span`` (the ``Span`` and ``Hold`` types), ``cut`` (the cutter,
short-span merging and ``iter_spans``).
"""

from cnc.spans.cut import MAX_PIECES, ZERO_LENGTH_MM, FeedClamp, iter_spans
from cnc.spans.limits import critical_curvature, curvature_velocity, curvature_velocity_at, junction_velocity
from cnc.spans.span import CAP_PERIODS, MIN_SPAN_PERIODS, Hold, Span

__all__ = ["CAP_PERIODS", "MAX_PIECES", "MIN_SPAN_PERIODS", "ZERO_LENGTH_MM", "FeedClamp", "Hold", "Span",
           "critical_curvature", "curvature_velocity", "curvature_velocity_at", "iter_spans",
           "junction_velocity"]
