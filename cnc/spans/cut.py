"""Cutting the parser's item stream into spans and holds, then merging spans too short for the motion.

Break points and their limits as described in ``cnc.spans``. Every segment (line, arc, clothoid, NURBS)
takes the one path ``_Cutter.add_segment``; moves of extra axes take ``_Cutter.add_rotary``. Units: mm, s, mm/s.
"""

from __future__ import annotations

import math
from typing import Iterable, Iterator

import numpy as np

from cnc.config import Machine
from cnc.errors import InputError
from cnc.geometry.base import Dwell, Stop
from cnc.geometry.line import Line
from cnc.geometry.frenet import frenet
from cnc.spans.limits import (BISECT_STEPS, CURVE_SHARE_MIN, QUINTIC_SHARE_MIN, TRANSITION_SHARE_MIN, TURN_MERGE,
                              Budget, curvature_velocity_at, joint_is_tangent, velocity_limit)
from cnc.spans.span import CAP_PERIODS, MIN_SPAN_PERIODS, Hold, RotaryRates, Span, _line_coords, lower_share

ZERO_LENGTH_MM = 1e-9        # segments shorter than this are dropped (no motion)
MAX_PIECES = 2048            # pieces per span (memory bound for endless tangent chains); more -> a break
PROGRAM_END = ("M2", "M30")



class FeedClamp:
    """Clamps feeds above the machine maximum and collects one warning per distinct clamped feed."""

    def __init__(self, machine: Machine, warnings: list[str] | None) -> None:
        self.max = min(machine.motion.max_feed_mm_s, min(machine.axes.max_velocity_mm_s))
        self.warnings = warnings
        self.seen: dict[tuple[float, bool], list[int]] = {}     # (feed, rapid) -> [first line, count]

    def __call__(self, seg) -> float:
        f = float(seg.feed)
        if not f > 0:
            raise InputError(f"feed must be > 0 mm/s, got {f!r}", line=seg.line, rule="feed")
        if f <= self.max:
            return f
        entry = self.seen.setdefault((f, bool(seg.rapid)), [seg.line, 0])
        entry[1] += 1
        return self.max

    def flush(self) -> None:
        if self.warnings is None:
            return
        for (f, rapid), (first, count) in self.seen.items():
            more = f" and {count - 1} more" if count > 1 else ""
            kind = "rapid feed" if rapid else "feed"
            self.warnings.append(f"line {first}{more}: {kind} {f:.6g} mm/s ({f * 60:.6g} mm/min) "
                                 f"above the machine maximum, clamped to {self.max:g} mm/s")
        self.seen.clear()


def _clothoid_cap(k: float, dk: float, budget: Budget) -> float:
    """Velocity cap (mm/s) of a corner's clothoid pair of peak curvature ``k`` (1/mm) and |kappa'| ``dk``
    (1/mm^2): |r''| = kappa and |r'''| = sqrt(kappa^4 + kappa'^2) are largest at its middle, so the
    vector-length bounds of ``Budget`` there (no torsion) hold along all of it: the path's curvature limits
    and, by bisection in floats, v <= V, a_t^2 + k^2 v^4 <= A^2, (j_t + k^2 v^3)^2 + (3 k v a_t + dk v^3)^2
    <= J^2 with the smallest axis limits."""
    at, jt = budget.a_curve, budget.j_curve
    a2, j2 = budget.a_min ** 2, budget.j_min ** 2
    at2, kk, k3 = at * at, k * k, 3.0 * k       # the terms of the bounds that do not depend on v

    def ok(v: float) -> bool:
        v3 = v * v * v
        return at2 + kk * v3 * v <= a2 and (jt + kk * v3) ** 2 + (k3 * v * at + dk * v3) ** 2 <= j2

    lo, hi = 0.0, budget.v_min
    if not ok(hi):
        for _ in range(BISECT_STEPS):
            mid = 0.5 * (lo + hi)
            if ok(mid):
                lo = mid
            else:
                hi = mid
        hi = lo
    return min(hi, curvature_velocity_at(k, budget.motion))


ARC_SAMPLES = 17             # points of a spiral's velocity limit (its v_max; the look-ahead samples it too)


NURBS_SAMPLES = 9            # points of a NURBS (with its curvature maxima) its tangential share is sized at


def _pieces(seg, feed: float, budget: Budget) -> tuple[list[tuple[float, float, float]], float, tuple,
                                                       tuple | None]:
    """(s0, s1, end_limit) pieces of one segment, its v_max (mm/s), its tangential share
    (``Budget.share_at``, None for a line) and its Frenet derivatives (r', r'', r''') at its two ends where
    they were sampled (else None: ``_ends`` takes them); NURBS break at curvature maxima whose curvature- and
    axis-limited velocity is below the feed.

    A circle or helix has the same limit everywhere (``velocity_limit`` with the vector-length bounds); a
    spiral takes the lowest of ARC_SAMPLES points (the look-ahead checks every period of it), a clothoid
    pair its middle, where every curvature term is largest."""
    length = seg.length
    kind = getattr(seg, "kind", "line")
    whole = [(0.0, length, math.inf)]
    if kind == "arc":
        circ = seg.circular
        frame = frenet(seg, np.zeros(1) if circ else np.linspace(0.0, length, ARC_SAMPLES))
        share = budget.share_at(*frame, feed, CURVE_SHARE_MIN)
        return whole, min(feed, float(velocity_limit(*frame, budget.shared(share), not circ).min())), share, \
            None if circ else _end_rows(frame, 0, -1)
    if kind == "clothoid":
        k, dk = seg.peak_curvature, seg.deflection / seg.half ** 2
        share = budget.share_at(np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, k, 0.0]]),
                                np.array([[-k * k, dk, 0.0]]), feed, TRANSITION_SHARE_MIN)
        return whole, min(feed, _clothoid_cap(k, dk, budget.shared(share))), share, None
    if kind != "nurbs":
        return whole, feed, None, None
    if getattr(seg, "deviation", 0.0) > 0.0:
        # a corner's quintic transition: one piece at the lowest limit of ARC_SAMPLES points, crossed like a
        # clothoid at about one velocity (the look-ahead checks every period of it)
        with np.errstate(divide="ignore", invalid="ignore"):
            frame = frenet(seg, np.linspace(0.0, length, ARC_SAMPLES))
            share = budget.share_at(*frame, feed, QUINTIC_SHARE_MIN)
            return whole, min(feed, float(velocity_limit(*frame, budget.shared(share)).min())), share, \
                _end_rows(frame, 0, -1)
    m = np.asarray(seg.curvature_maxima(), dtype=np.float64)
    m = m[(m > ZERO_LENGTH_MM) & (m < length - ZERO_LENGTH_MM)]
    with np.errstate(divide="ignore", invalid="ignore"):
        frame = frenet(seg, np.concatenate([np.linspace(0.0, length, NURBS_SAMPLES), m]))
        share = budget.share_at(*frame, feed, CURVE_SHARE_MIN)
        budget = budget.shared(share)
        if m.size:                                   # the maxima are the frame's last rows
            lim = velocity_limit(*(x[NURBS_SAMPLES:] for x in frame), budget)
            keep = lim < feed
            m, lim = m[keep], lim[keep]
        else:
            lim = np.empty(0)
    edges = np.concatenate([[0.0], m, [length]])
    limits = np.concatenate([lim, [math.inf]])
    return [(float(a), float(b), float(v)) for a, b, v in zip(edges[:-1], edges[1:], limits)], feed, share, \
        _end_rows(frame, 0, NURBS_SAMPLES - 1)


def _end_rows(frame: tuple, first: int, last: int) -> tuple:
    """Rows ``first`` and ``last`` of each of (r', r'', r''') (a segment's two ends)."""
    return tuple(x[[first, last]] for x in frame)


BOUNDED = ("arc", "clothoid")   # segment kinds whose v_max (``_pieces``) holds at every point, the ends too
#                                 (and corner transitions: their v_max is the lowest of samples with the ends)


def _ends(seg, budget: Budget, v_max: float, frame: tuple | None = None) -> tuple[tuple, tuple]:
    """((unit tangent, curvature vector kappa N, velocity limit mm/s) at the start, the same at the end) of
    a segment (``velocity_limit``; ``v_max`` where that bounds the whole segment); nan and a limit of 0
    at a singular end. ``frame``: its (r', r'', r''') at the two ends when already sampled."""
    with np.errstate(invalid="ignore", divide="ignore"):
        t, r2, r3 = frenet(seg, np.array([0.0, seg.length])) if frame is None else frame
        if (getattr(seg, "kind", "line") in BOUNDED or getattr(seg, "deviation", 0.0) > 0.0) \
                and np.isfinite(r2).all():
            v = (v_max, v_max)
        else:
            v = velocity_limit(t, r2, r3, budget)
    return (t[0], r2[0], float(v[0])), (t[1], r2[1], float(v[1]))


_LINE_END = ((0.0, 0.0, 0.0), math.inf)      # a line's curvature vector and velocity limit at either end


def _junction(a_end: tuple, b_start: tuple, a, va: float, b, vb: float) -> tuple[bool, float]:
    """(is_break, limit mm/s) at the junction of segment a (end) and segment b (start).

    ``a_end``/``b_start``: (unit tangent, curvature vector, velocity limit) there (``_ends``). A junction that
    is not curvature-continuous (``joint_is_tangent``) or under G61 is a stop (limit 0)."""
    if a.blend.exact_stop or not joint_is_tangent(a_end[0], b_start[0], a_end[1], b_start[1]):
        return True, 0.0
    kv = min(a_end[2], b_start[2])
    limit = min(va, vb, kv)
    same = bool(a.rapid) == bool(b.rapid) and abs(va - vb) <= 1e-12 * max(va, vb)
    return not (same and kv >= min(va, vb)), limit


def _line_tangent(seg, length: float) -> tuple[float, float, float]:
    """Unit tangent of a line segment of ``length`` mm > 0, a 3-tuple (from its end points)."""
    (x0, y0, z0), (x1, y1, z1) = _line_coords(seg)
    return ((x1 - x0) / length, (y1 - y0) / length, (z1 - z0) / length)


def cruise_velocity(length: float, v_max: float, period: float) -> float:
    """The largest velocity <= ``v_max`` (mm/s) at which ``length`` mm take a whole number of periods.

    The velocity cap of a span with a small tangential share (a corner's transition): where the look-ahead
    arrives and leaves at the cap (between two braking lines, the usual case), the span is crossed at
    constant velocity, with no acceleration at all; a cap between two period counts would need a dip in
    the velocity to round the time to a whole period, which that share cannot make."""
    if not (math.isfinite(v_max) and v_max > 0.0 and length > 0.0):
        return v_max
    n = math.ceil(length / (v_max * period) * (1.0 - 1e-12))
    return min(v_max, length / (n * period))


class _Cutter:
    """The state of ``_cut``: the span being built and the last segment added.

    The open span: ``segs`` (one entry per piece), its ``v_max``, ``rapid`` and first source ``line``;
    per piece s0 and length (mm) and, while all its pieces are ``Line`` s (``lines``), the start point and
    unit tangent, listed in ``_pending`` (flat lists, made arrays when it closes). ``last`` is the last
    segment added, ``last_v`` its v_max (mm/s), ``last_end`` its (unit tangent, curvature) at the end,
    ``last_line`` whether it is a line (its tangent is then a 3-tuple). Every ``add_*`` returns the spans it closed, in order.
    """

    def __init__(self, budget: Budget, clamp: FeedClamp) -> None:
        self.budget, self.clamp = budget, clamp
        self.rotary_stops = 0                     # junctions made stops by the extra-axis rule (``add_rotary``)
        self.linear_extra = False                 # some of those moves move U, V or W
        self.last, self.last_v, self.last_end, self.last_line = None, math.inf, ((),) + _LINE_END, False
        self._open()

    def _open(self) -> None:
        self.segs = []
        self._pending = ([], [], [], [])          # s0, lengths, start points and unit tangents (flat)
        self.lines, self.v_max, self.rapid, self.first = True, math.inf, False, 0
        self.share = None                         # the open span's tangential share (lower_share of its pieces)
        self.rot: RotaryRates | None = None       # the open span's rotary rates (None: it turns no rotary axis)
        self.rot_k: np.ndarray | None = None      # ... signed, deg per path unit

    def close(self, limit: float) -> list[Span]:
        """The open span ending with break-point limit ``limit`` (mm/s), if it has pieces."""
        if not self.segs:
            return []
        s0, lens, starts, units = self._pending
        s0, lens = np.array(s0, dtype=np.float64), np.array(lens, dtype=np.float64)
        lines = (np.array(starts, dtype=np.float64).reshape(-1, 3),
                 np.array(units, dtype=np.float64).reshape(-1, 3)) if self.lines else None
        v_max = self.v_max
        if self.share is not None and self.share[0] < CURVE_SHARE_MIN:
            v_max = cruise_velocity(float(lens.sum()), v_max, self.budget.motion.period_s)
        span = Span.of_arrays(self.segs, s0, lens, v_max, limit, self.rapid, self.first, lines, self.share,
                              self.rot)
        self._open()
        return [span]

    def _feed(self, seg) -> float:
        """The segment's feed clamped (``FeedClamp``), mm/s, without a call where it needs no clamping."""
        feed = seg.feed
        return feed if type(feed) is float and 0.0 < feed <= self.clamp.max else self.clamp(seg)

    def add_segment(self, seg) -> list[Span]:
        """Any segment that moves no extra axis: a line (one piece, constant tangent, curvature 0), an arc, a
        corner's clothoid or quintic, a NURBS (``_pieces``)."""
        length = seg.length
        if not length > ZERO_LENGTH_MM:
            return []
        feed = self._feed(seg)
        is_line = getattr(seg, "kind", "line") == "line"
        if is_line:
            tan = _line_tangent(seg, length)
            start_end = end_end = (tan,) + _LINE_END
            pieces, vseg, share = ((0.0, length, math.inf),), feed, None
        else:
            pieces, vseg, share, frame = _pieces(seg, feed, self.budget)
            start_end, end_end = _ends(seg, self.budget.shared(share), vseg, frame)
        out = []
        if self.segs:
            brk, limit = _junction(self.last_end, start_end, self.last, self.last_v, seg, vseg)
            if brk and limit > 0 and _chained(self.last, self.v_max, seg, vseg):
                brk = False
            elif not brk and _share_apart(self.share, share):
                brk = True
            if brk or len(self.segs) >= MAX_PIECES:
                out = self.close(limit)
        # a span of ``Line`` s only keeps each line's start point and unit tangent (``Span.of_arrays``)
        keep = self.lines and type(seg) is Line
        for a, b, end_limit in pieces:
            if not self.segs:
                self.rapid, self.first = bool(seg.rapid), int(seg.line)
                keep = type(seg) is Line
            self.segs.append(seg)
            s0, lens, starts, units = self._pending
            s0.append(a)
            lens.append(b - a)
            if keep:
                starts.extend(seg.coords[0])
                units.extend(tan)
            else:
                self.lines = False
            if share is not None:
                self.share = lower_share(self.share, share)
            if vseg < self.v_max:
                self.v_max = vseg
            if end_limit < math.inf:
                out += self.close(min(end_limit, vseg))
        self.last, self.last_v, self.last_end, self.last_line = seg, vseg, end_end, is_line
        return out

    def end_rotary(self) -> list[Span]:
        """Close the open span that turns rotary axes before a segment that does not: a stop."""
        self.rotary_stops += 1
        return self.close(0.0)

    def add_rotary(self, seg) -> list[Span]:
        """A line or arc that moves extra axes A, B, C, U, V, W (``seg.rotary``, a
        ``cnc.geometry.rotary.Turn``).

        Its rates k_i = d theta_i / ds are constant along it, so its extra axes move at |k_i| times the
        path's velocity, acceleration and jerk: v_max is lowered to min V_i / |k_i| (the span's a and j
        bounds follow in ``Span.tangential``). Where k jumps (any other segment before it) a velocity would
        make an unbounded extra-axis acceleration: the junction is a stop. A line continuing the open span's
        line at the same rates, feed and direction (a split line) joins its span. A pure move (X, Y, Z
        still) has a path parameter in mm along U, V, W when they move, else in degrees, and its feed in
        that unit per second (a rotary rapid: inf, the limits decide)."""
        length = seg.length
        if not length > ZERO_LENGTH_MM:
            return []
        k = seg.rotary.rates(length)
        self.linear_extra = self.linear_extra or seg.rotary.linear
        pure = bool(getattr(seg, "pure", False))
        rates = RotaryRates(tuple(np.abs(k).tolist()), pure)
        v_rot = self.budget.rotary_caps(rates.rates)[0]
        if pure:
            if not seg.feed > 0:
                unit = "mm/s" if seg.rotary.linear else "deg/s"
                raise InputError(f"feed must be > 0 {unit}, got {seg.feed!r}", line=seg.line, rule="feed")
            feed = min(float(seg.feed), v_rot)
        else:
            feed = min(self._feed(seg), v_rot)
        is_line = getattr(seg, "kind", "line") == "line"
        tan = _line_tangent(seg, length) if is_line and not pure else (0.0, 0.0, 0.0)
        out = []
        if self.segs:
            same = (is_line and self.last_line and self.rot is not None and self.rot.pure == pure
                    and np.array_equal(k, self.rot_k) and bool(seg.rapid) == self.rapid and feed == self.last_v
                    and not self.last.blend.exact_stop
                    and math.dist(self.last_end[0], tan) <= TURN_MERGE)
            if not same:
                self.rotary_stops += 1
                out = self.close(0.0)
        if not self.segs:
            self.rapid, self.first = bool(seg.rapid), int(seg.line)
            self.rot, self.rot_k = rates, k
        if is_line:
            self.segs.append(seg)
            s0, lens, starts, units = self._pending
            s0.append(0.0)
            lens.append(length)
            starts.extend(_line_coords(seg)[0])
            units.extend(tan)
            self.v_max = min(self.v_max, feed)
            self.last, self.last_v, self.last_end, self.last_line = seg, feed, (tan,) + _LINE_END, True
            return out
        pieces, vseg, share, frame = _pieces(seg, feed, self.budget)
        for a, b, end_limit in pieces:
            self.segs.append(seg)
            self._pending[0].append(a)
            self._pending[1].append(b - a)
            self.lines = False
            self.share = lower_share(self.share, share)
            self.v_max = min(self.v_max, vseg)
        self.last, self.last_v, self.last_line = seg, vseg, False
        self.last_end = _ends(seg, self.budget.shared(share), vseg, frame)[1]
        return out


def _share_apart(open_share: tuple | None, share: tuple | None) -> bool:
    """A joint between a piece whose tangential share is below CURVE_SHARE_MIN (a corner transition's) and
    one whose share is not (a line's, None, an arc's or a NURBS's) is a break point, though the motion need
    not slow there.

    A span takes the lowest share of its pieces (``lower_share``): merged with a transition of share 0.15
    (a CAM fillet's quintic at its feed, whose curvature takes most of the axis jerk there), the lines
    around it would speed up and slow down at 0.15 of the acceleration and jerk. Apart, they keep their own
    budget and the transition is crossed at about its cap."""
    return _low(open_share) != _low(share)


def _low(share: tuple | None) -> bool:
    """A tangential share below CURVE_SHARE_MIN in acceleration or jerk (a corner transition's)."""
    return share is not None and (share[0] < CURVE_SHARE_MIN or share[1] < CURVE_SHARE_MIN)


CHAIN_RATIO = 0.5     # consecutive corner transitions whose velocity caps are within this ratio share a span
CHAIN_LOWER = 0.9     # ... but one that would lower the open chain's cap below this share of it starts a span


def _chained(a, va: float, b, vb: float) -> bool:
    """A corner transition (clothoid) b of cap vb (mm/s) joining one (a) curvature-continuously, in an open
    span of v_max va, both within CHAIN_RATIO: the corners of a CAM polyline, one span at the lower cap
    (breaks between them would leave spans of a few periods, which the short-span merge caps at the
    slowest of a whole chain). A corner slower than CHAIN_LOWER va is not chained: it would cap every
    corner before it in the chain (a zig-zag of 2000 corners at 2.0 mm/s would cross them all at the 1.2 mm/s
    of its last one); as a span of its own it slows the motion only near it."""
    return getattr(a, "kind", "") == "clothoid" == getattr(b, "kind", "") and bool(a.rapid) == bool(b.rapid) \
        and min(va, vb) >= CHAIN_RATIO * max(va, vb) and vb >= CHAIN_LOWER * va


def _cut(items: Iterable, machine: Machine, clamp: FeedClamp,
         warnings: list[str] | None = None) -> Iterator[Span | Hold]:
    """Spans and holds in program order, before short spans are merged (state: ``_Cutter``)."""
    ts = machine.motion.period_s
    cut = _Cutter(Budget.of(machine), clamp)
    for item in items:
        if getattr(item, "rotary", None) is not None:
            yield from cut.add_rotary(item)
            continue
        if cut.rot is not None and not isinstance(item, (Dwell, Stop)):
            yield from cut.end_rotary()
        if isinstance(item, Dwell):
            yield from cut.close(0.0)
            yield Hold(int(math.ceil(item.seconds / ts - 1e-9)) if item.seconds > 0 else 0, "G4", item.line)
        elif isinstance(item, Stop):
            yield from cut.close(0.0)
            yield Hold(0, item.code, item.line)
            if item.code in PROGRAM_END:
                break
        else:
            yield from cut.add_segment(item)
    yield from cut.close(0.0)
    if cut.rotary_stops and warnings is not None:
        what = ("move extra axes", "rate of an extra axis") if cut.linear_extra else ("turn rotary axes", "rotary rate")
        warnings.append(f"{cut.rotary_stops} junction{'s' if cut.rotary_stops != 1 else ''} at moves that {what[0]} "
                        f"stopped (the {what[1]} changes there; such moves are not blended)")


def _short(span: Span, start_limit: float, ts: float) -> bool:
    """Shorter than MIN_SPAN_PERIODS periods at the fastest speed its break points allow."""
    return span.length < MIN_SPAN_PERIODS * ts * min(span.v_max, max(start_limit, span.end_limit))


def _merge_short(stream: Iterable[Span | Hold], budget: Budget) -> Iterator[Span | Hold]:
    """Merge spans too short for the motion into a neighbour (never across a limit-0 break).

    The removed break point's limit caps the merged span, so it is safe everywhere; of a long neighbour
    only the CAP_PERIODS periods (at the cap) next to the removed break go into it (``Span.merged_near``).
    """
    ts = budget.motion.period_s
    prev: Span | None = None
    prev_start = 0.0                 # limit at prev's start break point
    known = None                     # _short(prev, prev_start), when the last step computed it
    for x in stream:
        if isinstance(x, Hold):
            if prev is not None:
                yield prev
                prev = None
            prev_start, known = 0.0, None
            yield x
            continue
        if prev is None:
            prev = x
            continue
        short_prev = _short(prev, prev_start, ts) if known is None else known
        short_x = _short(x, prev.end_limit, ts)
        if prev.end_limit > 0 and (short_prev or short_x) \
                and len(prev.segments) + len(x.segments) <= MAX_PIECES:
            cap = min(prev.v_max, x.v_max, prev.end_limit)
            parts = prev.merged_near(x, math.inf if short_prev else _keep(x, cap, ts),
                                     math.inf if short_x else _keep(prev, cap, ts), budget)
            for done in parts[:-1]:
                yield done
                prev_start = done.end_limit
            prev, known = parts[-1], None
            continue
        yield prev
        prev_start = prev.end_limit
        prev, known = x, short_x
    if prev is not None:
        yield prev


def _keep(short: Span, cap: float, ts: float) -> float:
    """Length (mm) of a long neighbour that a merge with ``short`` caps at ``cap`` (mm/s)."""
    return max(short.length, CAP_PERIODS * ts * cap)


def iter_spans(items: Iterable, machine: Machine, warnings: list[str] | None = None) -> Iterator[Span | Hold]:
    """Cut the parser's item stream into ``Span`` s and ``Hold`` s (streaming; the last span ends at 0).

    Feeds above ``machine.motion.max_feed_mm_s`` are clamped; one warning per distinct feed goes to
    ``warnings`` at the end of the stream.
    """
    clamp = FeedClamp(machine, warnings)
    try:
        yield from _merge_short(_cut(items, machine, clamp, warnings), Budget.of(machine))
    finally:
        clamp.flush()
