"""Spans: the units the scheduler schedules, cut from the parser's item stream.

A ``Span`` is a run of one or more path pieces (a whole segment or part of a NURBS) that the machine
traverses with one S-curve profile. Spans end (break points) at:

- program start and end, stops (M0/M1/M2/M30/M6) and dwells (G4): velocity 0, emitted as ``Hold``;
- every junction under G61 exact stop: velocity 0;
- feed changes and rapid/feed changes: velocity <= the lower of the two feeds;
- junctions that are not curvature-continuous (a corner, or a line into a tangent arc: the curvature
  jumps): velocity 0, a stop (``cnc.spans.limits.Budget``; corner blending replaces them upstream);
- local NURBS curvature maxima whose curvature- and axis-limited velocity is below the feed.

Velocity limits at a break point of curvature k (radius rho = 1/k), in the paper's symbols:

    chord error          v <= (2/Ts) sqrt(2 rho delta - delta^2)
    normal acceleration  v <= sqrt(A_n rho)
    normal jerk          v <= (J_n rho^2)^(1/3)
    K_cr(v) = min(8 delta / ((v Ts)^2 + 4 delta^2), A_n / v^2, sqrt(J_n / v^3))

and every axis's velocity, acceleration and jerk limit with the tangential share of ``Budget`` (the
axes see v r', a r' + v^2 r'', j r' + 3 v a r'' + v^3 r''', cnc.geometry.frenet).

Junctions: a velocity vector that turns within one period, or an acceleration that jumps (the curvature
vector kappa N changing at a tangent joint), makes some axis's jerk unbounded, so such a junction is a stop
(v = 0). Only joints with unit tangents and curvature vectors equal to 1e-9 (collinear lines, an arc into
an arc of the same circle) are no break point.

A span's own ``v_max`` is its feed (clamped to the machine maximum and the smallest axis velocity limit),
lowered to the curvature- and axis-limited velocity of its circles and helices (the same everywhere on them)
and, when short spans are merged, to the limits of the junctions merged inside it. NURBS pieces, spirals and
other curves keep the feed: the look-ahead checks the profile against their velocity limit at every period
(cnc.lookahead).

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
