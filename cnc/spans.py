"""Spans: the units the scheduler schedules, cut from the parser's item stream.

A ``Span`` is a run of one or more path pieces (a whole segment or part of a NURBS) that the machine
traverses with one S-curve profile. Spans end (break points) at:

- program start and end, stops (M0/M1/M2/M30/M6) and dwells (G4): velocity 0, emitted as ``Hold``;
- every junction under G61 exact stop: velocity 0;
- feed changes and rapid/feed changes: velocity <= the lower of the two feeds;
- non-tangent junctions (junction model below) and local NURBS curvature maxima above K_cr (REFERENCE §2).

Velocity limits at a break point of curvature k (radius rho = 1/k), REFERENCE §2, Table 1 symbols:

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Iterator

import numpy as np

from cnc.config import Machine, Motion
from cnc.errors import InputError
from cnc.geometry.arc import PLANE_AXES
from cnc.geometry.base import Dwell, Stop

ZERO_LENGTH_MM = 1e-9        # segments shorter than this are dropped (no motion)
MIN_SPAN_PERIODS = 4         # a span shorter than this many periods at its v_max is merged with a neighbour
# A merge caps only CAP_PERIODS periods (at the cap) of a long neighbour: a capped piece must absorb up to one
# period of distance by a dip below its cap, and a dip of depth dv over T covers ~J T^3 / 16, so one period at
# 100 mm/s takes T = (16 v Ts / J)^(1/3) = 38 periods (Table 1).
CAP_PERIODS = 48
MAX_PIECES = 2048            # pieces per span (memory bound for endless tangent chains); more -> a break
PROGRAM_END = ("M2", "M30")


# -- velocity limits -----------------------------------------------------------------------------------

def curvature_velocity(k: np.ndarray | float, motion: Motion) -> np.ndarray:
    """Largest velocity (mm/s) at curvature ``k`` (1/mm) allowed by chord error, normal acc. and jerk."""
    k = np.atleast_1d(np.asarray(k, dtype=np.float64))
    k = np.where(np.isnan(k), np.inf, k)             # singular point (zero derivative): no speed at all
    out = np.full(k.shape, np.inf)
    pos = k > 0
    rho = 1.0 / k[pos]
    d, ts = motion.chord_tolerance_mm, motion.period_s
    arg = 2.0 * rho * d - d * d
    chord = np.where(arg > 0, (2.0 / ts) * np.sqrt(np.maximum(arg, 0.0)), np.inf)   # 2 rho < delta: no limit
    acc = np.sqrt(motion.normal_acceleration_mm_s2 * rho)
    jerk = np.cbrt(motion.normal_jerk_mm_s3 * rho * rho)
    out[pos] = np.minimum(np.minimum(chord, acc), jerk)
    return out


def curvature_velocity_at(k: float, motion: Motion) -> float:
    """Scalar ``curvature_velocity`` (mm/s) for one curvature k (1/mm); inf for k = 0."""
    if k == 0.0:
        return math.inf
    if not k > 0.0:                                   # nan or inf: singular point
        return 0.0 if k != k or k == math.inf else math.inf
    rho = 1.0 / k
    d, ts = motion.chord_tolerance_mm, motion.period_s
    arg = 2.0 * rho * d - d * d
    chord = (2.0 / ts) * math.sqrt(arg) if arg > 0 else math.inf
    return min(chord, math.sqrt(motion.normal_acceleration_mm_s2 * rho),
               (motion.normal_jerk_mm_s3 * rho * rho) ** (1.0 / 3.0))


def critical_curvature(v: float, motion: Motion) -> float:
    """K_cr (1/mm): curvatures above it limit the velocity below ``v`` (mm/s), REFERENCE §2."""
    d, ts = motion.chord_tolerance_mm, motion.period_s
    return min(8 * d / ((v * ts) ** 2 + 4 * d * d), motion.normal_acceleration_mm_s2 / v ** 2,
               math.sqrt(motion.normal_jerk_mm_s3 / v ** 3))


def junction_velocity(t1: np.ndarray, t2: np.ndarray, motion: Motion) -> float:
    """Junction model: largest v (mm/s) with |v t2 - v t1| <= A_n Ts (t1, t2 unit tangents)."""
    dx, dy, dz = t2[0] - t1[0], t2[1] - t1[1], t2[2] - t1[2]
    dv = math.sqrt(dx * dx + dy * dy + dz * dz)
    if not math.isfinite(dv):
        return 0.0                                   # undefined tangent (singular point): stop there
    if dv <= 0.0:
        return math.inf
    return motion.normal_acceleration_mm_s2 * motion.period_s / dv


# -- data types --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Hold:
    """A rest point between spans: velocity 0, the position held for ``periods`` periods (dwell) or 0 (stop).

    Stops M0/M1/M6 bring the motion to rest and the program continues (no operator wait in a post).
    """

    periods: int
    code: str = "G4"       # 'G4' (dwell), 'M0', 'M1', 'M2', 'M30', 'M6'
    line: int = 0


class Span:
    """Pieces (segment, s0, s1) traversed with one profile; ``v_max`` and ``end_limit`` in mm/s.

    ``point(s)`` is vectorized over arc lengths s in [0, length] mm along the whole span (searchsorted
    on the cumulative piece lengths); line pieces are evaluated in one numpy expression.
    """

    __slots__ = ("segments", "s0", "lens", "cum", "v_max", "end_limit", "rapid", "line", "curved",
                 "_line_mask", "_p0", "_dir")

    def __init__(self, pieces: list[tuple[object, float, float]], v_max: float, end_limit: float,
                 rapid: bool, line: int) -> None:
        self.segments = [p[0] for p in pieces]
        self.s0 = np.array([p[1] for p in pieces], dtype=np.float64)
        self.lens = np.array([p[2] - p[1] for p in pieces], dtype=np.float64)
        self.cum = np.concatenate([[0.0], np.cumsum(self.lens)])
        self.v_max, self.end_limit = float(v_max), float(end_limit)
        self.rapid, self.line = bool(rapid), int(line)
        kinds = [getattr(s, "kind", "line") for s in self.segments]
        self.curved = any(k == "nurbs" for k in kinds)
        self._line_mask = np.array([k == "line" for k in kinds])
        self._p0 = self._dir = None

    @property
    def length(self) -> float:
        """Path length, mm."""
        return float(self.cum[-1])

    @property
    def straight(self) -> bool:
        """A single line piece (no chord error possible inside it)."""
        return len(self.segments) == 1 and bool(self._line_mask[0])

    @property
    def feed(self) -> float:
        """The span's velocity limit v_max (clamped feed, curvature and merged junction limits), mm/s."""
        return self.v_max

    @property
    def pieces(self) -> list[tuple[object, float, float]]:
        return [(g, float(a), float(a + n)) for g, a, n in zip(self.segments, self.s0, self.lens)]

    @property
    def start(self) -> np.ndarray:
        return self.point(np.array([0.0]))[0]

    @property
    def end(self) -> np.ndarray:
        return self.point(np.array([self.length]))[0]

    def _locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        idx = np.searchsorted(self.cum, s, side="right") - 1
        np.clip(idx, 0, len(self.segments) - 1, out=idx)
        local = np.minimum(np.maximum(s - self.cum[idx], 0.0), self.lens[idx]) + self.s0[idx]
        return idx, local

    def _lines(self) -> tuple[np.ndarray, np.ndarray]:
        if self._p0 is None:
            p0 = np.zeros((len(self.segments), 3))
            d = np.zeros((len(self.segments), 3))
            for i, g in enumerate(self.segments):
                if self._line_mask[i] and g.length > 0:
                    p0[i], d[i] = g.start, (g.end - g.start) / g.length
            self._p0, self._dir = p0, d
        return self._p0, self._dir

    def _evaluate(self, s: np.ndarray, what: str) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=np.float64))
        if len(self.segments) == 1:
            return getattr(self.segments[0], what)(
                np.minimum(np.maximum(s, 0.0), self.lens[0]) + self.s0[0])
        idx, local = self._locate(s)
        shape = (s.size, 3) if what != "curvature" else (s.size,)
        out = np.empty(shape)
        is_line = self._line_mask[idx]
        if what == "point" and is_line.any():
            p0, d = self._lines()
            li = idx[is_line]
            out[is_line] = p0[li] + d[li] * local[is_line][:, None]
            rest = ~is_line
        else:
            rest = np.ones(s.size, dtype=bool)
        if rest.any():
            ridx = idx[rest]
            where = np.flatnonzero(rest)
            order = np.argsort(ridx, kind="stable")
            ridx_sorted = ridx[order]
            bounds = np.flatnonzero(np.diff(ridx_sorted)) + 1
            for grp in np.split(order, bounds):
                g = self.segments[ridx[grp[0]]]
                rows = where[grp]
                out[rows] = getattr(g, what)(local[rows])
        return out

    def point(self, s: np.ndarray | float) -> np.ndarray:
        """Positions (n, 3), mm, at span arc lengths ``s`` (mm)."""
        return self._evaluate(s, "point")

    def tangent(self, s: np.ndarray | float) -> np.ndarray:
        """Unit tangents (n, 3) at span arc lengths ``s`` (mm)."""
        return self._evaluate(s, "tangent")

    def curvature(self, s: np.ndarray | float) -> np.ndarray:
        """Curvature (n,), 1/mm, at span arc lengths ``s`` (mm)."""
        return self._evaluate(s, "curvature")

    def split(self, s: float, limit: float) -> tuple["Span", "Span"]:
        """Two spans meeting at span arc length ``s`` (mm) with break-point limit ``limit`` (mm/s)."""
        idx, local = self._locate(np.array([s]))
        i, u = int(idx[0]), float(local[0])
        pieces = self.pieces
        g, a, b = pieces[i]
        left = pieces[:i] + ([(g, a, u)] if u > a else [])
        right = ([(g, u, b)] if b > u else []) + pieces[i + 1:]
        return (Span(left, self.v_max, limit, self.rapid, self.line),
                Span(right, self.v_max, self.end_limit, self.rapid, self.line))

    def merged(self, other: "Span") -> "Span":
        """This span followed by ``other``, the break between them removed (v_max lowered to its limit)."""
        v = min(self.v_max, other.v_max, self.end_limit)
        return Span(self.pieces + other.pieces, v, other.end_limit, self.rapid and other.rapid, self.line)

    def merged_near(self, other: "Span", keep_self: float, keep_other: float, motion: Motion) -> list["Span"]:
        """This span followed by ``other``, the break between them removed, its limit capping only near it.

        The merged span (``merged``: v_max lowered to the removed break's limit) holds the last
        ``keep_self`` mm of this span and the first ``keep_other`` mm of ``other`` (math.inf: all of it);
        a remainder is cut off (only where it is at least that long and not short at its own v_max) and
        keeps its own v_max, with the cut as a new break point whose limit is that v_max (lowered to the
        curvature-limited velocity there on a NURBS piece). Returns 1 to 3 spans, in path order.
        """
        head, tail = [], []
        a, b = self, other
        if self._cuttable(keep_self, motion):
            cut = self.length - keep_self
            first, a = self.split(cut, self.limit_at(cut, motion))
            head = [first]
        if other._cuttable(keep_other, motion):
            b, last = other.split(keep_other, other.limit_at(keep_other, motion))
            tail = [last]
        return head + [a.merged(b)] + tail

    def _cuttable(self, keep: float, motion: Motion) -> bool:
        """A piece of ``keep`` mm can be cut off, leaving a remainder that is no short span."""
        rest = self.length - keep
        return math.isfinite(keep) and rest >= max(keep, MIN_SPAN_PERIODS * motion.period_s * self.v_max)

    def limit_at(self, s: float, motion: Motion) -> float:
        """Limit (mm/s) of a break point cut at span arc length s (mm): v_max, on a NURBS piece lowered to
        the curvature-limited velocity there (v_max holds at every other interior point: junctions inside a
        span are tangent, arcs and merged junctions are in v_max)."""
        if not self.curved:
            return self.v_max
        with np.errstate(divide="ignore", invalid="ignore"):
            return min(self.v_max, float(curvature_velocity(self.curvature(np.array([s])), motion)[0]))

    def __repr__(self) -> str:
        return (f"Span({len(self.segments)} pieces, length={self.length:.6g} mm, v_max={self.v_max:.6g}, "
                f"end_limit={self.end_limit:.6g} mm/s, line={self.line})")


# -- cutting the item stream -------------------------------------------------------------------------

@dataclass
class _Open:
    """The span being built."""

    pieces: list = field(default_factory=list)
    v_max: float = math.inf
    rapid: bool = False
    line: int = 0
    last: object = None          # the last segment added
    last_v: float = math.inf     # its v_max, mm/s
    last_end: tuple = ()         # its (unit tangent, curvature) at the end


class FeedClamp:
    """Clamps feeds above the machine maximum and collects one warning per distinct clamped feed."""

    def __init__(self, machine: Machine, warnings: list[str] | None) -> None:
        self.max = machine.motion.max_feed_mm_s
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


def _pieces(seg, feed: float, ends_k: np.ndarray, motion: Motion) -> tuple[list[tuple[float, float, float]], float]:
    """(s0, s1, end_limit) pieces of one segment and its v_max (mm/s); NURBS break at maxima > K_cr.

    ``ends_k``: curvature at the segment's start and end (1/mm); an arc's curvature is constant or
    monotone (spiral), so its larger end value bounds it."""
    length = seg.length
    kind = getattr(seg, "kind", "line")
    if kind == "arc":
        return [(0.0, length, math.inf)], min(feed, curvature_velocity_at(float(ends_k[0]), motion),
                                              curvature_velocity_at(float(ends_k[1]), motion))
    if kind != "nurbs":
        return [(0.0, length, math.inf)], feed
    kcr = critical_curvature(feed, motion)
    m = np.asarray(seg.curvature_maxima(), dtype=np.float64)
    m = m[(m > ZERO_LENGTH_MM) & (m < length - ZERO_LENGTH_MM)]
    if m.size:
        k = seg.curvature(m)
        keep = k > kcr
        m, lim = m[keep], curvature_velocity(k[keep], motion)
    else:
        lim = np.empty(0)
    edges = np.concatenate([[0.0], m, [length]])
    limits = np.concatenate([lim, [math.inf]])
    return [(float(a), float(b), float(v)) for a, b, v in zip(edges[:-1], edges[1:], limits)], feed


def _ends(seg) -> tuple[np.ndarray, np.ndarray]:
    """(unit tangents (2, 3), curvatures (2,)) at the start and end of a segment; nan at singular ends."""
    if getattr(seg, "kind", "") == "arc":
        return _arc_ends(seg)
    s = np.array([0.0, seg.length])
    with np.errstate(invalid="ignore", divide="ignore"):
        return seg.tangent(s), seg.curvature(s)


def _arc_ends(arc) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form end tangents and curvatures of an Arc (circle, helix, spiral) from its documented
    parametrization P(theta) = c + r(theta) e_r(phi) + h(theta) e_n, phi = phi0 + sign theta, at theta = 0
    and theta = sweep, so no arc-length inversion is needed (cnc.geometry.arc; checked in the tests)."""
    iu, iv = PLANE_AXES[arc.plane]
    n = arc.plane
    sign = -1.0 if arc.clockwise else 1.0
    c, p0 = arc.center, arc.start
    dr = (arc.radius_end - arc.radius) / arc.sweep
    dh = (arc.end[n] - arc.start[n]) / arc.sweep
    phi0 = math.atan2(p0[iv] - c[iv], p0[iu] - c[iu])
    tangents, ks = np.zeros((2, 3)), np.zeros(2)
    for i, (phi, r) in enumerate(((phi0, arc.radius), (phi0 + sign * arc.sweep, arc.radius_end))):
        cos, sin = math.cos(phi), math.sin(phi)
        d = np.zeros(3)
        d[iu] = dr * cos - r * sign * sin            # r' e_r + r e_t + h' e_n
        d[iv] = dr * sin + r * sign * cos
        d[n] = dh
        tangents[i] = d / math.sqrt(float(d @ d))
        cross2 = (2 * dr * dh) ** 2 + (r * dh) ** 2 + (2 * dr * dr + r * r) ** 2
        ks[i] = math.sqrt(cross2) / (r * r + dr * dr + dh * dh) ** 1.5
    return tangents, ks


def _junction(a_end: tuple, b_start: tuple, a, va: float, b, vb: float, motion: Motion) -> tuple[bool, float]:
    """(is_break, limit mm/s) at the junction of segment a (end) and segment b (start).

    ``a_end``/``b_start``: (unit tangent, curvature) there."""
    if a.blend.exact_stop:
        return True, 0.0
    vj = junction_velocity(a_end[0], b_start[0], motion)
    kv = min(curvature_velocity_at(float(a_end[1]), motion), curvature_velocity_at(float(b_start[1]), motion))
    limit = min(vj, va, vb, kv)
    same = bool(a.rapid) == bool(b.rapid) and abs(va - vb) <= 1e-12 * max(va, vb)
    if same and vj >= min(va, vb) and kv >= min(va, vb):
        return False, limit
    return True, limit


def _cut(items: Iterable, machine: Machine, clamp: FeedClamp) -> Iterator[Span | Hold]:
    """Spans and holds in program order, before short spans are merged."""
    motion = machine.motion
    ts = motion.period_s
    cur = _Open()

    def close(limit: float) -> Iterator[Span]:
        nonlocal cur
        if cur.pieces:
            yield Span(cur.pieces, cur.v_max, limit, cur.rapid, cur.line)
        cur = _Open()

    for item in items:
        if isinstance(item, Dwell):
            yield from close(0.0)
            yield Hold(int(math.ceil(item.seconds / ts - 1e-9)) if item.seconds > 0 else 0, "G4", item.line)
            continue
        if isinstance(item, Stop):
            yield from close(0.0)
            yield Hold(0, item.code, item.line)
            if item.code in PROGRAM_END:
                return
            continue
        seg = item
        if not seg.length > ZERO_LENGTH_MM:
            continue
        feed = clamp(seg)
        if getattr(seg, "kind", "line") == "line":                    # fast path: constant tangent, k = 0
            length = seg.length
            tan = ((seg.end[0] - seg.start[0]) / length, (seg.end[1] - seg.start[1]) / length,
                   (seg.end[2] - seg.start[2]) / length)
            start_end, end_end = (tan, 0.0), (tan, 0.0)
            pieces, vseg = [(0.0, length, math.inf)], feed
        else:
            tangents, ks = _ends(seg)
            start_end, end_end = (tangents[0], ks[0]), (tangents[1], ks[1])
            pieces, vseg = _pieces(seg, feed, ks, motion)
        if cur.pieces:
            brk, limit = _junction(cur.last_end, start_end, cur.last, cur.last_v, seg, vseg, motion)
            if brk or len(cur.pieces) >= MAX_PIECES:
                yield from close(limit)
        for a, b, end_limit in pieces:
            if not cur.pieces:
                cur.rapid, cur.line = bool(seg.rapid), int(seg.line)
            cur.pieces.append((seg, a, b))
            if vseg < cur.v_max:
                cur.v_max = vseg
            if end_limit < math.inf:
                yield from close(min(end_limit, vseg))
        cur.last, cur.last_v, cur.last_end = seg, vseg, end_end
    yield from close(0.0)


def _short(span: Span, start_limit: float, ts: float) -> bool:
    """Shorter than MIN_SPAN_PERIODS periods at the fastest speed its break points allow."""
    return span.length < MIN_SPAN_PERIODS * ts * min(span.v_max, max(start_limit, span.end_limit))


def _merge_short(stream: Iterable[Span | Hold], motion: Motion) -> Iterator[Span | Hold]:
    """Merge spans too short for the motion into a neighbour (never across a limit-0 break).

    The removed break point's limit caps the merged span, so it is safe everywhere; of a long neighbour
    only the CAP_PERIODS periods (at the cap) next to the removed break go into it (``Span.merged_near``).
    """
    ts = motion.period_s
    prev: Span | None = None
    prev_start = 0.0                 # limit at prev's start break point
    for x in stream:
        if isinstance(x, Hold):
            if prev is not None:
                yield prev
                prev = None
            prev_start = 0.0
            yield x
            continue
        if prev is None:
            prev = x
            continue
        short_prev, short_x = _short(prev, prev_start, ts), _short(x, prev.end_limit, ts)
        if prev.end_limit > 0 and (short_prev or short_x) \
                and len(prev.segments) + len(x.segments) <= MAX_PIECES:
            cap = min(prev.v_max, x.v_max, prev.end_limit)
            parts = prev.merged_near(x, math.inf if short_prev else _keep(x, cap, ts),
                                     math.inf if short_x else _keep(prev, cap, ts), motion)
            for done in parts[:-1]:
                yield done
                prev_start = done.end_limit
            prev = parts[-1]
            continue
        yield prev
        prev_start = prev.end_limit
        prev = x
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
        yield from _merge_short(_cut(items, machine, clamp), machine.motion)
    finally:
        clamp.flush()
